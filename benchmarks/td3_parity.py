"""Parity benchmark: eecl_lite's TD3 against Stable-Baselines3's TD3, configured identically.

Not a test: it trains. Both learners get the same hyperparameters (400-300 networks, batch 128,
1e6 buffer, 1000 uniformly random warm-up steps, exploration noise 0.1, target smoothing
0.2 clipped at 0.5, policy delay 2, tau 0.005, discount 0.99, lr 1e-3). SB3 uses one optimiser
class for actor and critics, so both sides use Adam without weight decay here (our AdamW with
weight decay 0 is Adam); the paper's AdamW(0.005) critics are what the book's runs use.
Both are evaluated by the same function on the same seeded evaluation episodes.

    python benchmarks/td3_parity.py                 # Pendulum-v1, 3 seeds x 15k steps, and Lift 3k steps
    python benchmarks/td3_parity.py --seeds 0 1 2 3 4 --steps 20000
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one BLAS thread, as in training processes (before numpy loads)

import argparse
import csv
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def run_one(job: tuple[str, str, int, int, int, int]) -> list[dict]:
    impl, env_id, seed, steps, eval_every, eval_episodes = job
    import torch

    torch.set_num_threads(1)
    from eecl_lite import RunConfig
    from eecl_lite.envs import run_env
    from eecl_lite.train import evaluate

    config = RunConfig(env=env_id, method="td3", seed=seed, total_steps=steps, eval_every=eval_every,
                       eval_episodes=eval_episodes, **({"horizon": 200} if env_id == "Lift" else {}))  # fmt: skip
    config = config.replace(critic_weight_decay=0.0)
    rows: list[dict] = []
    if impl == "eecl_lite":
        import tempfile

        from eecl_lite.train import train
        import pandas as pd

        with tempfile.TemporaryDirectory() as tmp:
            folder = train(config, tmp, progress=False)
            evals = pd.read_csv(folder / "evals.csv")
            wall = float(__import__("json").loads((folder / "result.json").read_text())["wall_s"])
        for step, ret in zip(evals["step"], evals["return_mean"]):
            rows.append({"impl": impl, "env": env_id, "seed": seed, "step": int(step), "return_mean": float(ret), "wall_s": wall})
        return rows

    from stable_baselines3 import TD3 as SB3TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    env = run_env(config)
    # SB3's policy is evaluated as train() evaluates eecl_lite's: on a second copy of the run's own
    # environment, over the same episode seeds (seed + 100).
    eval_env = run_env(config)
    start = time.perf_counter()

    def record(step: int, actor) -> None:
        res, _ = evaluate(actor, eval_env, seed + 100, eval_episodes)
        rows.append({"impl": impl, "env": env_id, "seed": seed, "step": step, "return_mean": res["return_mean"],
                     "wall_s": time.perf_counter() - start})  # fmt: skip

    n_actions = env.action_space.shape[0]
    # SB3 adds action noise in its [-1, 1]-scaled action space, so sigma 0.1 there is 0.1 * half-range.
    model = SB3TD3(
        "MlpPolicy", env, learning_rate=1e-3, buffer_size=1_000_000, learning_starts=1000, batch_size=128,
        tau=0.005, gamma=0.99, train_freq=1, gradient_steps=1, policy_delay=2, target_policy_noise=0.2,
        target_noise_clip=0.5, action_noise=NormalActionNoise(np.zeros(n_actions), 0.1 * np.ones(n_actions)),
        policy_kwargs={"net_arch": [400, 300]}, seed=seed, device="cpu", verbose=0,
    )  # fmt: skip

    class Actor:  # the interface evaluate() needs
        @staticmethod
        def select_action(obs):
            return model.predict(obs, deterministic=True)[0]

    class EvalEvery(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                record(self.num_timesteps, Actor)
            return True

    record(0, Actor)
    model.learn(total_timesteps=steps, callback=EvalEvery())
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=15_000)
    parser.add_argument("--lift-steps", type=int, default=3000, help="0 skips the Lift comparison")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = [(impl, "Pendulum-v1", s, args.steps, 1000, 10) for s in args.seeds for impl in ("eecl_lite", "sb3")]
    if args.lift_steps:
        jobs += [(impl, "Lift", 0, args.lift_steps, 1000, 2) for impl in ("eecl_lite", "sb3")]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        rows = [r for rs in pool.imap(run_one, jobs) for r in rs]
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "td3_parity.csv"
    with open(out.with_suffix(".tmp"), "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    out.with_suffix(".tmp").replace(out)
    import json

    from eecl_lite.run_folder import provenance

    (RESULTS / "td3_parity.json").write_text(json.dumps({**provenance(), "args": vars(args)}, indent=2) + "\n")
    import pandas as pd

    df = pd.read_csv(out)
    for env_id, g in df.groupby("env"):
        last = g[g["step"] == g["step"].max()]
        final = last.groupby("impl")["return_mean"].agg(["mean", "std", "count"])
        auc = g.groupby(["impl", "seed"])["return_mean"].mean().groupby("impl").agg(["mean", "std"])
        print(f"\n{env_id}: final evaluation return at step {g['step'].max()} (mean, std over seeds)")
        print(final.round(1).to_string())
        print(f"{env_id}: mean return over all evaluations (area under the curve)")
        print(auc.round(1).to_string())
        print(f"{env_id}: per seed final return\n" + last.pivot_table(index="seed", columns="impl", values="return_mean").round(1).to_string())
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
