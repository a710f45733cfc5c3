"""The paper's own setting: the runs its plan (``book/08_plan_paper_setting.md``) fixes, and its sweep.

The authors trained on robosuite 1.4.0's Lift with the JOINT_VELOCITY controller and 300-step
episodes (``tasks.lift_authors.FIELDS``; ``eecl_lite.authors_lift`` builds it). The plan's arms:

* ``primary``: TD3 and TD3+EECL (the paper's rule: the bonus of s' added once), the paper's TD3,
  seeds 0-4, ``PRIMARY_STEPS`` each;
* ``authors-code``: the authors' TD3 (``config.AUTHORS_TD3``) with their bonus
  (``eecl-authors-code``) and without one, seeds 0-2, ``AUTHORS_CODE_STEPS`` each;
* ``literal``: the paper's "each task is executed for 5000 time steps", every arm, 5 seeds. The
  primary runs' and the authors'-code runs' first 5,000 steps are those runs (training never
  depends on the budget, and every run evaluates at 5,000), so only the authors' arms' seeds 3-4
  are runs of their own.

Every run evaluates 10 episodes every 5,000 steps to 100,000 and every 20,000 after, so its late
window (the plan's primary endpoint: the five evaluations ending at the budget) and the
mechanism steps (``MECHANISM_STEPS`` and the budget) are evaluation steps. The runs go to
``data/authors`` and train under robosuite 1.4.0's interpreter (``store.interpreter``).

``python -m eecl_lite.paper_setting paper`` trains them (resumable; ``--status``, ``--pause``,
``--list``), ``paper-smoke`` is the same shape at smoke size for CI, and ``--gate`` prints the
plan's learning gate, which reads TD3's logs only.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import pandas as pd

from eecl_lite import run_folder as rf
from eecl_lite.config import AUTHORS_TD3, RunConfig
from eecl_lite.pairing import scores_by_seed
from eecl_lite.tasks.lift_authors import FIELDS as AUTHORS_SETTING
from eecl_lite.seed_statistics import Comparison, compare, upper_bound, verdicts
from eecl_lite.store import is_done, is_failed, load_episodes, load_evals, progress

__all__ = ["scores", "arm_of", "primary_family", "primary_state", "authors_code_comparisons", "LEVEL", "PROFILES", "STORES", "PaperProfile", "base_config", "runs", "arm", "ARMS", "late_window", "late_window_steps", "Gate",
           "learning_gate", "PRIMARY_STEPS", "AUTHORS_CODE_STEPS", "LITERAL_STEPS", "MECHANISM_STEPS", "GATE_RETURN", "main"]

ROOT = Path(__file__).resolve().parent.parent
PRIMARY_STEPS = 500_000
AUTHORS_CODE_STEPS = 300_000
#: "Each task is executed for 5000 time steps" (the paper's Section IV).
LITERAL_STEPS = 5_000
#: The mechanism logs' steps (``eecl_lite.mechanism``), besides each run's budget.
MECHANISM_STEPS = (10_000, 25_000, 50_000, 100_000, 200_000)
#: The learning gate: TD3's late-window mean on seeds 0 and 1, each at least this (of a possible
#: 300 per episode; the study's 100 of 500, scaled to the shorter episode, is 60).
GATE_RETURN = 60.0
#: Evaluations in the late window, the plan's primary endpoint.
LATE_EVALS = 5


@dataclass(frozen=True)
class PaperProfile:
    """The sizes of the paper's-setting runs: a profile of the plan (``paper``) or its smoke copy."""

    primary_steps: int
    authors_code_steps: int
    literal_steps: int
    primary_seeds: tuple[int, ...]
    authors_code_seeds: tuple[int, ...]
    literal_seeds: tuple[int, ...]
    eval_every: int
    early_eval_every: int
    early_eval_until: int
    eval_episodes: int
    mechanism_steps: tuple[int, ...]
    horizon: int = 300
    start_steps: int = 1000
    checkpoint_every: int = 10_000
    learning_starts: int | None = None
    """The authors' TD3's learning_starts (None: theirs, 1280); the smoke profile's runs are shorter."""


