"""Time one TD3 update (batch 128, 400-300, 60-D states, 7-D actions) with each optimiser
implementation, side by side in one process on one thread, and its achieved GFLOP/s.

    python benchmarks/update_time.py [--updates 400]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import time

import numpy as np
import torch

from eecl_lite import TD3, ReplayBuffer

# Forward FLOPs of one 60+7 -> 400 -> 300 -> 1 critic (and 60 -> 400 -> 300 -> 7 actor) at batch 128;
# backward ~2x forward. Per update: targets (actor' + 2 critics' forward), both critics forward
# and backward, and every second update the actor through critic 1 forward and backward.
B = 128
CRITIC = 2 * B * (67 * 400 + 400 * 300 + 300)
ACTOR = 2 * B * (60 * 400 + 400 * 300 + 300 * 7)
FLOP_PER_UPDATE = (ACTOR + 2 * CRITIC) + 3 * (2 * CRITIC) + 0.5 * 3 * (ACTOR + CRITIC)


def time_updates(kind: str, updates: int) -> float:
    torch.manual_seed(0)
    agent = TD3(60, -np.ones(7), np.ones(7))
    if kind != "fused":  # eecl_lite's default is fused=True
        kw = {"foreach": True} if kind == "foreach" else {"foreach": False}
        agent.actor_optimizer = torch.optim.Adam(agent.actor.parameters(), lr=1e-3, **kw)
        agent.critic_optimizer = torch.optim.AdamW(agent.critic.parameters(), lr=1e-3, weight_decay=0.005, **kw)
    buffer, rng = ReplayBuffer(60, 7, 10_000), np.random.default_rng(0)
    for _ in range(5000):
        buffer.add(rng.normal(size=60), rng.uniform(-1, 1, 7), 0.1, rng.normal(size=60), False)
    for _ in range(50):  # warm-up
        agent.update(buffer.sample(B, rng))
    start = time.perf_counter()
    for _ in range(updates):
        agent.update(buffer.sample(B, rng))
    return (time.perf_counter() - start) / updates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--updates", type=int, default=400)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"FLOPs per update (counted): {FLOP_PER_UPDATE / 1e9:.3f} GFLOP")
    for kind in ("for-loop", "foreach", "fused"):
        t = time_updates(kind, args.updates)
        print(f"{kind:9s} optimisers: {t * 1e3:6.2f} ms per update, {FLOP_PER_UPDATE / t / 1e9:5.1f} GFLOP/s")


if __name__ == "__main__":
    main()
