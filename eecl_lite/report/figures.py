"""The book's figures and the names and colours they use: one palette (``COLORS``) and one
label per kind of run (``run_label``, from the method registry). matplotlib is imported inside
the functions that draw, so a page that only computes does not pay for it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from eecl_lite import method as method_registry
from eecl_lite import seed_statistics
from eecl_lite.config import EECLConfig, TD3Config
from eecl_lite.seed_statistics import iqm

__all__ = [
    "plot_curves", "plot_overlaid", "plot_paired_differences", "plot_mechanism", "plot_knob", "LABELS", "COLORS", "run_kind", "run_color",
    "KNOB_SYMBOLS", "knob_text", "run_label"
]  # fmt: skip


def plot_curves(evals: pd.DataFrame, hue: str, ax=None, title: str | None = None, palette: str | dict[str, Any] = "colorblind",
                hue_order: Sequence[Any] | None = None):  # fmt: skip
    """Evaluation return against steps: each seed a thin line, the mean over seeds a thick one, one
    colour per ``hue`` value (``palette``: a seaborn palette name, or a colour per value, taken in
    ``hue_order``, by default the data's), and the legend gives each value's seed count. With the
    handful of seeds an RL study has, a bootstrap band would only restate their range, so the
    seeds themselves are drawn."""
    import matplotlib.pyplot as plt
    import seaborn as sns
    from matplotlib.ticker import EngFormatter

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    values = list(hue_order) if hue_order is not None else list(dict.fromkeys(evals[hue]))
    values = [v for v in values if (evals[hue] == v).any()]
    colours = palette if isinstance(palette, dict) else dict(zip(values, sns.color_palette(palette, len(values))))
    for value in values:
        mine = evals[evals[hue] == value]
        n = mine["seed"].nunique()
        if n > 1:
            for _, run in mine.groupby("seed"):
                ax.plot(run["step"], run["return_mean"], color=colours[value], lw=0.8, alpha=0.35)
        mean = mine.groupby("step")["return_mean"].mean()
        ax.plot(mean.index, mean.values, color=colours[value], lw=2, label=f"{value} ({n} seed{'s' * (n != 1)}{', mean' if n > 1 else ''})")
    ax.set_xlabel("environment steps")
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 100k, not 100000
    ax.set_ylabel("evaluation return (environment reward only)")
    if title:
        ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_overlaid(evals: pd.DataFrame, hue: str, palette: dict[str, Any], hue_order: Sequence[Any] | None = None, ax=None,
                  anchor: dict[int, float] | None = None, anchor_label: str = "SAC, robosuite benchmark"):
    """Every ``hue`` value in one panel: the IQM over seeds at each evaluation as a line, and its
    95% interval (``seed_statistics.trimmed_interval``, the same trimmed-mean t as ``compare``)
    as a band, so the methods can be compared by eye; ``anchor`` adds reference points (stars)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 4.4))
    values = [v for v in (hue_order if hue_order is not None else dict.fromkeys(evals[hue])) if (evals[hue] == v).any()]
    for value in values:
        mine = evals[evals[hue] == value]
        by_step = mine.groupby("step")["return_mean"]
        centre = by_step.apply(iqm)
        band = np.array([seed_statistics.trimmed_interval(v.to_numpy()) for _, v in by_step])
        band[~np.isfinite(band)] = np.nan  # one seed has no interval: no band there
        ax.fill_between(centre.index, band[:, 0], band[:, 1], color=palette[value], alpha=0.18, lw=0)  # may run off the axes: it is that wide
        seeds = by_step.size()  # a run still training has fewer evaluations: the count can differ by step
        count = f"{seeds.min()}" if seeds.min() == seeds.max() else f"{seeds.min()}-{seeds.max()}"
        ax.plot(centre.index, centre.values, color=palette[value], lw=2.2, label=f"{value}: IQM of {count} seeds")
    if anchor:
        shown = {s: v for s, v in anchor.items() if s <= evals["step"].max()}
        if shown:
            ax.plot(list(shown), list(shown.values()), "k*", ms=10, label=anchor_label)
    ax.set_xlabel("environment steps")
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    ax.set_ylabel("evaluation return (environment reward only)")
    span = float(evals["return_mean"].max()) - min(0.0, float(evals["return_mean"].min()))
    ax.set_ylim(min(0.0, float(evals["return_mean"].min())) - 0.03 * span, float(evals["return_mean"].max()) + 0.05 * span)  # the data, whole
    ax.legend(fontsize=8, loc="upper left", framealpha=0.9)
    ax.grid(alpha=0.3)
    return ax


