"""One TD3 update (batch 128, 400-300 networks, 60-D states, 7-D actions): its time, its
arithmetic and what limits it, side by side in one process on one thread.

Rows of ``results/update_time.csv``:

* ``update: ...`` -- an update with and without each of eecl_lite's two speed-ups: fused
  optimisers (against plain for-loop ones) and gradients of the actor loss for the actor only
  (against every parameter, as a plain ``loss.backward()`` computes them; the test suite checks
  that both give the same parameters bit for bit), and eecl_lite's with the opt-in bf16-autocast
  arithmetic (other rounding; its learning curves are in ``arithmetic_curves.py``). Each variant is timed in three interleaved
  rounds and the median kept, as the machine's speed drifts. GFLOP/s counts the useful products
  only, so the "every parameter" rows, which do ~5% more, are not credited for it.
* ``matrix products alone`` -- the update's matrix products back to back, without autograd,
  optimisers or element-wise work: what the arithmetic costs at this size.
* ``1024^3 sgemm`` -- a large single-precision product: what one core can do at best.

    python benchmarks/update_time.py [--updates 400]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from eecl_lite import TD3, ReplayBuffer, TD3Config

RESULTS = Path(__file__).resolve().parent / "results"
B, S, A = 128, 60, 7
CRITIC = [(S + A, 400), (400, 300), (300, 1)]  # (in, out) of each layer
ACTOR = [(S, 400), (400, 300), (300, A)]


def update_products() -> tuple[list[tuple[int, int, int]], list[tuple[int, int, int]]]:
    """(m, k, n) of every matrix product of an update: those of every call, and those of the
    actor step (every second call).

    A layer (i -> o) at batch B costs B*i*o multiply-adds forward, the same again for the
    gradient of its input and for the gradient of its weight. Inputs that are data need no
    gradient (the first layer of each critic in the critic step, of the actor in the actor step).
    """
    fwd = lambda layers: [(B, i, o) for i, o in layers]  # noqa: E731
    grad_w = lambda layers: [(o, B, i) for i, o in layers]  # noqa: E731
    grad_x = lambda layers: [(B, o, i) for i, o in layers]  # noqa: E731
    target = fwd(ACTOR) + 2 * fwd(CRITIC)
    critics = 2 * (fwd(CRITIC) + grad_w(CRITIC) + grad_x(CRITIC[1:]))
    actor = fwd(ACTOR) + fwd(CRITIC) + grad_x(CRITIC) + grad_w(ACTOR) + grad_x(ACTOR[1:])
    return target + critics, actor


def flops() -> float:
    """Floating-point operations (2 per multiply-add) of the products of one update, on average."""
    count = lambda products: sum(2 * m * k * n for m, k, n in products)  # noqa: E731
    always, actor = update_products()
    return count(always) + 0.5 * count(actor)


def plain_update(agent: TD3, batch) -> None:
    """TD3.update with the actor loss's gradients taken for every parameter (loss.backward())."""
    agent.total_it += 1
    y = agent.target_q(batch)
    loss_q = agent.critic_loss(batch, y)
    agent.critic_optimizer.zero_grad(set_to_none=True)
    loss_q.backward()
    agent.critic_optimizer.step()
    if agent.total_it % agent.config.policy_freq == 0:
        loss_pi = agent.actor_loss(batch)
        agent.actor_optimizer.zero_grad(set_to_none=True)
        loss_pi.backward()
        agent.actor_optimizer.step()
        agent.soft_update()


def time_updates(optimisers: str, actor_grads: str, updates: int, arithmetic: str = "exact") -> float:
    torch.manual_seed(0)
    agent = TD3(S, -np.ones(A), np.ones(A), TD3Config(arithmetic=arithmetic))
    if optimisers == "for-loop":  # eecl_lite's default is fused=True
        agent.actor_optimizer = torch.optim.Adam(agent.actor.parameters(), lr=1e-3, foreach=False)
        agent.critic_optimizer = torch.optim.AdamW(agent.critic.parameters(), lr=1e-3, weight_decay=0.005, foreach=False)
    step = agent.update if actor_grads == "actor only" else (lambda batch: plain_update(agent, batch))
    buffer, rng = ReplayBuffer(S, A, 10_000), np.random.default_rng(0)
    for _ in range(5000):
        buffer.add(rng.normal(size=S), rng.uniform(-1, 1, A), 0.1, rng.normal(size=S), False)
    batches = [buffer.sample(B, rng) for _ in range(updates)]
    for batch in batches[:50]:  # warm-up
        step(batch)
    start = time.perf_counter()
    for batch in batches:
        step(batch)
    return (time.perf_counter() - start) / updates


