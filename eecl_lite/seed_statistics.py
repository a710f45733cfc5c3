"""The plan's statistics (book/05_plan.md), on one number per run: seeds are the unit.

IQMs with stratified or paired bootstrap intervals and the probability of improvement (as in
rliable), performance profiles, the smallest detectable effect (of two groups of seeds, and of
a paired t-test on few seed pairs) and the seed count it implies, and Holm's correction. Only
numpy and scipy: the sweep applies the plan's seed rule with these too, so they sit below
everything that trains or plots (``report`` builds the book's sentences and figures on them).
Not named ``statistics``: run as a script from this folder, that would shadow the standard
library's module, which seaborn imports.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

__all__ = ["iqm", "iqm_difference", "probability_of_improvement", "performance_profile", "min_detectable_effect",
           "paired_min_detectable_effect", "seeds_needed", "holm", "Comparison", "compare", "STATISTICS", "DESCRIPTIVE_BELOW",
           "Verdict", "verdicts", "upper_bound", "trimmed_interval"]

#: What ``compare`` can compare: the interquartile mean or the plain mean of the per-seed scores.
STATISTICS = ("iqm", "mean")
#: Fewer seeds (or pairs) than this are described, never tested: ``Comparison.descriptive``.
DESCRIPTIVE_BELOW = 5
#: The share cut from each end for the IQM (scipy's ``trim_mean`` rounds the count down).
_TRIM = 0.25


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


# -- the calibrated comparison --------------------------------------------------------------------
@dataclass(frozen=True)
class Comparison:
    """One comparison of method b against method a over seeds.

    ``estimate`` is statistic(b) - statistic(a); ``low`` and ``high`` bound the two-sided
    1 - ``alpha`` interval and ``p_value`` is the matching two-sided test (the interval excludes 0
    exactly when ``p_value < alpha``). ``method`` names what was computed. ``descriptive`` is true
    below ``DESCRIPTIVE_BELOW`` seeds: the numbers are printed, no verdict is drawn from them.
    """

    estimate: float
    low: float
    high: float
    p_value: float
    method: str
    statistic: str
    paired: bool
    alpha: float
    n_a: int
    n_b: int
    df: float

    @property
    def descriptive(self) -> bool:
        return min(self.n_a, self.n_b) < DESCRIPTIVE_BELOW

    @property
    def rejects(self) -> bool:
        """Whether the test rejects 'no difference' at ``alpha`` (never when descriptive)."""
        return not self.descriptive and self.p_value < self.alpha


def _winsorized(x: np.ndarray, g: int) -> np.ndarray:
    """``x`` with its g smallest values raised to the (g+1)-th and its g largest lowered likewise."""
    s = np.sort(x)
    return np.clip(x, s[g], s[len(x) - g - 1])


def compare(a: Sequence[float], b: Sequence[float], *, paired: bool, statistic: str = "iqm", alpha: float = 0.05) -> Comparison:
    """statistic(b) - statistic(a) with a two-sided 1 - ``alpha`` interval and p-value.

    The methods are t-based and deterministic (no resampling, so no random stream to seed), and
    each was chosen because it holds its level on few seeds: ``tests/test_seed_statistics.py``
    simulates null data (normal and lognormal, 5 and 10 seeds) and requires at most 7% false
    rejections at the nominal 5%. A percentile bootstrap of the IQM on 5 pairs rejects about 11%.

    * mean, paired: the paired t interval on the per-seed differences (df n - 1).
    * mean, unpaired: Welch's t interval (Welch-Satterthwaite df).
    * iqm, unpaired: Yuen's trimmed-mean t (25% cut from each end, winsorised variances, Welch df).
    * iqm, paired: Yuen's test for dependent trimmed means (winsorised covariance, df = n - 2g - 1).

    With 5 seeds the IQM keeps 3 values, so its test has 2 degrees of freedom: wide, honestly so.

    :param a: per-seed scores of the reference method (e.g. TD3).
    :param b: per-seed scores of the method compared with it (e.g. TD3+EECL); paired: the same
        seeds in the same order.
    :raises ValueError: a sequence is too short or not finite, paired lengths differ, or an
        argument is out of range.
    """
    if statistic not in STATISTICS:
        raise ValueError(f"statistic must be one of {', '.join(STATISTICS)}, got {statistic!r}")
    if not (isinstance(alpha, float | int) and 0 < alpha < 1):
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    x, y = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    for name, v in (("a", x), ("b", y)):
        if len(v) < 2 or not np.isfinite(v).all():
            raise ValueError(f"compare: {name} needs at least 2 finite scores, got {v.tolist()}")
    if paired and len(x) != len(y):
        raise ValueError(f"compare: paired scores need one of each method per seed, got {len(x)} and {len(y)}")
    if statistic == "mean":
        estimate = float(y.mean() - x.mean())
        if paired:
            se, df, method = float(np.std(y - x, ddof=1) / math.sqrt(len(x))), len(x) - 1.0, "paired t"
        else:
            va, vb = np.var(x, ddof=1) / len(x), np.var(y, ddof=1) / len(y)
            se = float(math.sqrt(va + vb))
            df = float((va + vb) ** 2 / (va**2 / (len(x) - 1) + vb**2 / (len(y) - 1))) if va + vb > 0 else len(x) + len(y) - 2.0
            method = "Welch t"
    else:
        estimate = iqm(y) - iqm(x)
        if paired:
            n = len(x)
            g = int(_TRIM * n)
            h = n - 2 * g
            if h < 2:
                raise ValueError(f"compare: the IQM of {n} scores keeps {h}; a test needs at least 2")
            c = np.cov(_winsorized(x, g), _winsorized(y, g), ddof=1)
            se = float(math.sqrt(max(c[0, 0] + c[1, 1] - 2 * c[0, 1], 0.0) * (n - 1) / (h * (h - 1))))
            df, method = h - 1.0, "paired Yuen t (IQM)"
        else:
            d, dfs = [], []
            for v in (x, y):
                n = len(v)
                g = int(_TRIM * n)
                h = n - 2 * g
                if h < 2:
                    raise ValueError(f"compare: the IQM of {n} scores keeps {h}; a test needs at least 2")
                d.append(float((n - 1) * np.var(_winsorized(v, g), ddof=1) / (h * (h - 1))))
                dfs.append(h - 1.0)
            se = math.sqrt(d[0] + d[1])
            df = (d[0] + d[1]) ** 2 / (d[0] ** 2 / dfs[0] + d[1] ** 2 / dfs[1]) if se > 0 else dfs[0] + dfs[1]
            method = "Yuen t (IQM)"
    if se > 0:
        half = float(stats.t.ppf(1 - alpha / 2, df)) * se
        p = float(2 * stats.t.sf(abs(estimate) / se, df))
    else:
        # No spread left to test against. Only when the raw scores themselves leave no doubt (every
        # pair's difference the same, or every score alike within each method) is the difference
        # certain; a winsorised spread of zero over raw scores that vary says nothing, so no rejection.
        certain = bool(np.all(y - x == y[0] - x[0])) if paired else bool(np.ptp(x) == 0 and np.ptp(y) == 0)
        if certain:
            half, p = 0.0, (1.0 if estimate == 0 else 0.0)
        else:
            half, p = math.inf, 1.0
    return Comparison(estimate, estimate - half, estimate + half, min(p, 1.0), method, statistic, paired, float(alpha), len(x), len(y), float(df))


def upper_bound(a: Sequence[float], b: Sequence[float], *, paired: bool, statistic: str = "iqm", level: float = 0.95) -> float:
    """The one-sided ``level`` upper confidence bound on statistic(b) - statistic(a): on this
    evidence b exceeds a by at most this much (the upper end of the two-sided 2·level - 1 interval)."""
    if not 0.5 < level < 1:
        raise ValueError(f"level must be in (0.5, 1), got {level!r}")
    return compare(a, b, paired=paired, statistic=statistic, alpha=2 * (1 - level)).high


def trimmed_interval(values: Sequence[float], alpha: float = 0.05) -> tuple[float, float]:
    """The two-sided 1-alpha interval of one group's IQM (Tukey-McLaughlin: a t interval on the
    25%-trimmed mean with the winsorised variance, h - 1 degrees of freedom for the h values kept);
    the figures' bands, in the same family as ``compare``. Infinite below 2 kept values."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    g = int(_TRIM * n)
    h = n - 2 * g
    centre = iqm(x) if n else math.nan
    if h < 2:
        return -math.inf, math.inf
    se = math.sqrt((n - 1) * np.var(_winsorized(x, g), ddof=1) / (h * (h - 1)))
    half = float(stats.t.ppf(1 - alpha / 2, h - 1)) * se
    return centre - half, centre + half


