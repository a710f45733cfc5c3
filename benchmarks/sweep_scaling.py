"""How many training processes a study sweep should run on this machine: one study run alone
against two at once, on the study's own configuration (Lift, horizon 500, the authors'
observation set), beside what the machine gives two processes on pure matrix products and on
pure Python.

Two vCPUs may be two cores or two threads of one. If they were threads of one core, two
processes would do little more work than one, and each run would take nearly twice as long
beside another as alone; a checkpoint lives only on the machine that wrote it, so one run at a
time would then be the way to finish a long run within a sitting. Each process is timed from
entering ``train()`` to its return, for ``steps`` training steps after the 1000-step warm-up,
whose cost (timed the same way, alone and in pairs) is taken off. Evaluation time is excluded
(one episode at step 0 and one at the end), so these are training rates early in a run, not a
study run's overall rate. Every measurement is kept, per CPU type, in
``results/sweep_scaling.json``: hosts of one type have differed.

    python benchmarks/sweep_scaling.py [--steps 3000]

Needs a quiet machine: pause the sweep first (``make pause PROFILE=study``).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import multiprocessing as mp
import tempfile
import time
from pathlib import Path

from throughput import spin  # the machine's own scaling, measured the same way

RESULTS = Path(__file__).resolve().parent / "results"
WARMUP = 1000  # the study's uniform-random warm-up: timed apart, so only training steps count


def study_steps(total: int) -> dict:
    """Wall seconds of ``total`` steps of a study TD3 run (evaluation time excluded), and when it ran."""
    import torch

    torch.set_num_threads(1)
    from eecl_lite.experiments import base_config
    from eecl_lite.train import train

    config = base_config("study").replace(method="td3", seed=0, total_steps=total, eval_every=10**9, eval_episodes=1)
    with tempfile.TemporaryDirectory() as tmp:
        began = time.time()
        result = json.loads((train(config, tmp, progress=False) / "result.json").read_text())
        ended = time.time()
    return {"train_s": result["wall_s"] - result["time_s"]["eval"], "began": began, "ended": ended, "pid": os.getpid()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=3000, help="timed training steps after the warm-up")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f"--steps must be >= 1, got {args.steps}")
    full = WARMUP + args.steps
    from eecl_lite.run_folder import cpu_type, provenance

    began = provenance()  # before the timing, so its "started" is when the measurement began
    # every timed run in a fresh process, so none inherits another's warmed-up torch: one at a time, then two at once
    with mp.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
        warm = pool.apply(study_steps, (WARMUP,))
        one = pool.apply(study_steps, (full,))
        machine_one = {kind: pool.apply(spin, (kind,)) for kind in ("matrix products", "pure Python")}
    with mp.get_context("spawn").Pool(2, maxtasksperchild=1) as pool:
        warm_pair = pool.map(study_steps, [WARMUP, WARMUP], chunksize=1)
        pair = pool.map(study_steps, [full, full], chunksize=1)
        machine_two = {kind: sum(pool.map(spin, [kind] * 2, chunksize=1)) for kind in ("matrix products", "pure Python")}
    if pair[0]["pid"] == pair[1]["pid"]:
        raise SystemExit("the two concurrent runs landed in one process; the scaling figure would be meaningless")
    overlap = min(p["ended"] for p in pair) - max(p["began"] for p in pair)
    if overlap <= 0:
        raise SystemExit("the two runs did not overlap; the scaling figure would be meaningless")
    # training steps per second after the warm-up (its cost, timed the same way on each side, taken off)
    alone = args.steps / (one["train_s"] - warm["train_s"])
    warm_two = sum(p["train_s"] for p in warm_pair) / 2
    each_of_two = [args.steps / (p["train_s"] - warm_two) for p in pair]
    entry = {
        "provenance": began,
        "steps": args.steps,
        "one_process_steps_per_s": alone,
        "two_processes_steps_per_s_each": each_of_two,
        "ratio": sum(each_of_two) / alone,
        "overlap_fraction": overlap / (max(p["ended"] for p in pair) - min(p["began"] for p in pair)),
        "machine": {kind: machine_two[kind] / machine_one[kind] for kind in machine_one},
    }  # fmt: skip
    path = RESULTS / "sweep_scaling.json"
    kept = json.loads(path.read_text()) if path.exists() else {}
    kept.setdefault(cpu_type(), []).append(entry)  # appended, not replaced: two hosts of one type can scale differently
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "sweep_scaling.json.tmp").write_text(json.dumps(kept, indent=2) + "\n")
    (RESULTS / "sweep_scaling.json.tmp").replace(path)
    print(f"{cpu_type()}: one process {alone:.1f} steps/s; two at once {each_of_two[0]:.1f} + {each_of_two[1]:.1f} steps/s "
          f"({entry['ratio']:.2f}x the work of one; the machine gives {entry['machine']['matrix products']:.2f}x on matrix products, "
          f"{entry['machine']['pure Python']:.2f}x on pure Python).")


if __name__ == "__main__":
    main()