def time_products(repeats: int) -> float:
    """Seconds for the products of one update (the actor's counted at half), with ready operands."""
    always, actor_step = ([(torch.randn(m, k), torch.randn(k, n), torch.empty(m, n)) for m, k, n in p] for p in update_products())

    def once(ops):
        for a, b, out in ops:
            torch.mm(a, b, out=out)

    once(always + actor_step)
    start = time.perf_counter()
    for _ in range(repeats):
        once(always)
    t_always = (time.perf_counter() - start) / repeats
    start = time.perf_counter()
    for _ in range(repeats):
        once(actor_step)
    return t_always + 0.5 * (time.perf_counter() - start) / repeats


def peak_gflops() -> float:
    a, b, out = torch.randn(1024, 1024), torch.randn(1024, 1024), torch.empty(1024, 1024)
    torch.mm(a, b, out=out)
    start, n = time.perf_counter(), 0
    while time.perf_counter() - start < 3.0:
        torch.mm(a, b, out=out)
        n += 1
    return 2 * 1024**3 * n / (time.perf_counter() - start) / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--updates", type=int, default=400)
    args = parser.parse_args()
    torch.set_num_threads(1)
    work = flops()
    print(f"arithmetic of one update (matrix products, counted): {work / 1e9:.3f} GFLOP")
    variants = {
        "update: for-loop optimisers, actor-loss gradients for every parameter": ("for-loop", "all"),
        "update: for-loop optimisers, actor-loss gradients for the actor only": ("for-loop", "actor only"),
        "update: fused optimisers, actor-loss gradients for every parameter": ("fused", "all"),
        "update: fused optimisers, actor-loss gradients for the actor only (eecl_lite)": ("fused", "actor only"),
        "update: as eecl_lite's, with the opt-in bf16-autocast arithmetic": ("fused", "actor only", "bf16-autocast"),
    }
    times: dict[str, list[float]] = {label: [] for label in variants}
    for _ in range(3):
        for label, variant in variants.items():
            times[label].append(time_updates(*variant[:2], args.updates, *variant[2:]))
    rows = []
    for label, ts in times.items():
        t = float(np.median(ts))
        rows.append({"what": label, "ms": t * 1e3, "gflop_per_s": work / t / 1e9})
    t = time_products(args.updates)
    rows.append({"what": "matrix products alone", "ms": t * 1e3, "gflop_per_s": work / t / 1e9})
    peak = peak_gflops()
    rows.append({"what": "1024^3 sgemm (one core's practical peak)", "ms": float("nan"), "gflop_per_s": peak})
    for row in rows:
        print(f"{row['what']:78s} {row['ms']:6.2f} ms  {row['gflop_per_s']:6.1f} GFLOP/s")
    by_what = {row["what"]: row for row in rows}
    mine = by_what["update: fused optimisers, actor-loss gradients for the actor only (eecl_lite)"]
    ours, products = mine["ms"], by_what["matrix products alone"]["ms"]
    print(f"eecl_lite's update: {mine['gflop_per_s']:.1f} GFLOP/s = {mine['gflop_per_s'] / peak:.0%} of the "
          f"{peak:.0f} GFLOP/s peak; the products alone take {products / ours:.0%} of its time, "
          f"the rest ({ours - products:.1f} ms) is autograd, optimisers and element-wise work")  # fmt: skip
    import pandas as pd

    from eecl_lite.run_folder import provenance

    RESULTS.mkdir(exist_ok=True)
    pd.DataFrame(rows).to_csv(RESULTS / "update_time.csv.tmp", index=False)
    (RESULTS / "update_time.csv.tmp").replace(RESULTS / "update_time.csv")
    (RESULTS / "update_time.json").write_text(json.dumps({**provenance(), "gflop_per_update": work / 1e9}, indent=2) + "\n")


if __name__ == "__main__":
    main()
