"""The book's answer, claim by claim, in both settings: the table the introduction opens with.

The paper claims three things for TD3+EECL over TD3: a higher return, faster convergence and more
exploration. For each, in the study's benchmark setting, the TD3/TD3+EECL pairs of every seed the
study finished at 500,000 steps (the plan's five and amendment 2's five more) are compared with
``seed_statistics.compare`` and worded by ``seed_statistics.verdicts`` (Holm across the three):

* return: the mean of the five evaluations from 420k to 500k steps (a post-hoc endpoint, less
  noisy than one evaluation), with the one-sided 95% bound on EECL's benefit; the plan's own
  registered verdict (five pairs, the IQM at 500k) is stated beside it;
* convergence: steps to a mean evaluation return of 100, censored at the budget;
* exploration: novel states per 10,000 steps at the paper's ε = 0.1 on raw states (the probe
  memory, which pays nothing, so TD3 is measured the same way).

``python -m eecl_lite.answer`` prints the table. In the paper's own setting the same is computed once its primary runs have ended
(``paper_setting.primary_family``); until then the row says how far they are.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from eecl_lite import paper_setting
from eecl_lite import run_folder as rf
from eecl_lite.experiments import STORES, current_study_runs, headline_budget, primary_runs
from eecl_lite.report import HELD_STEPS, held_success, novel_rate, primary_comparison, steps_to
from eecl_lite.seed_statistics import compare, upper_bound, verdicts
from eecl_lite.store import is_done, load_episodes, load_eval_episodes, load_evals

__all__ = ["Answer", "study_answer", "answer_table", "mechanism_sentence", "post_hoc", "finished_pairs", "sign_test", "LEVEL", "main"]

#: The study's convergence level (book/05_plan.md: steps to a mean evaluation return of 100).
LEVEL = 100.0
#: The words each claim's direction earns (TD3+EECL minus TD3).
WORDS = {"higher return": ("higher", "lower"), "faster convergence": ("slower", "faster"), "more exploration": ("more", "fewer")}


@dataclass(frozen=True)
class Answer:
    """One setting's answer: per claim, the verdict's word and the numbers behind it."""

    rows: dict[str, str]
    pairs: int
    registered: str
    budget: int


def _late_window(evals: pd.DataFrame, end: int, every: int) -> pd.Series:
    window = [end - k * every for k in range(4, -1, -1)]
    return evals[evals["step"].isin(window)].groupby("run_id")["return_mean"].mean()


def finished_pairs(profile: str, store: str | os.PathLike[str]) -> tuple[int, list[int], dict[str, list]]:
    """The headline budget, the seeds whose TD3 and TD3+EECL runs both finished there (the plan's
    and amendment 2's), and those runs by method in seed order."""
    budget = headline_budget(profile, store)
    planned = primary_runs(profile, store) + [c for g, c in current_study_runs(profile, store) if g == "extension"]
    done = [c for c in planned if is_done(c, store) and c.total_steps == budget]
    seeds = sorted({c.seed for c in done if c.method == "td3"} & {c.seed for c in done if c.method == "eecl"})
    pairs = {m: [next(c for c in done if c.method == m and c.seed == s) for s in seeds] for m in ("td3", "eecl")}
    return budget, seeds, pairs


def study_answer(store: str | os.PathLike[str] | None = None, profile: str = "study") -> Answer | None:
    """The study's answer on every finished seed pair at its headline budget (None: no pair yet)."""
    store = STORES[profile] if store is None else store
    budget, seeds, pairs = finished_pairs(profile, store)
    if len(seeds) < 2:
        return None
    evals = load_evals(pairs["td3"] + pairs["eecl"], store)
    every = pairs["td3"][0].eval_every
    late = _late_window(evals, budget, every)
    scores = {m: np.array([late[c.run_id()] for c in pairs[m]]) for m in pairs}
    reach = {m: np.array([np.nan_to_num(steps_to(evals[evals["run_id"] == c.run_id()], LEVEL), nan=budget) for c in pairs[m]]) for m in pairs}
    episodes = load_episodes(pairs["td3"] + pairs["eecl"], store)
    column = "novel_raw_0.1"
    novel = {m: novel_rate(episodes, column, run_ids=[c.run_id() for c in pairs[m]]).to_numpy() for m in pairs}
    family = {"higher return": compare(scores["td3"], scores["eecl"], paired=True, statistic="mean"),
              "faster convergence": compare(reach["td3"], reach["eecl"], paired=True, statistic="mean"),
              "more exploration": compare(novel["td3"], novel["eecl"], paired=True, statistic="mean")}  # fmt: skip
    said = verdicts(family, WORDS)
    held = held_success(load_eval_episodes(pairs["td3"] + pairs["eecl"], store))
    held = held[held["step"] == budget].groupby("method")["held"].mean()
    bound = upper_bound(scores["td3"], scores["eecl"], paired=True, statistic="mean")
    c = said["higher return"].comparison
    plan = primary_comparison(evals[evals["seed"].isin(sorted({k.seed for k in primary_runs(profile, store)}))], budget)
    registered = (f"the plan's registered verdict ({len(plan.seeds)} pairs, IQM at {budget:,}): {plan.direction}, "
                  f"{plan.diff:+.1f} [{plan.ci_low:.1f}, {plan.ci_high:.1f}]") if plan is not None else "the plan's verdict: not computable"  # fmt: skip
    rows = {
        "higher return": (f"**{said['higher return'].word}**: {c.estimate:+.1f} [{c.low:.1f}, {c.high:.1f}] late-window return; "
                          f"EECL raises it by at most {bound:.1f} (one-sided 95%)"),
        "faster convergence": (f"**{said['faster convergence'].word}**: {said['faster convergence'].comparison.estimate:+,.0f} steps to a return "
                               f"of {LEVEL:g} [{said['faster convergence'].comparison.low:+,.0f}, {said['faster convergence'].comparison.high:+,.0f}]"),
        "more exploration": (f"**{said['more exploration'].word}**: {said['more exploration'].comparison.estimate:+,.0f} novel states per 10k steps "
                             f"[{said['more exploration'].comparison.low:+,.0f}, {said['more exploration'].comparison.high:+,.0f}]"),
        "held success": f"TD3 {100 * held.get('td3', np.nan):.0f}%, TD3+EECL {100 * held.get('eecl', np.nan):.0f}% of final episodes held ≥ {HELD_STEPS} steps",
    }  # fmt: skip
    return Answer(rows, len(seeds), registered, budget)


def sign_test(a: np.ndarray, b: np.ndarray) -> tuple[int, int, float]:
    """The exact two-sided sign test of b against a: (pairs where b is higher, pairs that differ, p)."""
    from scipy import stats

    d = np.asarray(b, float) - np.asarray(a, float)
    d = d[np.isfinite(d)]  # a pair with a missing score votes neither way
    up, n = int((d > 0).sum()), int((d != 0).sum())
    return up, n, float(stats.binomtest(up, n, 0.5).pvalue) if n else 1.0


def post_hoc(store: str | os.PathLike[str] | None = None, profile: str = "study") -> pd.DataFrame:
    """The post-hoc analyses of issue 42 on every finished seed pair at the headline budget, each
    labelled as not pre-registered: the late-window mean, the final policy on 100 fixed initial
    states (where ``final_eval.csv`` exists for every pair), the area under the curve (mean over
    evaluations after step 0), steps to a return of 100 (censored at the budget) and, where the
    runs evaluate there, the return at 100k. Each row: the paired t interval (``compare``; as
    text, and as ``low`` and ``high``), the exact sign test, Holm across the rows."""
    from pathlib import Path

    from eecl_lite.seed_statistics import holm

    store = STORES[profile] if store is None else store
    budget, seeds, pairs = finished_pairs(profile, store)
    if len(seeds) < 2:
        return pd.DataFrame()
    evals = load_evals(pairs["td3"] + pairs["eecl"], store)
    late = _late_window(evals, budget, pairs["td3"][0].eval_every)
    of = lambda c: evals[evals["run_id"] == c.run_id()]  # noqa: E731
    metrics = {
        f"late-window mean ({budget - 4 * pairs['td3'][0].eval_every:,}-{budget:,})": lambda c: late[c.run_id()],
        "mean over the evaluations after step 0 (the plan's area; early evaluations are denser)": lambda c: of(c).query("step > 0")["return_mean"].mean(),
        f"steps to a return of {LEVEL:g} (censored at {budget:,})": lambda c: np.nan_to_num(steps_to(of(c), LEVEL), nan=budget),
    }  # fmt: skip
    if budget >= 100_000 and pairs["td3"][0].evaluates_at(100_000):  # a profile with a shorter budget has no such row
        metrics["return at 100k"] = lambda c: of(c).set_index("step")["return_mean"][100_000]
    final = [Path(store) / c.run_id() / rf.FINAL_EVAL for m in pairs for c in pairs[m]]
    if all(f.exists() for f in final):
        metrics["final policy on 100 fixed initial states"] = lambda c: pd.read_csv(Path(store) / c.run_id() / rf.FINAL_EVAL)["return"].mean()
    rows = []
    for name, f in metrics.items():
        a, b = np.array([f(c) for c in pairs["td3"]], float), np.array([f(c) for c in pairs["eecl"]], float)
        c = compare(a, b, paired=True, statistic="mean")
        up, n, p_sign = sign_test(a, b)
        rows.append({"analysis (post hoc)": name, "pairs": len(a), "TD3 mean": a.mean(), "TD3+EECL mean": b.mean(), "difference": c.estimate,
                     "95% interval (paired t)": f"[{c.low:.1f}, {c.high:.1f}]", "p (paired t)": c.p_value,
                     "TD3+EECL higher on": f"{up} of {n}", "p (exact sign test)": p_sign, "low": c.low, "high": c.high})  # fmt: skip
    table = pd.DataFrame(rows)
    table.insert(len(table.columns) - 2, "p (t), Holm", holm(table["p (paired t)"].to_numpy()))
    return table


def _paper_answer(profile: str) -> dict[str, str]:
    table = paper_setting.scores(profile)
    family = paper_setting.primary_family(table, profile)
    if family is None:
        state = paper_setting.primary_state(table, profile) or "fewer than two primary pairs have a late-window score"
        return dict.fromkeys([*WORDS, "held success"], f"running: {state}")
    v, sec = family["primary"], family["secondary"]
    c = v.comparison
    gate = paper_setting.learning_gate(profile, paper_setting.STORES[profile]).wording(paper_setting.PROFILES[profile].primary_steps)
    rows = {"higher return": (f"**{v.word}**: {c.estimate:+.1f} [{c.low:.1f}, {c.high:.1f}] late-window return "
                              f"({family['pairs']} pairs); at most {family['bound']:.1f} (one-sided 95%); {gate}")}
    waiting = "waiting for the whole secondary family (" + "; ".join(family["secondary_missing"]) + ")"
    for claim, name in (("faster convergence", f"steps to a return of {paper_setting.LEVEL:g}"),
                        ("more exploration", "novel states per 10k steps (first 100k, ε = 0.1)")):  # fmt: skip
        s = sec.get(name)
        rows[claim] = f"**{s.word}**: {s.comparison.estimate:+,.1f} [{s.comparison.low:+,.1f}, {s.comparison.high:+,.1f}] {name}" if s else waiting
    rows["held success"] = "not in this setting's plan"
    return rows


def mechanism_sentence(until: int = 100_000, **where: object) -> str:
    """What the mechanism replays (``replay.mechanism_logs``; ``where`` passes its ``store``,
    ``runs`` and ``source``) show of the critics at ``until`` steps, in one sentence: per method,
    the critics' mean Q at the probe states against the discounted return that followed and on
    how many seeds Q stood above it. Descriptive, and said only once every replay has reached
    ``until``; before that, how many have."""
    from eecl_lite.replay import mechanism_logs
    from eecl_lite.report import mechanism_summary, q_against_return

    q, dead, replays = mechanism_logs(until=until, **where)
    done = int((replays["logged to"] >= until).sum()) if len(replays) else 0
    if not len(q) or done < len(replays):
        return f"The mechanism replays are running: {done} of {len(replays)} have reached {until:,} steps."
    said = q_against_return(mechanism_summary(q, dead), until)
    return (f"At {until:,} steps the critics' mean Q at the probe states, against the discounted return that followed: {said}. "
            f"Replays of {replays['seed'].nunique()} seeds: this describes, it tests nothing.")


def answer_table(study_profile: str = "study", paper_profile: str = "paper") -> tuple[pd.DataFrame, Answer | None]:
    """The introduction's table: one row per claim, one column per setting."""
    study = study_answer(profile=study_profile)
    paper = _paper_answer(paper_profile)
    rows = [{"the paper's claim": claim,
             f"benchmark setting (robosuite 1.5.2, OSC_POSE, {study.pairs if study else 0} seed pairs, {study.budget if study else 0:,} steps)":
                 study.rows[claim] if study else "no finished pair",
             "the paper's own setting (robosuite 1.4.0, JOINT_VELOCITY, 300-step episodes)": paper[claim]}
            for claim in [*WORDS, "held success"]]  # fmt: skip
    return pd.DataFrame(rows), study


def main() -> int:
    """Print the answer table (the README's and the introduction's numbers)."""
    import warnings

    warnings.filterwarnings("ignore")
    table, study = answer_table()
    for row in table.itertuples(index=False):
        print(f"{row[0]}:")
        for column, value in zip(table.columns[1:], row[1:]):
            print(f"  {column}: {str(value).replace('**', '')}")
    if study is not None:
        print(study.registered)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