def plot_paired_differences(a: Sequence[float], b: Sequence[float], seeds: Sequence[int], ax=None, what: str = "final return"):
    """Each seed pair's difference b - a as a dot (labelled by seed), with zero marked: the
    evidence behind a paired interval, seed by seed."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(3, 4.4))
    d = np.asarray(b, float) - np.asarray(a, float)
    x = np.zeros_like(d) + np.linspace(-0.12, 0.12, len(d)) if len(d) > 1 else np.zeros_like(d)
    ax.axhline(0, color="black", lw=0.8)
    ax.scatter(x, d, color=[COLORS["td3"] if v < 0 else COLORS["eecl"] if v > 0 else "0.5" for v in d], s=36, zorder=3)  # grey: a tie
    for xi, di, s in zip(x, d, seeds):
        ax.annotate(str(s), (xi, di), xytext=(5, 0), textcoords="offset points", fontsize=7, va="center")
    ax.set_xlim(-0.5, 0.5)
    ax.set_xticks([])
    ax.set_ylabel(f"TD3+EECL − TD3, {what}")
    ax.grid(axis="y", alpha=0.3)
    return ax


def plot_mechanism(q: pd.DataFrame, dead: pd.DataFrame, hue: str, palette: dict[str, Any], axes=None):
    """The mechanism figure: left, the critics' mean Q at the fixed probe states (solid) beside
    the discounted return that followed them (dashed), per ``hue`` value and logged step; right,
    the share of the critics' hidden ReLU units that are dead there (``eecl_lite.mechanism``'s
    ``q_probe.csv`` and ``dead_units.csv`` rows, with a ``hue`` column added). One legend below
    both panels, so no curve hides behind it: a colour per ``hue`` value drawn, and the two line
    styles."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.ticker import EngFormatter

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    drawn = []
    for name, colour in palette.items():
        mine = q[q[hue] == name] if len(q) else q
        if len(mine):
            by = mine.assign(q=(mine["q1"] + mine["q2"]) / 2).groupby("step")[["q", "mc_return"]].mean()
            axes[0].plot(by.index, by["q"], color=colour, lw=2, marker="o", ms=3)
            axes[0].plot(by.index, by["mc_return"], color=colour, lw=1.2, ls="--")
        d = dead[(dead[hue] == name) & dead["network"].isin(["q1", "q2"])] if len(dead) else dead
        if len(d):
            share = d.groupby("step")[["dead", "units"]].sum()
            axes[1].plot(share.index, 100 * share["dead"] / share["units"], color=colour, lw=2, marker="o", ms=3)
        if len(mine) or len(d):
            drawn.append(Line2D([], [], color=colour, lw=2, marker="o", ms=3, label=name))
    axes[0].set_title("critics' Q at the probe states vs the return that followed", fontsize=9)
    axes[1].set_title("critics' dead ReLU units (% of hidden units)", fontsize=9)
    for ax in axes:
        ax.set_xlabel("environment steps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
        ax.grid(alpha=0.3)
    if drawn:
        styles = [Line2D([], [], color="0.3", lw=2, label="left: critics' Q"),
                  Line2D([], [], color="0.3", lw=1.2, ls="--", label="left: discounted return that followed")]  # fmt: skip
        axes[0].figure.legend(handles=drawn + styles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(3, len(drawn) + 2),
                              fontsize=8, frameon=False)  # fmt: skip
    return axes


def plot_knob(runs: pd.DataFrame, knob: str, metric: str = "final", ax=None, baseline: float | None = None, label: str | None = None):
    """Per-seed points and their mean (a diamond) of ``metric`` against an EECL knob's values."""
    import matplotlib.pyplot as plt
    import seaborn as sns

    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 3.8))
    order = sorted(runs[knob].unique())
    sns.stripplot(data=runs, x=knob, y=metric, order=order, color="0.35", size=6, jitter=0.08, ax=ax)
    # the mean of each value, without an interval: three seeds' bootstrap interval is only their range
    sns.pointplot(data=runs, x=knob, y=metric, order=order, errorbar=None, color="k", markers="D", linestyles="-", ax=ax)
    if baseline is not None:  # in the legend, inside the axes: a label beside the axes was clipped
        ax.axhline(baseline, color=COLORS["td3"], ls="--", lw=1.2, label="TD3 (no bonus), mean")
        ax.legend(fontsize=8, loc="best", framealpha=0.9)
    ax.set_xlabel(label or knob)
    ax.set_ylabel({"final": "final evaluation return", "auc": "mean return over evaluations"}.get(metric, metric))
    ax.grid(alpha=0.3)
    return ax


