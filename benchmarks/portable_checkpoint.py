"""A real run's portable checkpoint: how small it is, how long rebuilding takes, and whether the
rebuilt checkpoint is the original one.

Takes the newest full checkpoint of one unfinished run of a store (read-only: a sweep may be
training it), packs it, then rebuilds it as a machine without the cache would: a fresh
environment, fresh modules, the record's actions (``eecl_lite.portable``). Checks that the rebuilt
checkpoint equals the original in every array and number, and writes the sizes and times to
benchmarks/results/portable_checkpoint.json. Timings taken beside a running sweep are upper
bounds; the JSON says what else was running.

    python benchmarks/portable_checkpoint.py --store data/runs --run Lift-eecl-s3-b8bcb2e3b9

The rebuild goes through ``train``, as a resume on a machine without the cache does; it trains
one more episode after the rebuilt step before it stops, and ``rebuild_s`` is the time the run
itself records for the rebuild (``progress.json``'s sitting).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import torch

from eecl_lite import checkpoints, portable
from eecl_lite import run_folder as rf
from eecl_lite.config import RunConfig
from eecl_lite.train import train

RESULTS = Path(__file__).resolve().parent / "results"


def same(a: object, b: object, where: str = "checkpoint") -> list[str]:
    """Where ``a`` and ``b`` differ (arrays by dtype, shape and bytes; tensors likewise)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{where}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a for d in same(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{where}: lengths {len(a)} and {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in same(x, y, f"{where}[{i}]")]
    if isinstance(a, torch.Tensor):
        a, b = a.numpy(), b.numpy() if isinstance(b, torch.Tensor) else b
    if isinstance(a, np.ndarray):
        ok = isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
        return [] if ok else [f"{where}: arrays differ"]
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return []
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def main(argv: list[str] | None = None) -> dict[str, object]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--store", default="data/runs")
    parser.add_argument("--run", required=True, help="run id of an unfinished run with a checkpoint here")
    parser.add_argument("--checkpoint-dir", default=None)
    parser.add_argument("--beside", default="nothing", help="what else ran on the machine, for the record")
    parser.add_argument("--out", type=Path, default=RESULTS / "portable_checkpoint.json", help="where the measurement is written")
    args = parser.parse_args(argv)

    source = checkpoints.checkpoint_dir(args.store, args.run, args.checkpoint_dir)
    found = checkpoints.files(source)
    if not found:
        raise SystemExit(f"no checkpoint of {args.run} in {source}: run the benchmark on a machine that trained it")
    full_bytes = found[0].stat().st_size
    original = torch.load(found[0], weights_only=False, map_location="cpu")
    config, step = RunConfig.from_dict(original["meta"]["config"]), int(original["t"])
    longest = max((int(row["length"]) for row in original["episodes"]), default=0)
    if config.total_steps - step <= longest:  # the episode after the rebuild could finish the run and drop its checkpoints
        raise SystemExit(f"{args.run} is at step {step:,} of {config.total_steps:,}, within one episode of its end: "
                         "benchmark a run further from its end")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        store, ckpt_root = Path(tmp) / "store", Path(tmp) / "checkpoints"
        run_dir = store / args.run
        run_dir.mkdir(parents=True)
        shutil.copy(Path(args.store) / args.run / rf.CONFIG, run_dir / rf.CONFIG)
        t0 = time.perf_counter()
        portable.write(run_dir, portable.pack(original))
        pack_s = time.perf_counter() - t0
        record_bytes = (run_dir / portable.RECORD).stat().st_size
        # As a machine without the cache resumes it: rebuild, then one more episode, then stop.
        train(config, store, progress=False, checkpoint_root=ckpt_root, stop_at=step)
        rebuild_s = json.loads((run_dir / rf.PROGRESS).read_text())["sittings"][-1]["rebuild_s"]
        at_step = checkpoints.checkpoint_dir(store, args.run, ckpt_root) / f"checkpoint-{step}.pt"
        differences = same(original, torch.load(at_step, weights_only=False, map_location="cpu"))
    summary = {
        "run_id": args.run, "step": step, "full_checkpoint_MB": full_bytes / 2**20, "portable_MB": record_bytes / 2**20,
        "size_ratio": full_bytes / record_bytes, "pack_s": pack_s, "rebuild_s": rebuild_s,
        "rebuild_steps_per_s": step / rebuild_s if rebuild_s else None, "identical": not differences, "differences": differences[:20],
        "cpu_type": rf.cpu_type(), "beside": args.beside, "measured": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    if differences:
        raise SystemExit(f"the rebuilt checkpoint differs from the original: {differences[:5]}")
    return summary


if __name__ == "__main__":
    main()
