"""How often each interval excludes zero on null data of few seeds: the percentile bootstrap the plan named, and compare().

Null datasets as `tests/test_seed_statistics.py` draws them (both methods from one distribution,
normal or lognormal at the study's spread, 100 ± 55; paired cells share half their variance by
seed), 2,000 per cell at 5 and 10 seeds. For each: the IQM difference's 95% percentile-bootstrap
interval (10,000 resamples, paired and unpaired, as `seed_statistics.iqm_difference` computes it)
and `seed_statistics.compare` (IQM and mean, paired and unpaired). Writes
benchmarks/results/calibration.json: the share of datasets whose interval excludes zero, per
method and cell (nominal 5%).

    python benchmarks/calibration.py [--datasets 2000] [--resamples 10000]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

RESULTS = Path(__file__).resolve().parent / "results"
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.test_seed_statistics import DATASETS, _null_datasets  # the test's own null data  # noqa: E402


def bootstrap_excludes(a: np.ndarray, b: np.ndarray, paired: bool, resamples: int, rng: np.random.Generator) -> bool:
    n = len(a)
    if paired:
        idx = rng.integers(0, n, (resamples, n))
        boot = stats.trim_mean(b[idx], 0.25, axis=1) - stats.trim_mean(a[idx], 0.25, axis=1)
    else:
        boot = stats.trim_mean(b[rng.integers(0, n, (resamples, n))], 0.25, axis=1) - stats.trim_mean(a[rng.integers(0, n, (resamples, n))], 0.25, axis=1)
    low, high = np.percentile(boot, [2.5, 97.5])
    return bool(low > 0 or high < 0)


def main(datasets: int, resamples: int) -> None:
    from eecl_lite.seed_statistics import compare

    out: dict[str, dict[str, float]] = {}
    for dist in ("normal", "lognormal"):
        for n in (5, 10):
            for paired in (True, False):
                cell = f"{dist}, n={n}, {'paired' if paired else 'unpaired'}"
                rng = np.random.default_rng([7, n, int(paired), len(dist)])
                a, b = _null_datasets(dist, n, paired, rng)
                a, b = a[:datasets], b[:datasets]
                boot_rng = np.random.default_rng(0)
                rates = {"percentile bootstrap (IQM)": float(np.mean([bootstrap_excludes(x, y, paired, resamples, boot_rng) for x, y in zip(a, b)]))}
                for statistic in ("iqm", "mean"):
                    results = [compare(x, y, paired=paired, statistic=statistic) for x, y in zip(a, b)]
                    rates[f"compare: {results[0].method}"] = float(np.mean([r.low > 0 or r.high < 0 for r in results]))
                out[cell] = rates
                print(cell, {k: f"{v:.1%}" for k, v in rates.items()}, flush=True)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "calibration.json").write_text(json.dumps({"datasets": datasets, "resamples": resamples, "nominal": 0.05, "rates": out}, indent=1) + "\n")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", type=int, default=DATASETS)
    parser.add_argument("--resamples", type=int, default=10_000)
    args = parser.parse_args()
    main(args.datasets, args.resamples)
