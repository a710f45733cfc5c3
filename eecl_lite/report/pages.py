"""Page assembly: the study's runs read from their store and put together as the chapters show
them (knob studies, the ablation and secondary families, each page's provenance note), and
``source`` for printing the code a page explains."""

from __future__ import annotations

import inspect
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from eecl_lite import run_folder as rf
from eecl_lite.config import EECLConfig
from eecl_lite.experiments import (HEADLINE_GROUPS, SELECTIVE_EPS_STD, STORES, STUDY_GRIDS, ablation, budget, comparison, current_study_runs,
                                   defined_runs, headline_budget, is_study, study_ablation)
from eecl_lite.report.comparisons import compare, holm_family, scores_by_seed, verdict
from eecl_lite.report.figures import KNOB_SYMBOLS, LABELS, knob_text, run_kind, run_label
from eecl_lite.report.metrics import per_run, summary_table
from eecl_lite.seed_statistics import holm
from eecl_lite.store import config_columns, is_done, is_failed, load_episodes, load_eval_episodes, load_evals, progress, run_dir, trained_on

__all__ = ["source", "KnobStudy", "knob_runs", "knob_study", "ablation_family", "tests_text", "secondary_family", "page_note", "q_against_return"]  # fmt: skip


def source(obj: object) -> None:
    """Print where ``obj`` is defined (path:line, relative to the repository) and its code."""
    obj = inspect.unwrap(obj)  # see through decorators such as torch.no_grad
    lines, start = inspect.getsourcelines(obj)
    path = Path(inspect.getsourcefile(obj)).resolve()
    root = Path(__file__).resolve().parents[2]  # eecl_lite/report/pages.py -> the repository
    print(f"# {path.relative_to(root)}:{start}")
    print("".join(lines).rstrip())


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
    started = [c for c in configs if progress(c, store) > 0]
    if started:
        return load(started, store, partial=True)
    names = list(config_columns(configs[0])) if configs else ["run_id", "seed"]
    return pd.DataFrame(columns=[*names, "step", "return_mean", "success_rate", "finished"])  # the columns the pages group by


def _pairs_reached(n: int) -> str:
    return f"{n} seed pair has reached" if n == 1 else f"{n} seed pairs have reached"


def ablation_family(profile: str, store: Any = None, defined: Sequence[tuple[str, Any]] | None = None) -> pd.DataFrame:
    """The plan's ablation tests (book/05_plan.md, comparison 3) as one Holm family: for every knob,
    each other value of its study grid against the paper's value, paired by seed, on the mean
    evaluation return at the ablation budget of the runs whose logs reach it (``holm_family``).
    ``store``: the profile's own (``experiments.STORES``) unless given; ``defined``: as in
    ``knob_runs`` (decided here once otherwise)."""
    store, steps = store or STORES[profile], budget(profile)
    runs = defined if defined is not None else defined_runs(profile, store)
    comparisons, which = {}, []
    for knob, grid in STUDY_GRIDS.items():
        eecl, _ = study_ablation(knob, profile, store, runs)
        at = _logged(load_evals, eecl, store)
        paper = getattr(EECLConfig(), knob)
        by = scores_by_seed(at[at["step"] == steps], knob, f"ablation_family ({knob}) at step {steps:,}")
        score = {v: by.get(v, pd.Series(dtype=float)) for v in grid}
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


def secondary_family(profile: str, store: Any = None) -> pd.DataFrame:
    """The plan's secondary comparisons (book/05_plan.md, comparison 2) as one Holm family
    (``holm_family``), at the headline's budget, on the headline's runs whose logs reach it,
    paired by seed: TD3+EECL against decay-only, EECL on standardised states at the selective
    ε against TD3, and the authors' code against the paper's EECL. ``planned_pairs``: the
    pairs the plan defines for each (the authors' code has seeds 0-2, the rest 0-4)."""
    store = store or STORES[profile]
    budget = headline_budget(profile, store)
    headline = [c for g, c in current_study_runs(profile, store) if g in HEADLINE_GROUPS]
    ready = [c for c in headline if progress(c, store) >= budget]
    by: dict[str, pd.Series] = {}
    if ready:
        at = load_evals(ready, store, partial=True).query("step == @budget")
        kinds = {c.run_id(): run_kind(c) for c in ready}
        by = scores_by_seed(at.assign(kind=at["run_id"].map(kinds)), "kind", f"secondary_family at step {budget:,}")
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
    if cpus and provenance:  # bit-reproducible on the CPU type that trained them (chapter 15)
        text += " Trained on " + "; ".join(f"{cpu} ({n} run{'s' if n > 1 else ''})" for cpu, n in cpus.most_common()) + "."
    if not profile.startswith(("study", "paper")):
        text += " No agent learns Lift at this scale; the book's results are the study's (the chapter 'The paper's claims tested')."
    return text


def q_against_return(mech: pd.DataFrame, step: int, methods: Sequence[str] | None = None) -> str:
    """The mechanism figure's critics at ``step`` in words, from ``mechanism_summary``'s rows: per
    method, the critics' mean Q at the probe states against the discounted return that followed,
    and on how many seeds Q stood above it. ``methods``: exactly these, in this order, each
    required at ``step``; None: every method logged there, TD3, TD3+EECL and decay-only first.
    The one wording of the page and the answer (descriptive: it tests nothing)."""
    at = mech[mech["step"] == step].set_index("method")
    if at.index.has_duplicates:
        raise ValueError(f"q_against_return: more than one row per method at step {step:,} ({', '.join(at.index[at.index.duplicated()])})")
    first = ("td3", "eecl", "decay-only")
    order = list(methods) if methods is not None else [m for m in first if m in at.index] + [m for m in at.index if m not in first]
    missing = [m for m in order if m not in at.index]
    if missing or not order:
        raise ValueError(f"q_against_return: no row at step {step:,} for {', '.join(missing) or 'any method'}")
    return "; ".join(f"{LABELS[m]} {at.at[m, 'q']:.1f} against {at.at[m, 'mc_return']:.1f} "
                     f"(Q above it on {int(at.at[m, 'q_above'])} of {int(at.at[m, 'seeds'])} seeds)" for m in order)  # fmt: skip