PROFILES: dict[str, PaperProfile] = {
    "paper": PaperProfile(primary_steps=PRIMARY_STEPS, authors_code_steps=AUTHORS_CODE_STEPS, literal_steps=LITERAL_STEPS,
                          primary_seeds=(0, 1, 2, 3, 4), authors_code_seeds=(0, 1, 2), literal_seeds=(0, 1, 2, 3, 4),
                          eval_every=20_000, early_eval_every=5_000, early_eval_until=100_000, eval_episodes=10,
                          mechanism_steps=MECHANISM_STEPS),  # fmt: skip
    "paper-smoke": PaperProfile(primary_steps=600, authors_code_steps=400, literal_steps=200, primary_seeds=(0, 1), authors_code_seeds=(0,),
                                literal_seeds=(0, 1, 2), eval_every=100, early_eval_every=50, early_eval_until=200, eval_episodes=1,
                                mechanism_steps=(100, 200), horizon=100, start_steps=100, checkpoint_every=100, learning_starts=150),  # fmt: skip
}
STORES: dict[str, Path] = {"paper": ROOT / "data" / "authors", "paper-smoke": ROOT / "data" / "smoke-authors"}

#: The plan's arms: (method, whether the TD3 is the authors' variant), named as the pages name them.
ARMS: dict[str, tuple[str, bool]] = {
    "TD3": ("td3", False),
    "TD3+EECL": ("eecl", False),
    "authors' TD3": ("td3", True),
    "authors' TD3+EECL (their code)": ("eecl-authors-code", True),
}


def _profile(name: str) -> PaperProfile:
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r} of the paper's setting: choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


def base_config(profile: str = "paper") -> RunConfig:
    """The authors' environment with the profile's evaluation schedule and the paper's TD3."""
    p = _profile(profile)
    return RunConfig(env="Lift", **{**AUTHORS_SETTING, "horizon": p.horizon}, eval_every=p.eval_every, eval_episodes=p.eval_episodes,
                     early_eval_every=p.early_eval_every, early_eval_until=p.early_eval_until, probe_thresholds=(0.1,),
                     state_sample_every=50, checkpoint_every=p.checkpoint_every).replace(start_steps=p.start_steps)  # fmt: skip


def arm(name: str, seed: int, total_steps: int, profile: str = "paper") -> RunConfig:
    """The run of arm ``name`` (``ARMS``) with ``seed`` and budget ``total_steps``."""
    if name not in ARMS:
        raise ValueError(f"unknown arm {name!r}: choose one of {', '.join(ARMS)}")
    p = _profile(profile)
    method, authors_td3 = ARMS[name]
    mechanism = tuple(s for s in p.mechanism_steps if s < total_steps) + (total_steps,)
    config = base_config(profile).replace(method=method, seed=seed, total_steps=total_steps, mechanism_at=mechanism)
    if authors_td3:
        td3 = dict(AUTHORS_TD3)
        if p.learning_starts is not None:
            td3["learning_starts"] = p.learning_starts
        config = config.replace(**td3)
    return config


def runs(profile: str = "paper") -> list[tuple[str, RunConfig]]:
    """The plan's runs as ``(group, config)``, in the order the sweep trains them: the literal
    budget's own runs (minutes), then the primary pairs seed by seed, then the authors' code."""
    p = _profile(profile)
    out: list[tuple[str, RunConfig]] = []
    own = [s for s in p.literal_seeds if s not in p.authors_code_seeds]
    for s in own:
        out += [("literal", arm(a, s, p.literal_steps, profile)) for a in ("authors' TD3", "authors' TD3+EECL (their code)")]
    for s in p.primary_seeds:
        out += [("primary", arm(a, s, p.primary_steps, profile)) for a in ("TD3", "TD3+EECL")]
    for s in p.authors_code_seeds:
        out += [("authors-code", arm(a, s, p.authors_code_steps, profile)) for a in ("authors' TD3", "authors' TD3+EECL (their code)")]
    return out


def late_window_steps(total_steps: int, eval_every: int, n: int = LATE_EVALS) -> list[int]:
    """The evaluation steps of the late window: the ``n`` ending at the budget (420k-500k of 500k).
    A budget too short for ``n`` evaluations ``eval_every`` apart has no late window."""
    first = total_steps - (n - 1) * eval_every
    if first < 0:
        raise ValueError(f"a budget of {total_steps:,} steps has no late window of {n} evaluations {eval_every:,} apart")
    return [total_steps - k * eval_every for k in range(n - 1, -1, -1)]


def late_window(config: RunConfig, store: str | os.PathLike[str], end: int | None = None) -> float | None:
    """A run's primary endpoint: the mean evaluation return over the late window ending at
    ``end`` (default: its budget); None while any of those evaluations is missing.

    :raises ValueError: the window is not on the run's evaluation schedule (an ``end`` off its
        grid), or the budget has none (``late_window_steps``); said before any log is read.
    """
    end = config.total_steps if end is None else end
    window = late_window_steps(end, config.eval_every)
    if not all(config.evaluates_at(s) for s in window):
        raise ValueError(f"{config.run_id()}: the late window ending at {end:,} ({window}) is not on its evaluation schedule")
    try:
        evals = load_evals([config], store, partial=True)  # an unfinished run's committed prefix counts
    except FileNotFoundError:  # not started
        return None
    by_step = dict(zip(evals["step"].astype(int), evals["return_mean"].astype(float)))
    if any(s not in by_step for s in window):
        return None
    return float(np.mean([by_step[s] for s in window]))


