"""One run set against another in words: the quick profile's difference of means, the study's
paired and primary comparisons, and families under Holm's correction (``seed_statistics.holm``,
the one implementation), each turned into a verdict the pages print as it is."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from eecl_lite import seed_statistics
from eecl_lite.pairing import scores_by_seed
from eecl_lite.experiments import seed_list
from eecl_lite.report.metrics import SAC_ANCHOR
from eecl_lite.seed_statistics import holm, iqm, min_detectable_effect, paired_min_detectable_effect, probability_of_improvement

__all__ = [
    "compare", "verdict", "interval_side", "paired_verdict", "paired_t_p", "few_pairs_caution", "NOVEL_EVERYWHERE", "PRIMARY_PAIRS", "CLAIM",
    "Verdict", "DIRECTION", "PrimaryComparison", "primary_comparison", "scores_by_seed", "EXTENSION_WHAT", "extension_comparison", "holm_family"
]  # fmt: skip


def compare(a: np.ndarray, b: np.ndarray, n_boot: int = 10_000, seed: int = 0) -> dict[str, float]:
    """Difference of means ``mean(b) - mean(a)``, its bootstrap 95% CI (seeds resampled within
    each group) and Welch's t-test p-value."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) < 2 or len(b) < 2:
        return {"diff": float(np.mean(b) - np.mean(a)), "ci_low": np.nan, "ci_high": np.nan, "p_welch": np.nan, "n_a": len(a), "n_b": len(b)}
    rng = np.random.default_rng(seed)
    boot = rng.choice(b, (n_boot, len(b))).mean(1) - rng.choice(a, (n_boot, len(a))).mean(1)
    low, high = np.percentile(boot, [2.5, 97.5])
    p = stats.ttest_ind(b, a, equal_var=False).pvalue if np.std(a) + np.std(b) > 0 else np.nan
    return {"diff": float(b.mean() - a.mean()), "ci_low": float(low), "ci_high": float(high), "p_welch": float(p), "n_a": len(a), "n_b": len(b)}


def verdict(result: dict[str, float], what: str, metric: str = "final return") -> str:
    """A plain sentence for a ``compare`` result: a difference counts as detected only when the
    bootstrap interval excludes 0 *and* Welch's test gives p < 0.05."""
    d, lo, hi, p = result["diff"], result["ci_low"], result["ci_high"], result["p_welch"]
    adjusted = not np.isnan(result.get("p_holm", np.nan))
    if adjusted:  # a family of tests: the decision uses Holm's adjusted p
        p = result["p_holm"]
    n = f"{result['n_b']:.0f} vs {result['n_a']:.0f} seeds"
    pname = "Holm-adjusted Welch p" if adjusted else "Welch p"
    if np.isnan(lo):
        return f"{what}: {metric} differs by {d:+.3g}, but {n} are too few for an interval."
    ci = f"95% bootstrap CI [{lo:.3g}, {hi:.3g}]"
    if lo <= 0 <= hi:
        return f"{what}: no detectable difference in {metric} ({d:+.3g}; {ci} contains 0; {pname} = {p:.2f}; {n})."
    if not p < 0.05:  # a percentile bootstrap over 3 seeds is too optimistic to stand alone
        return (f"{what}: no detectable difference in {metric} ({d:+.3g}; {ci} excludes 0, but {pname} = {p:.2f}; "
                f"{n}: with so few seeds the bootstrap interval is too narrow to trust on its own).")  # fmt: skip
    direction = "higher" if d > 0 else "lower"
    return (f"{what}: {metric} is {direction} by {abs(d):.3g} ({ci}; {pname} = {p:.2f}; {n}). "
            "With this few seeds, treat it as a lead to test with more seeds, not a settled result.")  # fmt: skip


def interval_side(ci_low: float, ci_high: float, higher_is_better: bool = True) -> str:
    """The plan's one rule for a direction: "better" or "worse" only when the interval of the
    difference (b minus a) excludes zero, else "inconclusive"."""
    better, worse = (ci_low > 0, ci_high < 0) if higher_is_better else (ci_high < 0, ci_low > 0)
    return "better" if better else "worse" if worse else "inconclusive"


