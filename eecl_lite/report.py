"""Statistics and figures for the book: learning curves over seeds and honest comparisons.

Each run contributes one number per metric (seeds are the unit of replication, never
evaluation episodes). The study's comparisons follow its plan (book/05_plan.md): IQMs with
stratified or paired bootstrap intervals, the probability of improvement, performance
profiles, Holm's correction and the smallest detectable effect, computed in
``eecl_lite.seed_statistics`` (re-exported here for the chapters) and put into verdicts by
``paired_verdict`` and ``holm_family``. The quick profile (the cheap one the library keeps) uses
``compare``: the difference of means with a bootstrap 95% interval and Welch's t-test; with three
seeds an interval is wide, and the verdict says "no detectable difference" unless the interval
excludes zero and Welch's p is below 0.05.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats
from scipy.integrate import trapezoid

from eecl_lite import method as method_registry
from eecl_lite import seed_statistics
from eecl_lite.seed_statistics import (holm, iqm, iqm_difference, min_detectable_effect, paired_min_detectable_effect, performance_profile,
                                      probability_of_improvement, seeds_needed)

__all__ = ["secondary_family", "iqm", "iqm_difference", "probability_of_improvement", "performance_profile", "min_detectable_effect",
           "paired_min_detectable_effect", "seeds_needed", "holm",
           "holm_family", "paired_t_p", "PrimaryComparison", "DIRECTION", "extension_comparison", "EXTENSION_WHAT",
           "Verdict", "CLAIM", "primary_comparison", "interval_side", "few_pairs_caution",
           "PRIMARY_PAIRS", "NOVEL_EVERYWHERE",
           "held_success", "steps_to", "step_weighted_mean", "novel_per_window", "novel_rate", "bonus_paid_by", "bonus_per_run", "bonus_use",
           "BONUS_COLUMNS", "common_steps", "paired_verdict", "page_note", "HELD_STEPS", "SAC_ANCHOR", "per_run", "summary_table",
           "compare", "verdict", "plot_curves", "plot_knob", "show_replay", "replay_median_episode", "replay_match", "source",
           "knob_runs", "knob_study", "KnobStudy", "ablation_family", "KNOB_SYMBOLS", "knob_text", "tests_text", "run_label", "LABELS",
           "COLORS", "run_kind", "run_color", "REPLAY_EVERY"]


#: The plan's success (book/05_plan.md): the cube stays lifted for this many consecutive control
#: steps (1 s at 20 Hz) in an evaluation episode. A knock that tosses it up lasts a few steps.
HELD_STEPS = 20
#: robosuite's own SAC benchmark on Lift (Panda, OSC_POSE, horizon 500, dense reward, 20 Hz,
#: hard_reset=False, 5 seeds): mean evaluation return by environment step, from its progress.csv files.
SAC_ANCHOR = {100_000: 185.0, 500_000: 331.0, 1_000_000: 423.0}


def held_success(eval_episodes: pd.DataFrame, steps: int = HELD_STEPS) -> pd.DataFrame:
    """Per evaluation (run x step): the fraction of episodes whose cube stayed lifted for
    ``steps`` consecutive steps (``held``) beside robosuite's raw any-step criterion (``raw``)."""
    keys = [c for c in eval_episodes.columns if c not in ("episode", "return", "length", "success_steps", "longest_success")]
    g = eval_episodes.assign(held=eval_episodes["longest_success"] >= steps, raw=eval_episodes["success_steps"] > 0)
    return g.groupby(keys, dropna=False)[["held", "raw"]].mean().reset_index()


