"""What robosuite's default ``hard_reset=True`` costs on Lift, against the ``hard_reset=False`` this book uses.

The authors' code (chapter 4, row 17) keeps robosuite's default, which rebuilds the MuJoCo model
at every reset. Two unmodified robosuite Lift environments with the study's settings (Panda,
OSC_POSE, dense reward, 20 Hz, no renderer, the same construction seed) differ only in that flag.
Each round times a batch of resets of each, in alternating order so drift on a shared machine hits
both alike, and the step time of the same environments, so a reset can be set against the episode
it starts. Writes benchmarks/results/reset_cost.csv (one row per round and setting) and
reset_cost.json (medians, the ratio and its spread over rounds, and the reset's share of an episode
at the study's horizon and at the authors' 300).

    python benchmarks/reset_cost.py [--rounds 5] [--resets 10] [--steps 200]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

RESULTS = Path(__file__).resolve().parent / "results"
STUDY_HORIZON, AUTHORS_HORIZON = 500, 300


def lift(hard_reset: bool) -> Any:
    """Unmodified robosuite Lift with the study's settings; only ``hard_reset`` varies."""
    from eecl_lite.envs import import_robosuite

    suite = import_robosuite()  # first, so robosuite's per-reset construction notes stay quiet
    from robosuite.controllers import load_composite_controller_config

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return suite.make("Lift", robots="Panda", controller_configs=load_composite_controller_config(controller="BASIC", robot="Panda"),
                          has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False, reward_shaping=True, control_freq=20,
                          horizon=STUDY_HORIZON, ignore_done=True, hard_reset=hard_reset, seed=0)  # fmt: skip


def main(rounds: int, resets: int, steps: int) -> None:
    from eecl_lite.run_folder import provenance

    envs = {flag: lift(flag) for flag in (True, False)}
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 7))
    rows = []
    for r in range(rounds):
        for flag in ((True, False) if r % 2 == 0 else (False, True)):
            env = envs[flag]
            t0 = time.perf_counter()
            for _ in range(resets):
                env.reset()
            reset_ms = (time.perf_counter() - t0) / resets * 1e3
            t0 = time.perf_counter()
            for a in actions:
                env.step(a)
            step_ms = (time.perf_counter() - t0) / steps * 1e3
            rows.append({"round": r, "hard_reset": flag, "ms_per_reset": reset_ms, "ms_per_step": step_ms})
    df = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    df.to_csv(RESULTS / "reset_cost.csv", index=False)
    wide = df.pivot(index="round", columns="hard_reset", values="ms_per_reset")
    ratios = wide[True] / wide[False]
    reset = {str(k).lower(): float(v) for k, v in wide.median().items()}
    step = float(df["ms_per_step"].median())  # the flag changes only the reset: one step time for both

    def share(ms: float, horizon: int) -> float:
        return ms / (ms + horizon * step)

    summary = {"ms_per_reset_median": reset, "ms_per_step_median": step, "ratio_median": float(ratios.median()),
               "ratio_min": float(ratios.min()), "ratio_max": float(ratios.max()),
               "episode_share": {f"horizon_{h}": {k: share(v, h) for k, v in reset.items()} for h in (STUDY_HORIZON, AUTHORS_HORIZON)},
               "rounds": rounds, "resets_per_round": resets, "steps_per_round": steps, "machine": provenance()["machine"]}  # fmt: skip
    (RESULTS / "reset_cost.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"reset: hard {reset['true']:.1f} ms, soft {reset['false']:.1f} ms ({summary['ratio_median']:.1f}x, rounds "
          f"{summary['ratio_min']:.1f}-{summary['ratio_max']:.1f}x); a step {step:.2f} ms; a hard reset is "
          f"{share(reset['true'], AUTHORS_HORIZON):.1%} of a {AUTHORS_HORIZON}-step episode, a soft one {share(reset['false'], AUTHORS_HORIZON):.1%}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--resets", type=int, default=10)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    for name in ("rounds", "resets", "steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be at least 1, got {getattr(args, name)}")
    main(args.rounds, args.resets, args.steps)
