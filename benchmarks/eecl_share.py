"""EECL's share of a TD3+EECL training step on Lift, with a confidence interval.

Each seed trains TD3+EECL twice in a fresh process, for the 1000-step warm-up and for the
warm-up plus ``--steps`` steps. The difference of their phase timers is the training phase alone.
EECL's time (the novelty test and the memory insert) and the rest of the step are timed in the
same steps, so they see the same machine at the same moment: the share needs no run without
EECL to compare against. The step's time is the sum of its timed phases (acting, EECL, the
environment, replay sampling, the update). The interval is a percentile bootstrap over seeds. Writes
results/eecl_share.csv (one row per seed) and eecl_share.json.

    python benchmarks/eecl_share.py [--seeds 5] [--steps 2000]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import multiprocessing as mp
import tempfile
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
HORIZON = 200
PHASES = ("act", "bonus", "env", "sample", "update")


def timers(seed: int, total: int) -> dict[str, float]:
    """Phase seconds of one TD3+EECL run of ``total`` steps (the study's observation set)."""
    import torch

    torch.set_num_threads(1)
    from eecl_lite import RunConfig
    from eecl_lite.train import train

    config = RunConfig(env="Lift", method="eecl", seed=seed, total_steps=total, eval_every=10**9, eval_episodes=1,
                       horizon=HORIZON, observation_set="robosuite-1.4.0")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        return json.loads((train(config, tmp, progress=False) / "result.json").read_text())["time_s"]


def main() -> None:
    import numpy as np
    import pandas as pd

    from eecl_lite.run_folder import provenance

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=2000, help="timed training steps after the 1000-step warm-up")
    args = parser.parse_args()
    warm = 1000
    rows = []
    with mp.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:  # one fresh process per run
        for seed in range(args.seeds):
            short, long = (pool.apply(timers, (seed, n)) for n in (warm, warm + args.steps))
            phase = {p: (long[p] - short[p]) / args.steps * 1e3 for p in PHASES}
            step_ms = sum(phase.values())
            rows.append({"seed": seed, "step_ms": step_ms, **{f"{p}_ms": v for p, v in phase.items()}, "eecl_share": phase["bonus"] / step_ms})
            print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    boot = np.random.default_rng(0).choice(df["eecl_share"].to_numpy(), size=(10_000, len(df))).mean(axis=1)
    summary = {**provenance(), "seeds": args.seeds, "steps": args.steps, "eecl_share_mean": float(df["eecl_share"].mean()),
               "eecl_share_ci95": [float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))],
               "eecl_ms_mean": float(df["bonus_ms"].mean()), "step_ms_mean": float(df["step_ms"].mean())}  # fmt: skip
    RESULTS.mkdir(exist_ok=True)
    df.to_csv(RESULTS / "eecl_share.csv", index=False)
    (RESULTS / "eecl_share.json").write_text(json.dumps(summary, indent=1) + "\n")
    lo, hi = summary["eecl_share_ci95"]
    print(f"EECL's share of a TD3+EECL training step: {summary['eecl_share_mean']:.2%} (95% CI {lo:.2%}-{hi:.2%}, "
          f"{args.seeds} seeds; {summary['eecl_ms_mean']:.3f} of {summary['step_ms_mean']:.2f} ms); target <= 2%")


if __name__ == "__main__":
    main()