def _finite_pairs(a: Sequence[float], b: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Paired scores as arrays, without the pairs where either score is missing: such a pair
    says nothing about the difference."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    return a[keep], b[keep]


def paired_verdict(a: Sequence[float], b: Sequence[float], higher_is_better: bool = True, min_seeds: int = 5) -> dict[str, Any]:
    """A verdict on method b against a over paired seeds: the IQM difference with its calibrated
    paired interval (``seed_statistics.compare``: Yuen's test for dependent trimmed means), and
    "b better" / "b worse" only when that test rejects, else "inconclusive" (always on fewer than
    ``seed_statistics.DESCRIPTIVE_BELOW`` pairs, which are described, not tested). ``provisional``
    when fewer than ``min_seeds`` pairs stand behind it. ``iqm_a`` and ``iqm_b`` are over the same
    pairs (a pair with a missing score is left out); ``p`` is the test's two-sided p."""
    a, b = _finite_pairs(a, b)
    if len(a) < 2:  # one pair (or none): a difference, no interval
        diff = iqm(b) - iqm(a) if len(a) else np.nan
        return {"diff": diff, "ci_low": np.nan, "ci_high": np.nan, "p": np.nan, "method": "none (fewer than 2 pairs)", "n_a": len(a),
                "n_b": len(b), "iqm_a": iqm(a) if len(a) else np.nan, "iqm_b": iqm(b) if len(b) else np.nan, "verdict": "inconclusive",
                "pairs": len(a), "provisional": True}  # fmt: skip
    c = seed_statistics.compare(a, b, paired=True, statistic="iqm")
    verdict = interval_side(c.low, c.high, higher_is_better) if not c.descriptive else "inconclusive"
    return {"diff": c.estimate, "ci_low": c.low, "ci_high": c.high, "p": c.p_value, "method": c.method, "n_a": len(a), "n_b": len(b),
            "iqm_a": iqm(a), "iqm_b": iqm(b), "verdict": verdict, "pairs": len(a), "provisional": len(a) < min_seeds}  # fmt: skip


def paired_t_p(a: Sequence[float], b: Sequence[float]) -> float:
    """The two-sided paired t-test's p for b against a over the pairs where both scores exist:
    1.0 when every difference is zero (nothing to test), NaN on fewer than two pairs."""
    a, b = _finite_pairs(a, b)
    if len(a) < 2:
        return np.nan
    diffs = b - a
    if np.all(diffs == 0):
        return 1.0
    p = float(stats.ttest_rel(b, a).pvalue)
    return p if np.isfinite(p) else 1.0


def few_pairs_caution(a: Sequence[float], b: Sequence[float], alpha: float = 0.05, fmt: str = "+.1f") -> str:
    """What the signs of few pairs can say, for a page where every pair moved the same way: two
    methods that train alike do that with probability 2 · 0.5^n, which stays at or above ``alpha``
    (0.05: up to five pairs), so an exact sign test on so few pairs cannot reach it, and any
    direction rests on the sizes of the differences (the t-based tests of ``seed_statistics``).
    On fewer than five pairs the numbers are described, never tested. A sentence, else "";
    ``fmt`` formats the differences."""
    a, b = _finite_pairs(a, b)
    d = b - a
    n = len(d)
    chance = 2 * 0.5**n
    if n < 2 or chance < alpha or not (np.all(d > 0) or np.all(d < 0)):
        return ""
    listed = ", ".join(f"{x:{fmt}}" for x in d)
    if n < seed_statistics.DESCRIPTIVE_BELOW:
        return (f"With {n} pairs the numbers are a description, not a test: every pair moved the same way ({listed}), which two "
                f"methods that train alike would do in {chance:.0%} of such experiments.")
    return (f"All {n} pairs moved the same way ({listed}); two methods that train alike would do that in {chance:.0%} of such "
            f"experiments, so an exact sign test on {n} pairs cannot reach {alpha:.0%}, and the direction rests on the sizes of the "
            "differences, not on their signs alone.")


#: A novelty test that finds more than this share of states novel selects nothing: its bonus acts
#: as a reward offset that decays with time, not as a signal about novelty (chapters 3, 6 and the ablations).
NOVEL_EVERYWHERE = 0.9


#: The plan's primary comparison needs this many seed pairs for a verdict (book/05_plan.md).
PRIMARY_PAIRS = 5


#: The paper's first claim (a higher return with EECL), as the primary comparison's direction leaves it.
CLAIM = {"EECL helps": "supported", "EECL hurts": "contradicted", "inconclusive": "not shown", None: "not decided yet"}


@dataclass(frozen=True)
class Verdict:
    """What the plan lets the primary comparison say at its budget. ``decided`` is the direction it
    states ("EECL helps", "EECL hurts" or "inconclusive"), None where it states none (an early
    view, too few pairs, a learning gate failed or undecided at the planned budget); ``caveat`` is
    said beside a decided direction (a gate failed at a headline moved by amendment 1); ``text``
    is the verdict as a page prints it."""

    decided: str | None
    caveat: str
    text: str

    @property
    def claim(self) -> str:
        """The paper's first claim by this verdict: "supported", "contradicted", "not shown" or
        "not decided yet", with the caveat beside a direction."""
        word = CLAIM[self.decided]
        return f"{word}, {self.caveat}" if self.caveat and self.decided in ("EECL helps", "EECL hurts") else word

    def __str__(self) -> str:
        return self.text


#: The primary comparison's direction for each side of zero its interval lies on (``interval_side``).
DIRECTION = {"better": "EECL helps", "worse": "EECL hurts", "inconclusive": "inconclusive"}


@dataclass(frozen=True)
class PrimaryComparison:
    """The plan's primary comparison at one budget: TD3 (``td3``) against the paper's TD3+EECL
    (``eecl``), mean evaluation return there on the ``seeds`` both reached, in seed order; the
    IQM difference (TD3+EECL minus TD3) with the registered interval (``ci_low``, ``ci_high``),
    the probability of improvement over seed pairs, and the smallest difference of means these
    seeds can detect. The plan registered an unpaired interval ("runs resampled within each
    method"); ``seed_statistics.compare`` supplies it calibrated (Yuen's trimmed t, since the
    percentile bootstrap the plan named is too narrow on five runs), and the verdict reads it.
    ``paired`` is the interval with the seeds paired, which the study's code used for the verdict
    before 2026-12-24: a deviation from the plan, now stated beside the registered one."""

    budget: int
    seeds: tuple[int, ...]
    td3: np.ndarray
    eecl: np.ndarray
    diff: float
    ci_low: float
    ci_high: float
    p_improvement: float
    mde: float
    paired: tuple[float, float]
    method: str = "Yuen t (IQM)"

    @property
    def direction(self) -> str:
        """"EECL helps" or "EECL hurts" only when the interval excludes zero, else "inconclusive"."""
        return DIRECTION[interval_side(self.ci_low, self.ci_high)]

    def verdict(self, gate: str | None, first_budget: int) -> Verdict:
        """The plan's verdict at this budget, given the learning gate's verdict there (None: an
        early view, never a verdict). It needs ``PRIMARY_PAIRS`` pairs and a passed gate; at a
        headline moved past ``first_budget`` (amendment 1) a failed gate is stated beside it."""
        pairs = len(self.seeds)
        if gate is None:
            return Verdict(None, "", "No verdict (an early view)")
        named = self.direction[0].upper() + self.direction[1:]
        if pairs >= PRIMARY_PAIRS and gate == "passed":
            return Verdict(self.direction, "", named)
        if pairs >= PRIMARY_PAIRS and gate == "failed" and self.budget != first_budget:
            caveat = f"on a TD3 that failed the learning gate at {self.budget:,} steps"
            return Verdict(self.direction, caveat, f"{named}, {caveat}")
        reasons = [f"the plan asks for {PRIMARY_PAIRS} seed pairs, not {pairs}"] if pairs < PRIMARY_PAIRS else []
        reasons += ({"failed": [f"the learning gate at {self.budget:,} steps failed"],
                     "undecided": [f"the learning gate at {self.budget:,} steps is not decided yet"]}.get(gate, []))  # fmt: skip
        return Verdict(None, "", f"No verdict yet ({'; '.join(reasons)}); what the data say so far")

    def _paired_reading(self) -> str:
        """Nothing where the paired interval gives the verdict's direction, else which it gives."""
        other = DIRECTION[interval_side(*self.paired)]
        return "" if other == self.direction else f", which would read {other}"

    def row(self, what: str, verdict: Verdict | str) -> dict[str, Any]:
        """The comparison as one row of a page's verdict table (the numbers ``sentence`` states)."""
        return {"analysis": what, "steps": self.budget, "pairs": len(self.seeds), "IQM TD3": iqm(self.td3), "IQM TD3+EECL": iqm(self.eecl),
                "difference": self.diff, "95% interval (registered, unpaired)": f"[{self.ci_low:.1f}, {self.ci_high:.1f}]",
                "paired (the deviation)": f"[{self.paired[0]:.1f}, {self.paired[1]:.1f}]", "P(TD3+EECL > TD3)": self.p_improvement,
                "MDE": self.mde, "verdict": str(verdict)}  # fmt: skip

    def sentence(self, what: str, verdict: Verdict | str) -> str:
        """The comparison in one paragraph, opening with ``what`` and ``verdict`` in bold."""
        text = (f"**{what}, {self.budget:,} steps. {verdict}** on {len(self.seeds)} paired seeds: IQM TD3 {iqm(self.td3):.1f}, "
                f"TD3+EECL {iqm(self.eecl):.1f}, difference {self.diff:+.1f} (95% interval [{self.ci_low:.1f}, {self.ci_high:.1f}], "
                f"unpaired as the plan registered, by {self.method}; with the seeds paired, the deviation the study's code made, it is "
                f"[{self.paired[0]:.1f}, {self.paired[1]:.1f}]{self._paired_reading()}); "
                f"P(TD3+EECL > TD3) = {self.p_improvement:.2f} over the {len(self.seeds)} seed pairs (TD3+EECL scores higher on "
                f"{int(np.sum(self.eecl > self.td3))} of them). With the two methods' seed-to-seed "
                f"spreads and this seed count the smallest detectable difference of means (α = 0.05, power 0.8) is {self.mde:.1f} "
                "by the normal approximation the plan's seed rule uses; a t-test on this few seeds needs a larger one.")
        if len(self.seeds) < PRIMARY_PAIRS:
            text += f" With {len(self.seeds)} seed pairs the numbers are a description, not a test."
        if self.direction != "inconclusive" and (caution := few_pairs_caution(self.td3, self.eecl)):
            text += f" {caution}"
        if self.budget in SAC_ANCHOR:
            text += (f" For scale, robosuite's SAC benchmark averages {SAC_ANCHOR[self.budget]:.0f} at {self.budget:,} steps "
                     "(5 seeds, its own runs, not this project's).")
        return text


def primary_comparison(evals: pd.DataFrame, budget: int) -> PrimaryComparison | None:
    """The plan's primary comparison at ``budget`` from evaluation rows of TD3 and TD3+EECL runs
    (columns ``method``, ``seed``, ``step``, ``return_mean``), on the seeds where both methods
    have an evaluation there; None when fewer than two seeds do (nothing to pair)."""
    at = evals[(evals["step"] == budget) & np.isfinite(evals["return_mean"])]  # a missing score pairs with nothing
    by = scores_by_seed(at[at["method"].isin(("td3", "eecl"))], "method", f"primary_comparison at step {budget:,}")
    by = {m: by.get(m, pd.Series(dtype=float)) for m in ("td3", "eecl")}
    seeds = tuple(sorted(set(by["td3"].index) & set(by["eecl"].index)))
    if len(seeds) < 2:
        return None
    a, b = by["td3"].loc[list(seeds)].to_numpy(float), by["eecl"].loc[list(seeds)].to_numpy(float)
    registered = seed_statistics.compare(a, b, paired=False, statistic="iqm")  # the plan: runs of each method apart
    paired = seed_statistics.compare(a, b, paired=True, statistic="iqm")
    mde = min_detectable_effect(a.std(ddof=1), b.std(ddof=1), len(a), len(b))
    over_pairs = float(np.mean((b > a) + 0.5 * (b == a)))  # the plan's "over seed pairs"
    return PrimaryComparison(budget, seeds, a, b, registered.estimate, registered.low, registered.high, over_pairs, mde,
                             (paired.low, paired.high), registered.method)


#: How a page names amendment 2's second analysis (book/05_plan.md) beside the plan's verdict.
EXTENSION_WHAT = "Extension (amendment 2, a second analysis; the verdict above is the plan's)"


def extension_comparison(evals: pd.DataFrame, added: Sequence[Any], finished: Sequence[Any], failed: Sequence[Any], budget: int,
                         gate: str | None, first_budget: int, planned: str | None) -> tuple[str, str | None]:
    """Amendment 2's second analysis as every page states it (book/05_plan.md): the primary comparison
    at ``budget`` on all the seed pairs, the plan's and those of the ``added`` runs (``evals`` holds
    the evaluations of both). It is computed only once every added run has ended, ``finished`` or
    ``failed``: a fixed sample, with no running look; a failed run's seed pairs with nothing. Where
    its direction differs from ``planned``, the direction of the plan's verdict on its pairs,
    the paragraph says so; the plan's verdict stands. ``gate`` and ``first_budget`` are what
    ``PrimaryComparison.verdict`` takes. Returns the paragraph and its direction (None before it
    is computed)."""
    seeds = seed_list(sorted({c.seed for c in added}))
    lost = f"; {len(failed)} failed ({', '.join(c.run_id() for c in failed)})" if failed else ""
    if len(finished) + len(failed) < len(added):
        return (f"**Extension (amendment 2): not analysed yet.** {len(finished)} of its {len(added)} runs ({seeds}) have finished{lost}; "
                "it is computed once, when all have ended."), None
    expected = {c.seed for c in finished if c.method == "td3"} & {c.seed for c in finished if c.method == "eecl"}
    result = primary_comparison(evals, budget) if len(evals) else None
    if not expected <= set(result.seeds if result is not None else ()):
        raise ValueError(f"extension_comparison: the evaluations at step {budget:,} lack a finished added run ({seeds})")
    if result is None:  # every added pair lost a run, and the plan's pairs alone are too few
        return (f"**Extension (amendment 2), {budget:,} steps: not computable**; fewer than two seeds have both methods there{lost}."), None
    text = result.sentence(EXTENSION_WHAT, result.verdict(gate, first_budget))
    if failed:
        text += (f" {len(failed)} of the {len(added)} added runs failed, so {'its seed is' if len(failed) == 1 else 'their seeds are'} "
                 f"left unpaired: {', '.join(c.run_id() for c in failed)}.")
    if result.direction != planned:
        text += (f" **The two analyses disagree:** the plan's {PRIMARY_PAIRS} pairs say {planned or 'nothing yet'}, all "
                 f"{len(result.seeds)} pairs say {result.direction}. The plan's verdict stands; the disagreement is part of the result.")
    return text, result.direction


def holm_family(comparisons: dict[str, tuple[Sequence[float], Sequence[float]]], alpha: float = 0.05) -> pd.DataFrame:
    """The plan's secondary comparisons as one Holm-corrected family: for each ``name: (a, b)``
    of paired scores (seed order), the paired IQM difference b - a with its calibrated interval and
    test (``seed_statistics.compare``), Holm's adjusted p across the family, the verdict ("b higher",
    "b lower" only when the adjusted p is below ``alpha``, else "inconclusive") and, for an
    inconclusive one, ``few_pairs_caution`` (empty unless it applies), and ``mde``: the smallest
    mean difference the test detects with power 0.8 (``paired_min_detectable_effect``, at the
    spread of its pairs and at ``alpha`` over the family's size, the level Holm's correction asks
    of a lone effect) and ``p_improvement``: P(b > a), rliable's probability of improvement over
    the same runs, shown beside the point estimate as the plan asks (it decides nothing), and
    ``a_iqm``, a's IQM (the scale of the effect).
    Comparisons with fewer than two pairs are listed, not tested, and count in the family at
    p = 1: the plan's family is all of them, so an adjusted p never falls as the other tests
    arrive."""
    rows = []
    for name, (a, b) in comparisons.items():
        a, b = _finite_pairs(a, b)
        row: dict[str, Any] = {"comparison": name, "pairs": len(a)}
        if len(a) >= 2:
            c = seed_statistics.compare(a, b, paired=True, statistic="iqm")  # the interval and its own test, calibrated
            mde = paired_min_detectable_effect(float((b - a).std(ddof=1)), len(a), alpha / len(comparisons))
            row.update(diff=c.estimate, ci_low=c.low, ci_high=c.high, p=c.p_value, mde=mde, p_improvement=probability_of_improvement(a, b),
                       a_iqm=iqm(a))
        rows.append(row)
    table = pd.DataFrame(rows, columns=["comparison", "pairs", "diff", "ci_low", "ci_high", "p", "mde", "p_improvement", "a_iqm"])
    tested = table["p"].notna()
    table["p_holm"] = np.nan
    if tested.any():
        table.loc[tested, "p_holm"] = holm(table["p"].fillna(1.0).to_numpy())[tested.to_numpy()]
    # the one rule of seed_statistics.verdicts: a direction only where the corrected test rejects, never on a descriptive few pairs
    table["verdict"] = [
        "not tested (fewer than 2 pairs)" if not np.isfinite(q) else
        "descriptive" if n < seed_statistics.DESCRIPTIVE_BELOW else
        ("b higher" if d > 0 else "b lower") if q < alpha else "inconclusive"
        for q, d, n in zip(table["p_holm"].astype(float), table["diff"].astype(float), table["pairs"])
    ]
    # an inconclusive row whose bootstrap interval clears zero only because its few pairs all moved one way says why
    table["caution"] = [few_pairs_caution(*pair) if not v.startswith(("b higher", "b lower")) else "" for pair, v in zip(comparisons.values(), table["verdict"])]
    return table
