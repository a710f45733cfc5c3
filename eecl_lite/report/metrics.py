"""Pure metrics of run logs: one number per run (seeds are the unit of replication, never
evaluation episodes), bonus accounting and novel-state rates. No figures, no verdicts."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd
from scipy.integrate import trapezoid

__all__ = [
    "HELD_STEPS", "SAC_ANCHOR", "held_success", "per_run", "steps_to", "step_weighted_mean", "novel_per_window", "novel_rate",
    "BONUS_COLUMNS", "bonus_paid_by", "bonus_per_run", "bonus_use", "common_steps", "summary_table", "mechanism_summary"
]  # fmt: skip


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


def mechanism_summary(q: pd.DataFrame, dead: pd.DataFrame, by: str = "method") -> pd.DataFrame:
    """The mechanism figure in numbers, one row per ``by`` value and logged step: the critics'
    mean Q at the probe states (``q``, the two critics averaged, then the probes, then the
    seeds), the discounted return that followed them (``mc_return``, likewise), on how many
    seeds Q stood above that return (``q_above``, of ``seeds``), and the share of the critics'
    hidden units that were dead (``dead``, pooled over the seeds). Rows of ``q_probe.csv`` and
    ``dead_units.csv`` with ``by`` and ``seed`` columns (``replay.mechanism_logs``)."""
    per_seed = (q.assign(q=(q["q1"] + q["q2"]) / 2).groupby([by, "step", "seed"])[["q", "mc_return"]].mean().reset_index())
    out = per_seed.groupby([by, "step"]).agg(q=("q", "mean"), mc_return=("mc_return", "mean"), seeds=("seed", "nunique"))
    out["q_above"] = per_seed.assign(above=per_seed["q"] > per_seed["mc_return"]).groupby([by, "step"])["above"].sum()
    critics = dead[dead["network"].isin(["q1", "q2"])].groupby([by, "step"])[["dead", "units"]].sum()
    out["dead"] = critics["dead"] / critics["units"]
    return out.reset_index()
