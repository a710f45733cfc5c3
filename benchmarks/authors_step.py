"""The paper's own setting's training step against the study's, measured side by side.

The authors' setting runs robosuite 1.4.0 (JOINT_VELOCITY, 300-step episodes, a hard reset that
rebuilds the model at every episode) under its own interpreter (``make setup-authors``); the
study runs robosuite 1.5.2's fast backend (OSC_POSE, 500-step episodes, ``hard_reset=False``).
Each round trains one short TD3+EECL run of each setting (the paper's TD3, the study's
observation set) in turn, alternating which goes first, as whole processes, and reads the phase
timers every run records in its ``result.json`` (``env``: the environment's step and resets,
``update``, ``act``, ``sample``, ``eecl``, ``eval``). The reset's own cost is what the
``env`` timer of the authors' setting holds beyond its steps; ``reset_cost.py`` measures it apart.
Writes benchmarks/results/authors_step.csv (one row per round and setting) and
authors_step.json (medians, the ratio per round and the share of each phase).

    python benchmarks/authors_step.py [--rounds 3] [--steps 3000]

Run it on a quiet machine: a training sweep beside it changes both settings' times.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

RESULTS = Path(__file__).resolve().parent / "results"
PHASES = ("env", "act", "sample", "update", "bonus", "eval")


def configs(steps: int) -> dict:
    from eecl_lite import RunConfig
    from eecl_lite.tasks.lift_authors import FIELDS as AUTHORS_SETTING

    common = dict(env="Lift", method="eecl", seed=0, total_steps=steps, eval_every=steps, eval_episodes=1, observation_set="robosuite-1.4.0")
    return {"study": RunConfig(**common, horizon=500),
            "authors": RunConfig(**{**common, **AUTHORS_SETTING})}  # fmt: skip


def python_of(setting: str) -> str:
    from eecl_lite.authors_lift import authors_python

    return authors_python() if setting == "authors" else sys.executable


def one(setting: str, config, tmp: Path) -> dict:
    store = tmp / f"{setting}-{time.time_ns()}"
    env = {**os.environ, "EECL_LITE_CHECKPOINTS": str(tmp / "checkpoints")}
    cmd = [python_of(setting), "-m", "eecl_lite", "train", *config.to_argv(), "--out", str(store), "--no-progress"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    result = json.loads((store / config.run_id() / "result.json").read_text())
    timers = result["time_s"]
    training = sum(timers[k] for k in PHASES if k != "eval")
    return {"setting": setting, "process_s": wall, "train_s": training, "steps": result["steps"], "episodes": result["episodes"],
            "ms_per_step": 1e3 * training / result["steps"], **{f"{k}_s": timers[k] for k in PHASES}}  # fmt: skip


def main(rounds: int, steps: int) -> None:
    from eecl_lite.run_folder import provenance

    cfgs = configs(steps)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for setting in (("authors", "study") if r % 2 == 0 else ("study", "authors")):
                rows.append({"round": r, **one(setting, cfgs[setting], Path(tmp))})
                print(f"round {r} {setting}: {rows[-1]['ms_per_step']:.1f} ms per training step", flush=True)
    frame = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    frame.to_csv(RESULTS / "authors_step.csv", index=False)
    wide = frame.pivot(index="round", columns="setting", values="ms_per_step")
    med = frame.groupby("setting").median(numeric_only=True)
    share = {s: {k: float(med.loc[s, f"{k}_s"] / med.loc[s, "train_s"]) for k in PHASES if k != "eval"} for s in med.index}
    summary = {
        "steps": steps, "rounds": rounds, "ms_per_step": {s: float(med.loc[s, "ms_per_step"]) for s in med.index},
        "ratio_authors_over_study": [float(x) for x in (wide["authors"] / wide["study"])],
        "ratio_median": float(np.median(wide["authors"] / wide["study"])), "share_of_training_time": share,
        "steps_per_s": {s: float(1e3 / med.loc[s, "ms_per_step"]) for s in med.index},
        "provenance": provenance(),
    }  # fmt: skip
    (RESULTS / "authors_step.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "provenance"}, indent=1))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    main(args.rounds, args.steps)