# -- one verdict rule ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Verdict:
    """The words one comparison of a family earns: ``word`` is the direction word only where the
    Holm-corrected test rejects, else "inconclusive"; ``leaning`` describes the point estimate."""

    name: str
    word: str
    p_holm: float | None
    comparison: Comparison
    leaning: str

    @property
    def conclusive(self) -> bool:
        return self.word != "inconclusive"

    def sentence(self) -> str:
        c = self.comparison
        test = "descriptive only (too few seeds for a test)" if self.p_holm is None else f"Holm-adjusted p = {self.p_holm:.3f}"
        return (f"{self.name}: {self.word} ({c.estimate:+.1f}, {100 * (1 - c.alpha):.0f}% interval [{c.low:.1f}, {c.high:.1f}], "
                f"{c.method}, {test}; the point estimate {self.leaning})")


def verdicts(family: Mapping[str, Comparison], words: Mapping[str, tuple[str, str]] | None = None,
             alpha: float = 0.05) -> dict[str, Verdict]:  # fmt: skip
    """Turn a family of comparisons into words, with Holm's correction across the family.

    ``words[name]`` is (word if b is above a, word if below): "higher"/"lower" by default,
    e.g. ("slower", "faster") for steps to a return. A direction word is given only where the
    corrected test rejects at ``alpha``; otherwise the verdict is "inconclusive" and ``leaning``
    says which way the point estimate falls, as an estimate. Descriptive comparisons (too few
    seeds) join no family and are never given a direction word.
    """
    words = dict(words or {})
    if any(c.alpha != alpha for c in family.values()):
        raise ValueError(f"verdicts: every comparison's interval must be at the family's level alpha = {alpha}")
    tested = [k for k, c in family.items() if not c.descriptive]
    adjusted = dict(zip(tested, holm([family[k].p_value for k in tested]))) if tested else {}
    out: dict[str, Verdict] = {}
    for name, c in family.items():
        up, down = words.get(name, ("higher", "lower"))
        p = float(adjusted[name]) if name in adjusted else None
        word = (up if c.estimate > 0 else down) if p is not None and p < alpha and c.estimate != 0 else "inconclusive"
        side = up if c.estimate > 0 else down
        if c.estimate == 0:
            leaning = "is 0"
        elif p is None:
            leaning = f"leans {side}, on too few seeds for a test"
        else:
            leaning = f"leans {side}, which this test does not establish" if word == "inconclusive" else f"is {side}"
        out[name] = Verdict(name, word, p, c, leaning)
    return out


