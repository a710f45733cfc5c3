"""Where EECL's hash grid starts to pay: the full scan against the grid, memory size by size.

``NoveltyIndex`` scans every stored state up to ``grid_from`` states and switches to its hash
grid beyond. This times both on the same stream (real Lift states from ``eecl_cost.py``'s cache,
and random 60-D states), with the memory full, so ``grid_from`` can be set where they cross.

    python benchmarks/eecl_grid_crossover.py [--sizes 1000 1500 2000 3000 4000]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import time

import numpy as np
import pandas as pd

from eecl_cost import RESULTS, lift_states
from eecl_lite.eecl import EECL, NoveltyIndex


def us_per_step(stream: np.ndarray, size: int, grid: bool, steps: int) -> float:
    default = NoveltyIndex.grid_from
    NoveltyIndex.grid_from = size if grid else 10**12  # the grid is built when the memory reaches grid_from
    try:
        m = EECL(60, 0.1, 0.75, 0.997, size)
        for s in stream[:size]:
            m.bonus(s)
        assert (m._index._axes is not None) == grid
        start = time.perf_counter()
        for s in stream[size : size + steps]:
            m.bonus(s)
        return (time.perf_counter() - start) / steps * 1e6
    finally:
        NoveltyIndex.grid_from = default


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 1500, 2000, 3000, 4000])
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    need = max(args.sizes) + args.steps
    streams = {"lift": lift_states(102_000)[:need], "random": np.random.default_rng(0).uniform(-1, 1, size=(need, 60))}
    rows = []
    for kind, stream in streams.items():
        for size in args.sizes:
            scan = us_per_step(stream, size, False, args.steps)
            grid = us_per_step(stream, size, True, args.steps)
            rows.append({"states": kind, "max_states": size, "scan_us": scan, "grid_us": grid})
            print(f"{kind:6s} {size:>5d} states: scan {scan:6.1f} µs/step, grid {grid:6.1f} µs/step")
    RESULTS.mkdir(exist_ok=True)
    pd.DataFrame(rows).to_csv(RESULTS / "eecl_grid_crossover.csv.tmp", index=False)
    (RESULTS / "eecl_grid_crossover.csv.tmp").replace(RESULTS / "eecl_grid_crossover.csv")
    print(f"eecl_lite switches to the grid at NoveltyIndex.grid_from = {NoveltyIndex.grid_from} states")


if __name__ == "__main__":
    main()
