"""Every effect the book estimates, on one axis: the forest plot's rows and its figure.

Each effect is TD3+EECL's (or an ablation setting's) against its baseline, with the interval of
the analysis that produced it: the plan's registered primary comparison, amendment 2's second
analysis, the early view, the post-hoc rows (Holm-corrected as a family), the controls (the plan's
secondary family), the ablations (one Holm family), and the paper's own setting once its primary
runs end. Effects in different units
(return, steps, novel states) share one axis as a percentage of the baseline's own value, signed
so that right of zero favours b (the bonus against TD3; for the ablations and the authors' code,
the setting tested against the paper's EECL); the baseline's value is taken as fixed, so the
scaled interval is the raw one divided by it.

``python -m eecl_lite.effects`` prints the table.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from eecl_lite import paper_setting
from eecl_lite.answer import LEVEL, post_hoc
from eecl_lite.experiments import PROFILES, STORES, current_study_runs, headline_budget, primary_runs
from eecl_lite.report import COLORS, ablation_family, primary_comparison, secondary_family
from eecl_lite.seed_statistics import iqm
from eecl_lite.store import is_done, is_failed, load_evals

__all__ = ["Effect", "effects", "forest_plot", "main"]


@dataclass(frozen=True)
class Effect:
    """One estimated effect: ``estimate`` and its 95% interval [``low``, ``high``] in raw units,
    ``reference`` the baseline's value, whether higher is the bonus's favour, and whether its
    p-value is Holm-adjusted within a family (``p`` is that adjusted p, or the lone test's)."""

    label: str
    group: str
    estimate: float
    low: float
    high: float
    reference: float
    higher_is_better: bool
    holm: bool
    p: float

    def scaled(self) -> tuple[float, float, float]:
        """(estimate, low, high) as % of the reference, right of zero in the bonus's favour."""
        sign = 1.0 if self.higher_is_better else -1.0
        values = sorted(sign * 100 * v / abs(self.reference) for v in (self.low, self.high))
        return sign * 100 * self.estimate / abs(self.reference), values[0], values[1]


def _primary(profile: str, store: str | os.PathLike[str]) -> list[Effect]:
    budget, first = headline_budget(profile, store), PROFILES[profile].total_steps
    planned = primary_runs(profile, store)
    added = [c for g, c in current_study_runs(profile, store) if g == "extension"]
    done = [c for c in planned + added if is_done(c, store)]
    if not done:
        return []
    evals = load_evals(done, store)
    plan = evals[evals["seed"].isin({c.seed for c in planned})]
    analyses = [("registered: IQM at {step:,}, {pairs} pairs (unpaired Yuen)", plan, budget),
                ("early view: IQM at {step:,}, {pairs} pairs", plan, first)]
    # amendment 2's second analysis is computed once, when every added run has ended (extension_comparison's rule)
    if added and all(is_done(c, store) or is_failed(c, store) for c in added):
        analyses.insert(1, ("amendment 2: IQM at {step:,}, all {pairs} pairs (unpaired Yuen)", evals, budget))
    out = []
    for label, rows, step in analyses:
        r = primary_comparison(rows, step)
        if r is not None:
            out.append(Effect(label.format(step=step, pairs=len(r.seeds)), "primary comparison", r.diff, r.ci_low, r.ci_high, iqm(r.td3),
                              True, False, np.nan))
    return out


def _post_hoc(profile: str, store: str | os.PathLike[str]) -> list[Effect]:
    out = []
    for row in post_hoc(store, profile).to_dict("records"):
        name = row["analysis (post hoc)"]
        lower_better = name.startswith(f"steps to a return of {LEVEL:g}")
        out.append(Effect(f"{name.split(' (')[0]}, {row['pairs']} pairs", "post hoc (Holm)", row["difference"], row["low"], row["high"],
                          row["TD3 mean"], not lower_better, True, row["p (t), Holm"]))
    return out


def _short(comparison: str) -> str:
    """A family's "x (b) against y (a)" as a row label: "x vs y"."""
    return comparison.replace(" (b)", "").replace(" (a)", "").replace(", against ", " vs ").replace(" against ", " vs ")


def _ablations(profile: str, store: str | os.PathLike[str]) -> list[Effect]:
    table = ablation_family(profile, store)
    out = []
    for row in table[table["p"].notna()].itertuples(index=False):
        out.append(Effect(_short(row.comparison), "ablations (Holm)", row.diff, row.ci_low,
                          row.ci_high, row.a_iqm, True, True, row.p_holm))
    return out


def _controls(profile: str, store: str | os.PathLike[str]) -> list[Effect]:
    table = secondary_family(profile, store)
    return [Effect(_short(row.comparison), "controls (Holm)", row.diff, row.ci_low, row.ci_high,
                   row.a_iqm, True, True, row.p_holm) for row in table[table["p"].notna()].itertuples(index=False)]  # fmt: skip


def _paper_setting(profile: str) -> list[Effect]:
    table = paper_setting.scores(profile)
    family = paper_setting.primary_family(table, profile)
    if family is None:
        return []
    c = family["primary"].comparison
    td3 = table[(table["group"] == "primary") & (table["arm"] == "TD3")]["late_window"].mean()
    return [Effect(f"paper's setting: late window, {family['pairs']} pairs", "the paper's own setting", c.estimate, c.low, c.high,
                   td3, True, False, c.p_value)]


def effects(profile: str = "study", paper_profile: str = "paper", store: str | os.PathLike[str] | None = None) -> pd.DataFrame:
    """Every effect as a row (``Effect``'s fields plus the scaled ``x``, ``x_low``, ``x_high``)."""
    store = STORES[profile] if store is None else store
    rows = _primary(profile, store) + _post_hoc(profile, store) + _controls(profile, store)
    rows += _ablations(profile, store)
    rows += _paper_setting(paper_profile)
    shown = [e for e in rows if np.isfinite(e.reference) and e.reference and np.isfinite(e.estimate)]  # a scale and a point to draw
    table = pd.DataFrame([asdict(e) | dict(zip(("x", "x_low", "x_high"), e.scaled())) for e in shown])
    return table


#: The colour of each group's rows (the report's palette: TD3+EECL's orange for its own comparisons).
GROUP_COLORS = {"primary comparison": COLORS["eecl"], "post hoc (Holm)": "#222222", "ablations (Holm)": COLORS["decay-only"],
                "controls (Holm)": COLORS["eecl-std"], "the paper's own setting": COLORS["eecl-authors-code"]}  # fmt: skip


def forest_plot(table: pd.DataFrame, ax=None, limit: float = 250.0):
    """One row per effect: the estimate as % of the baseline's value with its 95% interval;
    squares are Holm-adjusted within their family, circles a lone test. The axis spans
    ±``limit``%; an interval that runs past it ends in an arrow, and an estimate past it is
    printed at the edge."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 0.34 * len(table) + 1.6))
    y = np.arange(len(table))[::-1]
    for yi, row in zip(y, table.itertuples(index=False)):
        colour = GROUP_COLORS.get(row.group, "black")
        lo, hi = np.clip([row.x_low, row.x_high], -limit, limit)
        ax.plot([lo, hi], [yi, yi], color=colour, lw=2)
        for end, edge, marker in ((row.x_low, -limit, "<"), (row.x_high, limit, ">")):
            if not end > -limit if edge < 0 else not end < limit:
                ax.plot(edge, yi, marker, color=colour, ms=6)
        if abs(row.x) <= limit:
            ax.plot(row.x, yi, "s" if row.holm else "o", color=colour, ms=7)
        else:
            ax.annotate(f"{row.x:+.0f}% [{row.x_low:+.0f}, {row.x_high:+.0f}]", (np.sign(row.x) * limit, yi), xytext=(-6 * np.sign(row.x), 5),
                        textcoords="offset points", ha="right" if row.x > 0 else "left", fontsize=7, color=colour)
    ax.set_xlim(-limit * 1.04, limit * 1.04)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(y, list(table["label"]), fontsize=9)
    ax.set_xlabel("effect, % of the baseline's value\n(right of 0: in favour of the bonus, or of the setting tested)")
    from matplotlib.lines import Line2D

    groups = list(dict.fromkeys(table["group"]))
    handles = [Line2D([], [], color=GROUP_COLORS.get(g, "black"), marker="s" if "Holm" in g else "o", lw=2, label=g) for g in groups]
    ax.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False,
              title="squares: Holm-adjusted within their family; circles: a lone test", title_fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    return ax


def main() -> int:
    """Print every effect, raw and scaled."""
    import warnings

    warnings.filterwarnings("ignore")
    with pd.option_context("display.width", 200, "display.max_colwidth", 70):
        print(effects().round(2).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