# -- command line ------------------------------------------------------------------------------------
def _read_scores(path: str, column: str | None) -> tuple[list[float], list[str] | None]:
    """Per-seed scores from a CSV: one number per line, or a header with ``column`` (default:
    the last column) and, if present, a ``seed`` column to pair by."""
    import pandas as pd

    try:
        frame = pd.read_csv(path)
    except (OSError, ValueError) as err:
        raise SystemExit(f"seed_statistics: cannot read {path}: {err}") from None
    try:
        float(frame.columns[-1])
        frame = pd.read_csv(path, header=None)  # no header: the first line is a score
    except ValueError:
        pass
    name = column if column is not None else frame.columns[-1]
    if name not in frame.columns:
        raise SystemExit(f"seed_statistics: {path} has no column {name!r} (it has {', '.join(map(str, frame.columns))})")
    scores = pd.to_numeric(frame[name], errors="coerce")
    if scores.isna().any():
        bad = frame[name][scores.isna()].tolist()[:3]
        raise SystemExit(f"seed_statistics: {path} column {name!r} holds values that are not numbers: {bad}")
    seeds = [str(s) for s in frame["seed"]] if "seed" in frame.columns else None
    return scores.astype(float).tolist(), seeds


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m eecl_lite.seed_statistics A.csv B.csv [--paired]``: compare(A, B) on anyone's scores."""
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.seed_statistics", description=(
        "Compare per-seed scores of method B against method A (B - A) with the calibrated intervals of eecl_lite.seed_statistics.compare. "
        "Each CSV holds one score per seed: one number per line, or a header with a score column (--column, default the last) "
        "and optionally a 'seed' column, by which --paired matches the rows."))  # fmt: skip
    parser.add_argument("a", help="CSV of method A's per-seed scores (the reference)")
    parser.add_argument("b", help="CSV of method B's per-seed scores")
    parser.add_argument("--paired", action="store_true", help="the two methods share seeds (matched by a 'seed' column, else by row)")
    parser.add_argument("--statistic", choices=STATISTICS, default="iqm", help="what is compared (default: iqm)")
    parser.add_argument("--alpha", type=float, default=0.05, help="two-sided level (default 0.05: a 95%% interval)")
    parser.add_argument("--column", default=None, help="the score column of both files (default: the last column)")
    args = parser.parse_args(argv)
    a, seeds_a = _read_scores(args.a, args.column)
    b, seeds_b = _read_scores(args.b, args.column)
    if args.paired and (seeds_a is None) != (seeds_b is None):
        raise SystemExit("seed_statistics: --paired needs a 'seed' column in both files or in neither (then rows pair in order)")
    if args.paired and seeds_a is not None and seeds_b is not None:
        for path, seeds in ((args.a, seeds_a), (args.b, seeds_b)):
            if len(set(seeds)) != len(seeds):
                raise SystemExit(f"seed_statistics: {path} lists a seed twice; --paired needs one score per seed")
        if sorted(seeds_a) != sorted(seeds_b):
            raise SystemExit(f"seed_statistics: --paired needs the same seeds in both files; only in A: {sorted(set(seeds_a) - set(seeds_b))}, "
                             f"only in B: {sorted(set(seeds_b) - set(seeds_a))}")  # fmt: skip
        by_seed = dict(zip(seeds_b, b))
        b = [by_seed[s] for s in seeds_a]
    try:
        c = compare(a, b, paired=args.paired, statistic=args.statistic, alpha=args.alpha)
    except ValueError as err:
        raise SystemExit(f"seed_statistics: {err}") from None
    level = 100 * (1 - c.alpha)
    print(f"{c.statistic}(B) - {c.statistic}(A) = {c.estimate:.4g}   {level:g}% interval [{c.low:.4g}, {c.high:.4g}]   "
          f"p = {c.p_value:.3g}   ({c.method}, df {c.df:.3g}, n = {c.n_a} and {c.n_b})")  # fmt: skip
    if c.descriptive:
        print(f"fewer than {DESCRIPTIVE_BELOW} seeds: descriptive only, no verdict")
    return 0


if __name__ == "__main__":
    sys.exit(main())