#: How the book names the methods.
LABELS = {m.name: m.label for m in method_registry.registered()}  # each method's own (eecl_lite/methods)


#: One colour per kind of run on every page (``run_kind``): six of seaborn's colorblind palette;
#: the authors' code is its grey, far from the paper's orange that it sits beside in chapter 4.
#: The exploratory page's two arms take Paul Tol's wine and indigo: the palette's vermillion and
#: brown read as the paper's orange when the four arms share one panel.
COLORS = {"td3": "#0173b2", "eecl": "#de8f05", "decay-only": "#029e73", "eecl-std": "#cc78bc", "eecl-authors-code": "#949494",
          "td3-authors": "#56b4e9",  # the authors' TD3 (the paper's own setting): TD3's hue, lighter
          "rnd": "#882255",  # TD3+RND: wine
          "td3-noise": "#332288"}  # TD3 with more exploration noise: indigo, darker than TD3's blue


def run_kind(config: Any) -> str:
    """A run's kind as the study compares them: its method, or ``eecl-std`` for the paper's EECL
    on standardised states, whatever other knob it sets, or ``td3-noise`` for TD3 with another
    exploration noise than the paper's."""
    if config.method == "td3" and config.td3.expl_noise != TD3Config().expl_noise:
        return "td3-noise"
    return "eecl-std" if config.method == "eecl" and config.eecl.standardize else config.method


def run_color(config: Any) -> str:
    """The colour of a run's kind (``COLORS``, ``run_kind``)."""
    return COLORS[run_kind(config)]


#: How the pages write each EECL knob.
KNOB_SYMBOLS = {"threshold": "ε", "max_exploration_reward": "r_max", "reward_decay": "γ_e"}


def knob_text(value: float) -> str:
    """A knob's value as the pages write it: to 6 significant figures, which gives back every
    grid value exactly (the γ_e grid is rounded to 6 decimals), so a reader can copy it into a
    config and get the same run."""
    return f"{value:.6g}"


def run_label(config: Any) -> str:
    """A run's method as the pages name it, with its exploration noise σ and every EECL knob it
    sets away from the paper's value, e.g. "TD3+EECL (paper) on standardised states, ε = 2.4, r_max = 0.25" (its ε always
    shown there, since the paper's 0.1 is on raw states); TD3 has no knobs."""
    label, reads = LABELS[config.method], method_registry.get(config.method).eecl_fields
    # TD3's own way to explore more, any method's: after the method's own knobs
    noise = [f"σ = {knob_text(config.td3.expl_noise)}"] if config.td3.expl_noise != TD3Config().expl_noise else []
    if not reads:  # a method without EECL knobs (TD3, RND) is its label
        return ", ".join([label, *noise])
    paper, e = EECLConfig(), config.eecl
    parts = [f"ε = {knob_text(e.threshold)}"] if e.standardize else []
    parts += [f"{KNOB_SYMBOLS[k]} = {knob_text(getattr(e, k))}" for k in KNOB_SYMBOLS
              if k in reads and getattr(e, k) != getattr(paper, k) and not (k == "threshold" and e.standardize)]  # fmt: skip
    return ", ".join([label + (" on standardised states" if e.standardize else ""), *parts, *noise])