def per_run(evals: pd.DataFrame, by: Sequence[str], eval_episodes: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per run: ``final`` (last evaluation's mean return), ``auc`` (the plan's area under
    the curve: the mean over the evaluations after step 0, whose untrained policy says nothing
    about learning) and ``final_raw_success`` (the last evaluation's share of episodes that met
    robosuite's raw any-step criterion once). Given the runs' ``eval_episodes``, also
    ``final_held_success``: the plan's held measure (``held_success``) at that same evaluation."""
    keys = [*by, "seed"]
    last_step = evals.groupby(keys)["step"].transform("max")
    final = evals[evals["step"] == last_step].set_index(keys)
    out = pd.DataFrame({
        "final": final["return_mean"],
        "final_raw_success": final["success_rate"],
        "auc": evals[evals["step"] > 0].groupby(keys)["return_mean"].mean(),
    })  # fmt: skip
    if eval_episodes is not None:
        held = held_success(eval_episodes).merge(final[["step"]].reset_index(), on=[*keys, "step"])  # at each run's last evaluation
        out["final_held_success"] = held.set_index(keys)["held"]
    return out.reset_index()


def steps_to(evals: pd.DataFrame, level: float) -> float:
    """The first evaluation step of one run whose mean return reaches ``level``; NaN if none
    has (right-censored at the last step its logs hold)."""
    hit = evals.loc[evals["return_mean"] >= level, "step"]
    return float(hit.min()) if len(hit) else float("nan")


def step_weighted_mean(evals: pd.DataFrame) -> float:
    """One run's mean return over the steps its evaluations span, by the trapezoid rule.

    The plan's area (``per_run``'s ``auc``) is a plain mean over evaluations; where they come
    more often early on, that weighs the early stretch more than its share of the steps. One
    evaluation spans no steps, so its value is the whole curve."""
    if len(evals) == 0:
        raise ValueError("step_weighted_mean needs at least one evaluation; got none")
    g = evals.sort_values("step")
    if len(g) == 1:
        return float(g["return_mean"].iloc[0])
    return float(trapezoid(g["return_mean"], g["step"]) / (g["step"].iloc[-1] - g["step"].iloc[0]))


def novel_per_window(episodes: pd.DataFrame, column: str, window: int = 10_000, by: Sequence[str] = ()) -> pd.DataFrame:
    """Novel states per ``window`` steps of training episodes, from a probe's per-episode count
    ``column`` (an episode counts in the window where it ends), per group of ``by`` (e.g. one
    run's ``method`` and ``seed``). Where the episodes carry their ``length``, also the steps
    in each window and the ``fraction`` of them that were novel."""
    sums = [column, "length"] if "length" in episodes else [column]
    w = (episodes["step"] - 1) // window
    out = episodes.assign(window=w).groupby([*by, "window"])[sums].sum().reset_index()
    out = out.rename(columns={column: "novel", "length": "steps"})
    out["step"] = (out["window"] + 1) * window
    if "steps" in out:
        out["fraction"] = out["novel"] / out["steps"]
    return out[[*by, "step", "novel", *(["steps", "fraction"] if "steps" in out else [])]]


def novel_rate(episodes: pd.DataFrame, column: str, window: int = 10_000, run_ids: Sequence[str] | None = None) -> pd.Series:
    """Each run's mean novel states per ``window`` steps, indexed by ``run_id``: the mean over
    its windows of ``novel_per_window`` (the novelty claim's number for one run). ``run_ids``:
    the runs to return, in that order, NaN for one without training episodes."""
    rate = novel_per_window(episodes, column, window, by=["run_id"]).groupby("run_id")["novel"].mean()
    return rate if run_ids is None else rate.reindex(list(run_ids))


#: The columns of ``bonus_per_run`` (one row per run) and ``bonus_use`` (one row per knob value).
BONUS_COLUMNS = ("novel fraction", "bonus collected", "environment reward collected", "bonus below 1% for good from step",
                 "90% of bonus paid by step")


def bonus_paid_by(episodes: pd.DataFrame, by: str | Sequence[str], share: float = 0.9) -> pd.Series:
    """The step by which each run (a group of ``by``, e.g. a knob and ``seed``) had been paid
    ``share`` of the bonus its logged training episodes hold, counted at episode ends; a run
    that paid no bonus has no such step and no row. Shares are compared with a tolerance of
    1e-12: a running sum rounds differently from the total, so 0.7 + 0.2 of 1.0 is 0.8999…,
    and without it ``share=1`` would miss many runs' last episode."""
    if not 0 < share <= 1:
        raise ValueError(f"share must be in (0, 1], got {share}")
    by = [by] if isinstance(by, str) else list(by)
    ep = episodes.sort_values([*by, "step"])
    runs = ep.groupby(by)["bonus_sum"]
    total = runs.transform("sum")
    paid = runs.cumsum() / total.where(total > 0)  # NaN throughout a run without bonus
    return ep[paid >= share - 1e-12].groupby(by)["step"].min()


def bonus_per_run(episodes: pd.DataFrame, by: str | Sequence[str]) -> pd.DataFrame:
    """What each run (a group of ``by``, e.g. a knob and ``seed``) did while training, its
    ``BONUS_COLUMNS``: the fraction of training steps whose s' was novel, the bonus and the
    environment reward collected, the first episode end from which every episode's bonus stays
    below 1% of the run's first episode's (one quiet episode before a novel stretch does not end
    the bonus), and ``bonus_paid_by`` at nine tenths (the last two NaN where the run never got
    there)."""
    by = [by] if isinstance(by, str) else list(by)
    if episodes.empty:  # the same shape as a full answer, so callers need no special case
        index = pd.MultiIndex.from_arrays([[]] * len(by), names=by) if len(by) > 1 else pd.Index([], name=by[0])
        return pd.DataFrame(columns=list(BONUS_COLUMNS), index=index, dtype=float)
    ep = episodes.sort_values([*by, "step"])
    runs = ep.groupby(by)
    first = runs["bonus_sum"].transform("first")
    below = (ep["bonus_sum"] < 0.01 * first).astype(int)
    # true where this episode and every later one of its run are below: a running minimum taken from the run's end
    for_good = below.iloc[::-1].groupby([ep[k].iloc[::-1] for k in by]).cummin().iloc[::-1].astype(bool)
    columns = [
        runs["novel_states"].sum() / runs["length"].sum(),
        runs["bonus_sum"].sum(),
        runs["env_return"].sum(),
        ep[for_good].groupby(by)["step"].min(),
        bonus_paid_by(ep, by),
    ]
    return pd.DataFrame(dict(zip(BONUS_COLUMNS, columns)))


def bonus_use(episodes: pd.DataFrame, knob: str) -> pd.DataFrame:
    """``bonus_per_run`` of each seed, averaged per value of ``knob``; the two steps are means
    over the seeds that got there (NaN if none did)."""
    return bonus_per_run(episodes, [knob, "seed"]).groupby(knob).mean()


def common_steps(frame: pd.DataFrame, group: str = "method", unit: str = "seed") -> pd.Series:
    """True on the rows of ``frame`` at a ``step`` that every ``unit`` of their ``group`` has
    reached (a run still training would otherwise weigh its group towards early steps)."""
    units_at_step = frame.groupby([group, "step"])[unit].transform("nunique")
    return units_at_step == frame.groupby(group)[unit].transform("nunique")


def summary_table(runs: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """Mean, standard deviation and number of seeds of each metric, per configuration (the held
    success beside the raw one where ``per_run`` had the evaluation episodes)."""
    agg = runs.groupby(list(by)).agg(
        seeds=("seed", "count"),
        final_mean=("final", "mean"),
        final_std=("final", "std"),
        auc_mean=("auc", "mean"),
        auc_std=("auc", "std"),
        raw_success_mean=("final_raw_success", "mean"),
        **({"held_success_mean": ("final_held_success", "mean")} if "final_held_success" in runs else {}),
    )
    return agg.round(2)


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
        ax.plot(centre.index, centre.values, color=palette[value], lw=2.2, label=f"{value}: IQM of {mine['seed'].nunique()} seeds")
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
    ``q_probe.csv`` and ``dead_units.csv`` rows, with a ``hue`` column added)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for name, colour in palette.items():
        mine = q[q[hue] == name] if len(q) else q
        if len(mine):
            by = mine.assign(q=(mine["q1"] + mine["q2"]) / 2).groupby("step")[["q", "mc_return"]].mean()
            axes[0].plot(by.index, by["q"], color=colour, lw=2, marker="o", ms=3, label=f"{name}: Q")
            axes[0].plot(by.index, by["mc_return"], color=colour, lw=1.2, ls="--", label=f"{name}: discounted return")
        d = dead[(dead[hue] == name) & dead["network"].isin(["q1", "q2"])] if len(dead) else dead
        if len(d):
            share = d.groupby("step")[["dead", "units"]].sum()
            axes[1].plot(share.index, 100 * share["dead"] / share["units"], color=colour, lw=2, marker="o", ms=3, label=name)
    axes[0].set_title("critics' Q at the probe states vs the return that followed", fontsize=9)
    axes[1].set_title("critics' dead ReLU units (% of hidden units)", fontsize=9)
    for ax in axes:
        ax.set_xlabel("environment steps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
        ax.grid(alpha=0.3)
        if ax.has_data():
            ax.legend(fontsize=7)
    return axes


#: Every how many control steps a replay keeps a frame (the stills' time stamps follow from it).
REPLAY_EVERY = 5


def replay_median_episode(config: Any, store: Any, step: int, checkpoint: bool = False, size: int = 192,
                          every: int = REPLAY_EVERY, camera: str = "frontview") -> tuple[list[np.ndarray], float, pd.Series, str]:  # fmt: skip
    """Replay a run's lower-median evaluation episode at ``step`` offscreen, from its final policy
    (with ``checkpoint``: the policy saved at ``step``), from the same initial state and with the
    same thread count as the run's evaluation. Returns the frames (every ``every``-th step), the
    replayed return, the logged episode's row and the policy file used (``camera``: robosuite's
    camera name; rendering leaves the physics alone)."""
    from eecl_lite.store import load_eval_episodes, run_dir
    from eecl_lite.video import load_policy, rollout_frames

    ep = load_eval_episodes([config], store, partial=True)
    ep = ep[ep["step"] == step].sort_values("return", kind="stable")
    if ep.empty:
        raise ValueError(f"{config.run_id()}: no evaluation episodes at step {step:,} to replay")
    logged = ep.iloc[(len(ep) - 1) // 2]
    folder, policy_step = run_dir(config, store), (step if checkpoint else None)
    frames, ret = rollout_frames(folder, episode=int(logged["episode"]), size=size, every=every, camera=camera, step=policy_step)
    return frames, ret, logged, load_policy(folder, policy_step)[2]


def replay_match(config: Any, store: Any, replayed: float, logged: float) -> str:
    """How a replayed return compares with the one the run logged, as a caption says it after
    the logged return: "replayed exactly", or, on another CPU type than the one that trained the
    run, the replay's return (to as many decimals as tell it from the logged one) and both types:
    float kernels differ between types, so a long episode drifts apart and the replay, from the
    same start with the same policy, checks nothing. On the same type a difference is a fault in
    the replay and raises."""
    from eecl_lite.run_folder import cpu_type
    from eecl_lite.store import trained_on

    if replayed == logged:
        return "replayed exactly"
    trained, here = trained_on(config, store), cpu_type()
    if trained is None or trained == here:
        raise RuntimeError(f"{config.run_id()}: the replay returned {replayed!r}, the run logged {logged!r}, on the same CPU type ({here})")
    digits = next((d for d in range(1, 7) if round(replayed, d) != round(logged, d)), 7)  # enough to show they differ
    return f"a new sample, not a check: return {replayed:.{digits}f}, not the logged {logged:.{digits}f} (trained on {trained}, replayed on {here})"


def show_replay(frames: list[np.ndarray], title: str, stills_title: str, every: int = REPLAY_EVERY) -> None:
    """An evaluation episode on a page: an animated GIF captioned ``title`` (any browser plays
    it, no codec needed) and a strip of six evenly spaced stills titled ``stills_title``, each
    with its control step (frames kept every ``every`` steps, as ``replay_median_episode``)."""
    import base64
    import html

    import matplotlib.pyplot as plt
    from IPython.display import HTML, display

    from eecl_lite.video import frame_strip, gif_bytes, strip_picks

    gif = base64.b64encode(gif_bytes(frames, fps=10)).decode()
    caption = html.escape(title)
    display(HTML(f'<figure><img src="data:image/gif;base64,{gif}" alt="{caption}" width="384"><figcaption>{caption}</figcaption></figure>'))
    fig, ax = plt.subplots(figsize=(12, 2.5))
    ax.imshow(frame_strip(frames, 6))
    width = frames[0].shape[1]
    for k, i in enumerate(strip_picks(len(frames), 6)):
        ax.text((k + 0.03) * width, 0.06 * frames[0].shape[0], f"t = {i * every}", fontsize=8, va="top",
                bbox={"facecolor": "white", "alpha": 0.7, "lw": 0, "pad": 1.5})
    ax.set_axis_off()
    ax.set_title(stills_title, fontsize=9)
    plt.show()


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


def source(obj: object) -> None:
    """Print where ``obj`` is defined (path:line, relative to the repository) and its code."""
    import inspect
    from pathlib import Path

    obj = inspect.unwrap(obj)  # see through decorators such as torch.no_grad
    lines, start = inspect.getsourcelines(obj)
    path = Path(inspect.getsourcefile(obj)).resolve()
    root = Path(__file__).resolve().parent.parent
    print(f"# {path.relative_to(root)}:{start}")
    print("".join(lines).rstrip())


#: How the book names the methods.
LABELS = {m.name: m.label for m in method_registry.registered()}  # each method's own (eecl_lite/methods)

#: One colour per kind of run on every page (``run_kind``): five of seaborn's colorblind palette;
#: the authors' code is its grey, far from the paper's orange that it sits beside in chapter 4.
COLORS = {"td3": "#0173b2", "eecl": "#de8f05", "decay-only": "#029e73", "eecl-std": "#cc78bc", "eecl-authors-code": "#949494",
          "td3-authors": "#56b4e9",  # the authors' TD3 (the paper's own setting): TD3's hue, lighter
          "rnd": "#d55e00"}  # TD3+RND: the palette's vermillion


def run_kind(config: Any) -> str:
    """A run's kind as the study compares them: its method, or ``eecl-std`` for the paper's EECL
    on standardised states, whatever other knob it sets."""
    return "eecl-std" if config.method == "eecl" and config.eecl.standardize else config.method


def run_color(config: Any) -> str:
    """The colour of a run's kind (``COLORS``, ``run_kind``)."""
    return COLORS[run_kind(config)]


@dataclass
class KnobStudy:
    """The runs of one ablation, their per-run metrics, the table and the comparisons: ``tests``
    holds the page's comparisons, ``tests_about`` says in a sentence what they are."""

    knob: str
    paper_value: float
    evals: pd.DataFrame
    td3_evals: pd.DataFrame
    episodes: pd.DataFrame
    runs: pd.DataFrame
    td3_runs: pd.DataFrame
    table: pd.DataFrame
    tests: pd.DataFrame
    tests_about: str
    conclusion: str


def knob_runs(knob: str, profile: str, values: Sequence[float] | None = None, seeds: Sequence[int] | None = None, store: Any = None,
              defined: Sequence[tuple[str, Any]] | None = None) -> list:
    """The runs one ablation reads: TD3+EECL with ``knob`` varied, and plain TD3 (train them with
    ``store.ensure``). On a study profile, the plan's runs as the gates in ``store`` (the
    profile's own unless given) define them now; ``defined``: ``experiments.defined_runs``, if
    the caller has it already."""
    from eecl_lite.experiments import STORES, ablation, comparison, is_study, study_ablation

    if is_study(profile):
        eecl, td3 = study_ablation(knob, profile, store or STORES[profile], defined)
        return [c for c in eecl + td3 if (values is None or c.method == "td3" or getattr(c.eecl, knob) in values)
                and (seeds is None or c.seed in seeds)]  # fmt: skip
    return ablation(knob, profile, values, seeds) + [c for c in comparison(profile, seeds) if c.method == "td3"]


def knob_study(knob: str, profile: str, values: Sequence[float] | None = None, seeds: Sequence[int] | None = None, store: Any = None,
               defined: Sequence[tuple[str, Any]] | None = None) -> KnobStudy:
    """Analyse TD3+EECL with ``knob`` varied, against plain TD3, from the logs (never trains).

    Runs longer than the ablation budget are cut there (their first steps are the shorter run);
    on a study profile only runs whose logs reach the budget count, and the tests are the plan's
    (``ablation_family``, on the plan's seeds; ``values`` selects its rows), otherwise each value
    against TD3 by ``compare``, Holm-corrected on the page. ``store``: the profile's own unless
    given; ``defined``: as in ``knob_runs`` (decided here once otherwise)."""
    from eecl_lite.config import EECLConfig
    from eecl_lite.experiments import STORES, budget, defined_runs, is_study
    from eecl_lite import run_folder as rf
    from eecl_lite.store import load_episodes, load_eval_episodes, load_evals, run_dir

    store, steps = store or STORES[profile], budget(profile)
    if is_study(profile) and defined is None:  # the gates, decided once for the runs and the tests
        defined = defined_runs(profile, store)
    configs = knob_runs(knob, profile, values, seeds, store, defined)
    eecl, td3 = [c for c in configs if c.method != "td3"], [c for c in configs if c.method == "td3"]
    if is_study(profile):  # the study's runs train for days: read what their logs hold
        loaded = (_logged(load_evals, eecl, store), _logged(load_evals, td3, store), _logged(load_episodes, eecl, store))
    else:
        loaded = (load_evals(eecl, store), load_evals(td3, store), load_episodes(eecl, store))
    evals, td3_evals, episodes = (df[df["step"] <= steps] for df in loaded)
    if is_study(profile):  # a run still short of the budget has no score there yet
        evals, td3_evals = (df[df.groupby("run_id")["step"].transform("max") == steps] for df in (evals, td3_evals))
        episodes = episodes[episodes["run_id"].isin(set(evals["run_id"]))]
    # the runs with a score that logged their evaluation episodes (older quick-profile runs did not): their held success
    scored = [c for c in eecl if c.run_id() in set(evals["run_id"]) and (run_dir(c, store) / rf.EVAL_EPISODES).exists()]
    held = load_eval_episodes(scored, store, partial=True) if scored else None
    runs, td3_runs = per_run(evals, [knob], held), per_run(td3_evals, [])
    paper_value = getattr(EECLConfig(), knob)
    if is_study(profile):
        family = ablation_family(profile, store, defined)
        mine = (family["knob"] == knob) & (family["value"].isin(values) if values is not None else True)
        tests = family[mine].drop(columns="knob").reset_index(drop=True)
        tested = int(family["p_holm"].notna().sum())
        about = (f"each value against the paper's {knob_text(paper_value)}, paired by seed: the IQM difference of the evaluation return at "
                 f"{steps:,} steps with its calibrated 95% interval and test (Yuen's test for dependent trimmed means, "
                 f"seed_statistics.compare), Holm-corrected across the plan's "
                 f"{len(family)} ablation tests")
        if tested < len(family):
            about += f", the {len(family) - tested} not yet computable counted at p = 1"
        about += (f"; and each test's MDE, the smallest mean difference it detects with power 0.8 at the observed spread of its "
                  f"pairs (itself uncertain with so few), by a paired t-test at α = 0.05/{len(family)}, the level Holm's correction asks "
                  "of a lone effect; and P(b>a), the probability of improvement (a run of the value against a run of the paper's, ties "
                  "counting half), shown beside the estimate and deciding nothing")
        most = eecl[0].horizon if eecl and eecl[0].env == "Lift" else None  # Lift's dense reward is at most 1 per step
        if most is not None and (tests["mde"] > most).any():
            about += (f". An MDE above {most}, the most a {most}-step Lift episode can return, means that test could not "
                      "detect any difference Lift's returns allow")
        lines = [f"- **{r.comparison}**: " + (f"{r.verdict}, IQM difference {r.diff:+.1f} (95% CI [{r.ci_low:.1f}, {r.ci_high:.1f}]), "
                                              f"p = {r.p:.3f}, Holm-adjusted {r.p_holm:.3f}, {r.pairs} seed pairs, MDE {r.mde:.1f}, "
                                              f"P(b>a) = {r.p_improvement:.2f}" + (f". {r.caution}" if r.caution else "")
                                              if np.isfinite(r.p_holm)
                                              else f"not yet computable ({_pairs_reached(r.pairs)} {steps:,} steps; a test needs 2)")
                 for r in tests.itertuples()]  # fmt: skip
        return KnobStudy(knob, paper_value, evals, td3_evals, episodes, runs, td3_runs, summary_table(runs, [knob]), tests, about, "\n".join(lines))
    rows = []
    for value, g in runs.groupby(knob):
        for metric in ("final", "auc"):
            rows.append({knob: value, "metric": metric, **compare(td3_runs[metric].to_numpy(), g[metric].to_numpy())})
    versus = pd.DataFrame(rows)
    values = sorted(runs[knob].unique())
    lo_v, hi_v = values[0], values[-1]
    spread = compare(runs.loc[runs[knob] == lo_v, "final"].to_numpy(), runs.loc[runs[knob] == hi_v, "final"].to_numpy())
    # The page's verdicts are one family (each value against TD3, and the grid's ends): Holm-corrected together.
    family = [versus[(versus[knob] == v) & (versus["metric"] == "final")].iloc[0].to_dict() for v in values] + [spread]
    pvals = np.array([r["p_welch"] for r in family], dtype=float)
    adjusted = np.full_like(pvals, np.nan)
    ok = ~np.isnan(pvals)
    if ok.any():
        adjusted[ok] = holm(pvals[ok])
    for r, q in zip(family, adjusted):
        r["p_holm"] = float(q)
    versus["p_holm"] = np.nan
    for v, r in zip(values, family):
        versus.loc[(versus[knob] == v) & (versus["metric"] == "final"), "p_holm"] = r["p_holm"]
    lines = ["- " + verdict(r, f"{knob} = {knob_text(v)} vs TD3") for v, r in zip(values, family)]
    lines.append("- " + verdict(family[-1], f"{knob} = {knob_text(hi_v)} vs {knob} = {knob_text(lo_v)} (the ends of the grid)"))
    stats_cols = ["diff", "ci_low", "ci_high", "p_welch", "p_holm"]
    versus[stats_cols] = versus[stats_cols].round(3)  # rounded for display only, after the lookups above
    about = "each value against plain TD3 (difference of means, TD3+EECL minus TD3, with its 95% bootstrap interval over seeds and Welch's p)"
    return KnobStudy(knob, paper_value, evals, td3_evals, episodes, runs, td3_runs, summary_table(runs, [knob]), versus, about, "\n".join(lines))


def _logged(load: Any, configs: Sequence[Any], store: Any) -> pd.DataFrame:
    """``load`` (``store.load_evals`` or ``load_episodes``) on the runs that have started, with the
    prefix their logs hold for unfinished ones; no rows if none has."""
    from eecl_lite.store import config_columns, progress

    started = [c for c in configs if progress(c, store) > 0]
    if started:
        return load(started, store, partial=True)
    names = list(config_columns(configs[0])) if configs else ["run_id", "seed"]
    return pd.DataFrame(columns=[*names, "step", "return_mean", "success_rate", "finished"])  # the columns the pages group by


#: How the pages write each EECL knob.
KNOB_SYMBOLS = {"threshold": "ε", "max_exploration_reward": "r_max", "reward_decay": "γ_e"}


def knob_text(value: float) -> str:
    """A knob's value as the pages write it: to 6 significant figures, which gives back every
    grid value exactly (the γ_e grid is rounded to 6 decimals), so a reader can copy it into a
    config and get the same run."""
    return f"{value:.6g}"


def run_label(config: Any) -> str:
    """A run's method as the pages name it, with every EECL knob it sets away from the paper's
    value, e.g. "TD3+EECL (paper) on standardised states, ε = 2.4, r_max = 0.25" (its ε always
    shown there, since the paper's 0.1 is on raw states); TD3 has no knobs."""
    from eecl_lite.config import EECLConfig

    label, reads = LABELS[config.method], method_registry.get(config.method).eecl_fields
    if not reads:  # a method without EECL knobs (TD3, RND) is its label
        return label
    paper, e = EECLConfig(), config.eecl
    parts = [f"ε = {knob_text(e.threshold)}"] if e.standardize else []
    parts += [f"{KNOB_SYMBOLS[k]} = {knob_text(getattr(e, k))}" for k in KNOB_SYMBOLS
              if k in reads and getattr(e, k) != getattr(paper, k) and not (k == "threshold" and e.standardize)]  # fmt: skip
    return ", ".join([label + (" on standardised states" if e.standardize else ""), *parts])


def _pairs_reached(n: int) -> str:
    return f"{n} seed pair has reached" if n == 1 else f"{n} seed pairs have reached"


def ablation_family(profile: str, store: Any = None, defined: Sequence[tuple[str, Any]] | None = None) -> pd.DataFrame:
    """The plan's ablation tests (book/05_plan.md, comparison 3) as one Holm family: for every knob,
    each other value of its study grid against the paper's value, paired by seed, on the mean
    evaluation return at the ablation budget of the runs whose logs reach it (``holm_family``).
    ``store``: the profile's own (``experiments.STORES``) unless given; ``defined``: as in
    ``knob_runs`` (decided here once otherwise)."""
    from eecl_lite.config import EECLConfig
    from eecl_lite.experiments import STORES, STUDY_GRIDS, budget, defined_runs, study_ablation
    from eecl_lite.store import load_evals

    store, steps = store or STORES[profile], budget(profile)
    runs = defined if defined is not None else defined_runs(profile, store)
    comparisons, which = {}, []
    for knob, grid in STUDY_GRIDS.items():
        eecl, _ = study_ablation(knob, profile, store, runs)
        at = _logged(load_evals, eecl, store)
        at = at[at["step"] == steps].set_index("seed")
        paper = getattr(EECLConfig(), knob)
        score = {v: at.loc[at[knob] == v, "return_mean"] for v in grid}
        for v in grid:
            if v == paper:
                continue
            seeds = sorted(set(score[v].index) & set(score[paper].index))
            name = f"{KNOB_SYMBOLS[knob]} = {knob_text(v)} (b) against {knob_text(paper)} (a)"
            comparisons[name] = (score[paper].loc[seeds].to_numpy(), score[v].loc[seeds].to_numpy())
            which.append((knob, v))
    table = holm_family(comparisons)
    table.insert(0, "knob", [k for k, _ in which])
    table.insert(1, "value", [v for _, v in which])
    return table


def tests_text(tests: pd.DataFrame, knob: str) -> pd.DataFrame:
    """One knob's rows of ``ablation_family`` as an ablation page prints them, narrow enough for
    the page: the value tested (each against the paper's, which the page says), the pairs, the
    IQM difference (``Δ IQM``) and its interval to one decimal, p and Holm's p to three, the smallest
    detectable difference (``holm_family``'s ``mde``) to one, the probability of improvement to
    two, and the verdict; "-" where a test is not yet computable."""
    def num(x: float, fmt: str) -> str:
        return fmt.format(x) if np.isfinite(x) else "-"

    return pd.DataFrame({
        f"{KNOB_SYMBOLS[knob]} (b)": [knob_text(v) for v in tests["value"]],
        "pairs": tests["pairs"].to_numpy(),
        "Δ IQM": [num(d, "{:+.1f}") for d in tests["diff"].astype(float)],
        "95% CI": [f"[{lo:.1f}, {hi:.1f}]" if np.isfinite(lo) else "-"
                   for lo, hi in zip(tests["ci_low"].astype(float), tests["ci_high"].astype(float))],
        "p": [num(p, "{:.3f}") for p in tests["p"].astype(float)],
        "Holm p": [num(q, "{:.3f}") for q in tests["p_holm"].astype(float)],
        "MDE": [num(m, "{:.1f}") for m in tests["mde"].astype(float)],
        "P(b>a)": [num(x, "{:.2f}") for x in tests["p_improvement"].astype(float)],
        # the page's sentences below the table say why a test is missing; the table only that it is
        "verdict": [v if np.isfinite(q) else "not yet tested" for v, q in zip(tests["verdict"], tests["p_holm"].astype(float))],
    })  # fmt: skip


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
    by = {m: at[at["method"] == m].set_index("seed")["return_mean"] for m in ("td3", "eecl")}
    if by["td3"].index.has_duplicates or by["eecl"].index.has_duplicates:
        raise ValueError(f"primary_comparison: more than one run of a method per seed at step {budget:,}")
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
    from eecl_lite.experiments import seed_list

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


def secondary_family(profile: str, store: Any = None) -> pd.DataFrame:
    """The plan's secondary comparisons (book/05_plan.md, comparison 2) as one Holm family
    (``holm_family``), at the headline's budget, on the headline's runs whose logs reach it,
    paired by seed: TD3+EECL against decay-only, EECL on standardised states at the selective
    ε against TD3, and the authors' code against the paper's EECL. ``planned_pairs``: the
    pairs the plan defines for each (the authors' code has seeds 0-2, the rest 0-4)."""
    from eecl_lite.experiments import HEADLINE_GROUPS, SELECTIVE_EPS_STD, STORES, current_study_runs, headline_budget
    from eecl_lite.store import load_evals, progress

    store = store or STORES[profile]
    budget = headline_budget(profile, store)
    headline = [c for g, c in current_study_runs(profile, store) if g in HEADLINE_GROUPS]
    ready = [c for c in headline if progress(c, store) >= budget]
    by: dict[str, pd.Series] = {}
    if ready:
        at = load_evals(ready, store, partial=True).query("step == @budget")
        kinds = {c.run_id(): run_kind(c) for c in ready}
        by = {k: g.set_index("seed")["return_mean"] for k, g in at.assign(kind=at["run_id"].map(kinds)).groupby("kind")}
    pairs = {"TD3+EECL (b) against decay-only (a)": ("decay-only", "eecl"),
             f"EECL on standardised states, ε = {SELECTIVE_EPS_STD} (b), against TD3 (a)": ("td3", "eecl-std"),
             "the authors' code (b) against the paper's EECL (a)": ("eecl", "eecl-authors-code")}  # fmt: skip

    def paired(a: str, b: str) -> tuple[np.ndarray, np.ndarray]:
        if a not in by or b not in by:
            return np.array([]), np.array([])
        seeds = sorted(set(by[a].index) & set(by[b].index))
        return by[a].loc[seeds].to_numpy(), by[b].loc[seeds].to_numpy()

    table = holm_family({name: paired(a, b) for name, (a, b) in pairs.items()})
    seeds_of = lambda k: {c.seed for c in headline if run_kind(c) == k}  # noqa: E731
    table["planned_pairs"] = [len(seeds_of(a) & seeds_of(b)) for a, b in pairs.values()]
    table.insert(1, "a", [a for a, _ in pairs.values()])
    table.insert(2, "b", [b for _, b in pairs.values()])
    return table


def page_note(configs: Sequence[Any], store: Any, profile: str, provenance: bool = False) -> str:
    """The sentence a results page opens with: which profile it shows, how many of its runs have
    finished (to which budget), the step each unfinished one's committed logs reach, and (with
    ``provenance``, on the page where the results begin, so the book says it once) the CPU types
    that trained the started ones."""
    from collections import Counter

    from eecl_lite.store import is_done, is_failed, progress, trained_on

    finished = [is_done(c, store) for c in configs]
    count = Counter(c.total_steps for c in configs)
    budgets = (f"budget {next(iter(count)):,} steps" if len(count) == 1 else  # a page can read a longer run's prefix
               "budgets: " + ", ".join(f"{n} run{'s' * (n != 1)} of {b:,} steps" for b, n in sorted(count.items())))
    text = f"This page shows the **{profile}** profile: {sum(finished)} of {len(configs)} runs finished ({budgets})."
    unfinished = [(c, progress(c, store)) for c, done in zip(configs, finished) if not done]
    # the step of the last committed evaluation (a checkpoint may be a little further on)
    said = [f"{run_label(c)} seed {c.seed} to {step:,}" + (" (failed there)" if is_failed(c, store) else "")
            for c, step in unfinished if step > 0]
    if said:
        text += f" The unfinished ones' logs reach: {'; '.join(said)} (their last evaluation)."
    if waiting := sum(step == 0 for _, step in unfinished):
        text += f" {waiting} with no evaluation past step 0 yet (most not started)."
    cpus = Counter(cpu for c in configs if (cpu := trained_on(c, store)))
    if cpus and provenance:  # bit-reproducible on the CPU type that trained them (chapter 14)
        text += " Trained on " + "; ".join(f"{cpu} ({n} run{'s' if n > 1 else ''})" for cpu, n in cpus.most_common()) + "."
    if not profile.startswith(("study", "paper")):
        text += " No agent learns Lift at this scale; the book's results are the study's (the chapter 'The paper's claims tested')."
    return text