@dataclass(frozen=True)
class Gate:
    """The plan's learning gate: TD3's late-window means on seeds 0-1 (None: not there yet)."""

    returns: dict[int, float | None]
    bar: float

    @property
    def verdict(self) -> str:
        """"waiting" until both seeds' windows are logged, then "passed" or "failed"."""
        if any(v is None for v in self.returns.values()):
            return "waiting"
        return "passed" if all(v >= self.bar for v in self.returns.values()) else "failed"  # type: ignore[operator]

    def sentence(self) -> str:
        """The gate and TD3's numbers, as ``--gate`` prints them."""
        shown = ", ".join(f"seed {s}: {'not yet' if v is None else f'{v:.1f}'}" for s, v in self.returns.items())
        return f"Learning gate (TD3 only, late-window mean, each seed at least {self.bar:g}): {self.verdict} ({shown})"

    def wording(self, budget: int) -> str:
        """How the verdict is read, as the plan words it for each outcome of the gate (it decides
        nothing else)."""
        if self.verdict == "passed":
            return f"TD3 passed the learning gate, so the comparison says whether EECL changes what a learning TD3 reaches in {budget:,} steps"
        if self.verdict == "failed":
            return (f"TD3 itself did not reach the learning gate's bar (a late-window mean of {self.bar:g} on seeds "
                    f"{' and '.join(map(str, self.returns))}) in {budget:,} steps, so the comparison is between two weak learners")
        return "the learning gate is not decided yet"


def learning_gate(profile: str, store: str | os.PathLike[str]) -> Gate:
    """The gate, from TD3's logs alone (it never reads TD3+EECL's)."""
    p = _profile(profile)
    bar = GATE_RETURN if profile == "paper" else -math.inf
    return Gate({s: late_window(arm("TD3", s, p.primary_steps, profile), store) for s in p.primary_seeds[:2]}, bar)


#: The return the plan's "faster convergence" comparison times (the gate's bar).
LEVEL = GATE_RETURN
#: The SAC benchmark with this controller (robosuite's own runs, horizon 500, not 300): mean return by step.
SAC_JOINT_VELOCITY = {100_000: 84.0, 500_000: 122.0, 1_000_000: 221.0, 2_000_000: 263.0}


def arm_of(config: RunConfig) -> str:
    """The plan's name of the arm ``config`` belongs to."""
    authors_td3 = config.td3.terminal_at_horizon
    return next(name for name, (method, authors) in ARMS.items() if method == config.method and authors == authors_td3)


def _steps_to(evals: pd.DataFrame, level: float, budget: int) -> float:
    """The first evaluation step whose mean return reaches ``level``, censored at ``budget``."""
    hit = evals.loc[evals["return_mean"] >= level, "step"]
    return float(hit.min()) if len(hit) else float(budget)


def scores(profile: str = "paper", store: str | os.PathLike[str] | None = None) -> pd.DataFrame:
    """One row per planned run, with every score the plan names that its logs hold so far.

    Columns: ``group``, ``arm``, ``seed``, ``run_id``, ``total_steps``, ``finished``, ``failed``
    (it stopped on an error: ``--retry-failed``), ``step``
    (its last evaluation), ``at_5k`` (the literal budget's return), ``late_window``, ``final``
    (the return at the budget), ``steps_to`` (to ``LEVEL``, censored at the budget),
    ``novel_per_10k`` (probe at ε = 0.1 over the first 100,000 steps) and ``final_eval`` (the
    final policy on 100 fixed initial states); NaN where the logs do not reach it yet."""
    store = STORES[profile] if store is None else store
    p = _profile(profile)
    rows = []
    for group, c in runs(profile):
        row: dict[str, object] = {"group": group, "arm": arm_of(c), "seed": c.seed, "run_id": c.run_id(), "total_steps": c.total_steps,
                                  "finished": is_done(c, store), "failed": is_failed(c, store), "step": progress(c, store)}  # fmt: skip
        try:
            ev = load_evals([c], store, partial=True)
        except FileNotFoundError:
            ev = None
        done = bool(row["finished"])
        if ev is not None and len(ev):
            by_step = dict(zip(ev["step"].astype(int), ev["return_mean"].astype(float)))
            row["at_5k"] = by_step.get(p.literal_steps, np.nan)
            window = late_window(c, store) if done and group != "literal" else None  # 5,000 steps have no late window
            row["late_window"] = np.nan if window is None else window
            row["final"] = by_step.get(c.total_steps, np.nan)
            row["steps_to"] = _steps_to(ev, LEVEL, c.total_steps) if done else np.nan
            reach = min(100_000, c.total_steps)
            if done:  # the episodes log is written only at checkpoints, so an unfinished run's may lag its evaluations
                episodes = load_episodes([c], store, partial=True)
                first = episodes[episodes["step"] <= reach]  # whole episodes: 333 of 300 steps cover 99,900
                row["novel_per_10k"] = float(first["novel_raw_0.1"].sum() / (first["length"].sum() / 10_000))
        final_csv = Path(store) / c.run_id() / rf.FINAL_EVAL
        row["final_eval"] = float(pd.read_csv(final_csv)["return"].mean()) if final_csv.exists() else np.nan
        rows.append(row)
    columns = ["group", "arm", "seed", "run_id", "total_steps", "finished", "failed", "step", "at_5k", "late_window", "final", "steps_to",
               "novel_per_10k", "final_eval"]  # fmt: skip
    return pd.DataFrame(rows).reindex(columns=columns)


