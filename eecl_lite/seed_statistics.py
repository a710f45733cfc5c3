"""The plan's statistics (book/plan.md), on one number per run: seeds are the unit.

IQMs with stratified or paired bootstrap intervals and the probability of improvement (as in
rliable), performance profiles, the smallest detectable effect (of two groups of seeds, and of
a paired t-test on few seed pairs) and the seed count it implies, and Holm's correction. Only
numpy and scipy: the sweep applies the plan's seed rule with these too, so they sit below
everything that trains or plots (``report`` builds the book's sentences and figures on them).
Not named ``statistics``: run as a script from this folder, that would shadow the standard
library's module, which seaborn imports.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import optimize, stats

__all__ = ["iqm", "iqm_difference", "probability_of_improvement", "performance_profile", "min_detectable_effect",
           "paired_min_detectable_effect", "seeds_needed", "holm"]


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the middle 50% (scipy's trim_mean, as rliable's; the 25% cut
    at each end rounds down to whole values, so of 5 values it keeps the middle 3)."""
    return float(stats.trim_mean(np.asarray(values, dtype=float), 0.25))


def iqm_difference(a: Sequence[float], b: Sequence[float], n_boot: int = 10_000, seed: int = 0, paired: bool = False) -> dict[str, float]:
    """IQM(b) - IQM(a) with a 95% stratified bootstrap interval: runs are resampled within each
    method (``paired``: seed pairs are resampled together, for methods that share seeds)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rng = np.random.default_rng(seed)
    if paired:
        if len(a) != len(b):
            raise ValueError(f"paired comparison needs one run of each method per seed, got {len(a)} and {len(b)}")
        idx = rng.integers(0, len(a), (n_boot, len(a)))
        boot = stats.trim_mean(b[idx], 0.25, axis=1) - stats.trim_mean(a[idx], 0.25, axis=1)
    else:
        boot = stats.trim_mean(rng.choice(b, (n_boot, len(b))), 0.25, axis=1) - stats.trim_mean(rng.choice(a, (n_boot, len(a))), 0.25, axis=1)
    low, high = np.percentile(boot, [2.5, 97.5])
    return {"diff": iqm(b) - iqm(a), "ci_low": float(low), "ci_high": float(high), "n_a": len(a), "n_b": len(b)}


def probability_of_improvement(a: Sequence[float], b: Sequence[float]) -> float:
    """P(a run of b scores higher than a run of a), ties counting half (rliable's definition)."""
    a, b = np.asarray(a, dtype=float)[:, None], np.asarray(b, dtype=float)[None, :]
    return float(np.mean((b > a) + 0.5 * (b == a)))


def performance_profile(scores: Sequence[float], thresholds: Sequence[float]) -> np.ndarray:
    """The fraction of runs scoring above each threshold."""
    s = np.asarray(scores, dtype=float)[:, None]
    return (s > np.asarray(thresholds, dtype=float)[None, :]).mean(axis=0)


def min_detectable_effect(sd_a: float, sd_b: float, n_a: int, n_b: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest difference of means a two-sided test at ``alpha`` detects with ``power``,
    given the seed-to-seed standard deviations and seed counts (normal approximation)."""
    if n_a < 1 or n_b < 1:
        raise ValueError(f"min_detectable_effect needs at least one seed per method, got n_a={n_a} and n_b={n_b}")
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)
    return float(z * np.sqrt(sd_a**2 / n_a + sd_b**2 / n_b))


def paired_min_detectable_effect(sd_diff: float, pairs: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest mean paired difference a two-sided paired t-test at ``alpha`` detects with
    ``power`` on ``pairs`` seed pairs whose differences have standard deviation ``sd_diff``.
    Exact, from the noncentral t distribution: with the 2-3 pairs of an ablation the normal
    approximation of ``min_detectable_effect`` would promise effects half this size or less."""
    if pairs < 2:
        raise ValueError(f"paired_min_detectable_effect needs at least 2 pairs, got {pairs}")
    if not (np.isfinite(sd_diff) and sd_diff >= 0):
        raise ValueError(f"paired_min_detectable_effect needs a finite sd_diff >= 0, got {sd_diff!r}")
    if not (0 < alpha < power < 1):  # at alpha >= power a test with no effect at all would already do
        raise ValueError(f"paired_min_detectable_effect needs 0 < alpha < power < 1, got alpha={alpha!r} and power={power!r}")
    df = pairs - 1
    t = stats.t.ppf(1 - alpha / 2, df)

    def shortfall(nc: float) -> float:
        # the test's power at noncentrality nc = delta sqrt(n) / sd, minus the target; the lower tail
        # P(T < -t | nc) is written as P(T > t | -nc), since scipy's nct.cdf returns NaN far out in it
        return float(stats.nct.sf(t, df, nc) + stats.nct.sf(t, df, -nc)) - power

    high = 2 * t + 10.0
    while not shortfall(high) >= 0:  # high power on one degree of freedom needs more than 2t; NaN stops below too
        high *= 2
        if high > 1e9 or np.isnan(shortfall(high)):
            raise ValueError(f"no noncentrality reaches power {power} with {pairs} pairs at alpha {alpha}")
    return float(optimize.brentq(shortfall, 0.0, high, xtol=1e-10) * sd_diff / np.sqrt(pairs))


def seeds_needed(sd: float, delta: float, alpha: float = 0.05, power: float = 0.8, minimum: int = 5) -> int:
    """The plan's seed count: n = ceil(2 (z_{1-alpha/2} + z_power)^2 sd^2 / delta^2), never below ``minimum``."""
    if not delta > 0 or not np.isfinite(sd):
        raise ValueError(f"seeds_needed needs an effect delta > 0 and a finite sd, got delta={delta!r}, sd={sd!r}")
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)
    return max(minimum, int(np.ceil(2 * z**2 * sd**2 / delta**2)))


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error control), in the input's order."""
    p = np.asarray(pvalues, dtype=float)
    order = np.argsort(p)
    adjusted = np.maximum.accumulate((len(p) - np.arange(len(p))) * p[order])
    out = np.empty_like(p)
    out[order] = np.minimum(adjusted, 1.0)
    return out