def _wide(table: pd.DataFrame, column: str, where: str) -> pd.DataFrame:
    """``column`` with a row per seed (in seed order, whatever the table's) and a column per arm
    (``pairing``'s guard refuses two runs of one arm on one seed by name)."""
    return pd.DataFrame(scores_by_seed(table, "arm", where, score=column)).sort_index().rename_axis(index="seed", columns="arm")


def _paired(table: pd.DataFrame, group: str, a: str, b: str, column: str) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    """The seeds on which arms a and b both finished in ``group`` with a ``column`` score, and
    their scores there (a's, b's)."""
    wide = _wide(table[(table["group"] == group) & table["finished"]], column, f"{group}'s {column}")
    if a not in wide or b not in wide:
        return (), np.array([]), np.array([])
    wide = wide[[a, b]].dropna()
    return tuple(int(s) for s in wide.index), wide[a].to_numpy(float), wide[b].to_numpy(float)


#: The secondary family (book/08_plan_paper_setting.md), with the words each direction earns.
SECONDARY = {"return at the budget": ("final", ("higher", "lower")), "final policy, 100 initial states": ("final_eval", ("higher", "lower")),
             f"steps to a return of {LEVEL:g}": ("steps_to", ("slower", "faster")),
             "novel states per 10k steps (first 100k, ε = 0.1)": ("novel_per_10k", ("more", "fewer"))}  # fmt: skip


def primary_state(table: pd.DataFrame, profile: str = "paper") -> str | None:
    """Why the plan's verdict cannot be computed yet (None: it can): primary runs still to finish,
    or failed ones, named (a failed run trains again with ``--retry-failed``; the plan fixes the
    sample, so its verdict waits for it)."""
    primary = table[table["group"] == "primary"]
    failed = primary[primary["failed"].fillna(False).astype(bool) & ~primary["finished"]]
    if len(failed):
        them = "them" if len(failed) != 1 else "it"
        return (f"{len(failed)} primary run{'s' * (len(failed) != 1)} failed ({', '.join(failed['run_id'])}): the verdict waits for "
                f"{them} to be trained again (`python -m eecl_lite.paper_setting {profile} --retry-failed`)")
    if not primary["finished"].all():
        return f"{int(primary['finished'].sum())} of the primary comparison's {len(primary)} runs have finished"
    return None


def primary_family(table: pd.DataFrame, profile: str = "paper") -> dict[str, object] | None:
    """The plan's primary test, bound and secondary family, once every primary run has finished
    (None before, ``primary_state`` says why: the plan fixes the sample). TD3 is a, TD3+EECL is b;
    ``seeds`` are the pairs compared, which fall short of the plan's only where a finished run
    lacks a score (the comparison then has fewer pairs and says so)."""
    p = _profile(profile)
    if primary_state(table, profile) is not None:
        return None
    seeds, *pair = _paired(table, "primary", "TD3", "TD3+EECL", "late_window")
    if len(seeds) < 2:
        return None
    main_cmp = compare(*pair, paired=True, statistic="mean")
    out: dict[str, object] = {"primary": verdicts({"late-window return": main_cmp})["late-window return"],
                              "bound": upper_bound(*pair, paired=True, statistic="mean"), "pairs": len(seeds),
                              "seeds": seeds, "planned_seeds": p.primary_seeds}  # fmt: skip
    family: dict[str, Comparison] = {}
    words: dict[str, tuple[str, str]] = {}
    missing: list[str] = []
    for name, (column, w) in SECONDARY.items():
        on, a, b = _paired(table, "primary", "TD3", "TD3+EECL", column)
        keep = np.isin(on, seeds)  # each member on the primary's pairs, all of them
        if keep.sum() == len(seeds):
            family[name], words[name] = compare(a[keep], b[keep], paired=True, statistic="mean"), w
        else:  # a final policy not yet evaluated, say: the member is not computed on fewer pairs
            missing.append(f"{name} ({int(keep.sum())} of {len(seeds)} pairs)")
    # the plan corrects the four together: a family with a member missing would correct less,
    # so none is worded until all four are there on the primary's pairs
    out["secondary"] = verdicts(family, words) if not missing else {}
    out["secondary_missing"] = missing
    return out


def authors_code_comparisons(table: pd.DataFrame, profile: str = "paper", store: str | os.PathLike[str] | None = None) -> dict[str, Comparison]:
    """The described comparisons on three seeds (late window at the 300,000-step budget): the
    authors' code against the authors' TD3, and the authors' TD3 against the paper's TD3 (the
    primary TD3 runs' window ending at 300,000 steps: the six TD3 deviations jointly). ``store``:
    the one ``table`` was read from (default: the profile's)."""
    p = _profile(profile)
    out: dict[str, Comparison] = {}
    done = table[table["finished"]]
    ours = _wide(done[(done["group"] == "authors-code")], "late_window", "authors-code's late_window")
    if {"authors' TD3", "authors' TD3+EECL (their code)"} <= set(ours.columns):
        both = ours[["authors' TD3", "authors' TD3+EECL (their code)"]].dropna()
        if len(both) >= 2:
            out["their bonus on their TD3"] = compare(both.iloc[:, 0], both.iloc[:, 1], paired=True, statistic="mean")
    store = STORES[profile] if store is None else store
    paper_td3 = {s: late_window(arm("TD3", s, p.primary_steps, profile), store, end=p.authors_code_steps) for s in p.authors_code_seeds}
    if "authors' TD3" in ours.columns:
        seeds = [s for s in p.authors_code_seeds if s in ours.index and np.isfinite(ours.loc[s, "authors' TD3"]) and paper_td3[s] is not None]
        if len(seeds) >= 2:
            out["the authors' TD3 against the paper's"] = compare([paper_td3[s] for s in seeds], ours.loc[seeds, "authors' TD3"], paired=True,
                                                                  statistic="mean")  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    """The command line: train the plan's runs (resumable), or ``--list``, ``--status``,
    ``--pause`` or ``--gate``; 0 on success."""
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.paper_setting",
                                     description="Train the runs of the paper's own setting (robosuite 1.4.0; resumable).")  # fmt: skip
    parser.add_argument("profile", choices=list(PROFILES))
    parser.add_argument("--workers", type=int, default=2, help="training processes at once (default 2)")
    parser.add_argument("--store", type=Path, default=None, help="run store (default: the profile's)")
    parser.add_argument("--checkpoint-dir", type=Path, default=None, help="checkpoint directory (default: $EECL_LITE_CHECKPOINTS or ~/.cache/eecl_lite/checkpoints)")
    parser.add_argument("--list", action="store_true", help="print the runs and their ids, train nothing")
    parser.add_argument("--status", action="store_true", help="every run: done / running / paused / orphaned / failed / not started")
    parser.add_argument("--pause", action="store_true", help="stop every run at its next checkpoint and pack it into <run>/resume.pt")
    parser.add_argument("--gate", action="store_true", help="print the learning gate (TD3's numbers only)")
    parser.add_argument("--restart", action="store_true", help="train from step 0 unfinished runs whose logs have no checkpoint here")
    parser.add_argument("--retry-failed", action="store_true", help="train failed runs again")
    args = parser.parse_args(argv)
    from eecl_lite.sweep import pause, print_status, sweep

    store = args.store or STORES[args.profile]
    if args.pause:
        return pause(store, args.checkpoint_dir)
    planned = runs(args.profile)
    if args.list:
        for group, c in planned:
            print(f"{group:13s} {c.run_id()}  {c.total_steps:>7,} steps")
        return 0
    if args.gate:
        print(learning_gate(args.profile, store).sentence())
        return 0
    configs = [c for _, c in planned]
    if args.status:
        print_status(configs, store, args.checkpoint_dir)
        return 0
    return sweep(configs, store, workers=args.workers, checkpoint_root=args.checkpoint_dir, retry_failed=args.retry_failed, restart=args.restart)


if __name__ == "__main__":
    sys.exit(main())
