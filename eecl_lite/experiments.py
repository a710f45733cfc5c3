"""The book's experiments: profiles (how big) and the runs each chapter needs.

A profile fixes the budget of every run; the chapters fix what varies. Notebooks, ``make
reproduce`` and ``python -m eecl_lite.experiments PROFILE`` all build their run lists here, so
the runs a chapter reads are exactly the runs the sweep trained.

Profiles:

* ``smoke`` -- CI: every chapter in a minute or two (tiny Lift runs, 2 seeds); its store is
  ``data/smoke`` and is not committed.
* ``quick`` -- the cheap profile (the book's first results; no agent learns Lift at its scale, so
  the book now shows the study's): Panda Lift, horizon 200, 3 seeds; 10,000 steps per run for the comparison and the variants (twice the paper's "5000 time
  steps"), 6,000 for the ablations; about two hours of training on two cores. Store
  ``data/runs`` (committed).
* ``study`` -- the book's published study (``study_runs``): Panda Lift with robosuite's own SAC
  benchmark settings (horizon 500, dense reward, 20 Hz, OSC_POSE, ``hard_reset=False``) and the
  authors' robosuite 1.4.0 observation set; 10 evaluation episodes every 20k steps and every 10k
  over the first 100k; a pilot of 500k-step runs, a 200k-step headline with controls, 100k-step
  ablations. Every run keeps a sample of its states and measures novelty with probe memories.
  Its analysis plan is fixed in the book (``book/05_plan.md``) before its data exist; its amendments
  say when and why it changed.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from eecl_lite.config import EECLConfig, RunConfig
from eecl_lite.seed_statistics import iqm, min_detectable_effect, seeds_needed
from eecl_lite.store import load_evals, progress

__all__ = ["Profile", "PROFILES", "GRIDS", "STORES", "base_config", "comparison", "ablation", "budget", "variants", "all_runs",
           "study_runs", "STUDY_GRIDS", "defined_runs", "study_ablation", "study_variants", "long_study_runs", "current_study_runs", "headline_budget", "primary_runs", "pilot_budget", "pilot_runs", "learning_gate", "SeedCount", "seed_count", "seed_list",
           "EXTENSION_FACTOR", "TRAINING_ORDER", "study_sweep", "HEADLINE_GROUPS", "GROUP_NAMES", "benchmark_script",
           "exploration_runs", "exploration_arms", "EXPLORATION_STORES", "EXPLORATION_STEPS", "EXPLORATION_NOISE"]

ROOT = Path(__file__).resolve().parent.parent


def benchmark_script(name: str) -> ModuleType:
    """``benchmarks/<name>.py`` loaded as a module, for the pages and tests that reuse a
    benchmark's readers (the scripts are run as files by ``make bench``, not installed)."""
    path = ROOT / "benchmarks" / f"{name}.py"
    if not path.is_file():
        known = ", ".join(sorted(f.stem for f in path.parent.glob("*.py")))
        raise FileNotFoundError(f"no benchmark script {name!r} at {path}: the scripts are {known}")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]  # a file location always has a loader
    return module


@dataclass(frozen=True)
class Profile:
    """A profile: its runs' base ``RunConfig`` (Lift and the paper's hyperparameters, with
    ``overrides`` by field name), its kind, and how the sweep shapes its runs. The run fields live
    in ``RunConfig`` alone; a profile reads them from its base (``profile.total_steps``)."""

    seeds: tuple[int, ...]
    overrides: Mapping[str, Any]
    kind: str = "plain"
    """study: the pre-registered study's shape (its plan, gates and amendments decide its runs); plain: a fixed set of runs."""
    ablation_steps: int | None = None
    """Budget of the ablation runs (None: ``total_steps``); see ``ablation``."""
    milestone: int | None = None
    """The sweep brings every run to this step before any goes further."""

    def __post_init__(self) -> None:
        if self.kind not in PROFILE_KINDS:
            raise ValueError(f"Profile kind must be one of {', '.join(PROFILE_KINDS)}, got {self.kind!r}")
        try:
            self.config  # a misspelt field would otherwise drop out silently
        except TypeError as err:
            raise TypeError(f"Profile overrides name a field RunConfig does not have: {err}") from None

    @property
    def config(self) -> RunConfig:
        """The base every run of the profile starts from."""
        return RunConfig(env="Lift").replace(**self.overrides)

    @property
    def is_study(self) -> bool:
        return self.kind == "study"

    def __getattr__(self, name: str) -> Any:  # a run field, read from the base config
        if name.startswith("_") or name in _PROFILE_FIELDS:  # not set yet (copy, unpickling): never recurse
            raise AttributeError(name)
        flat = self.config.flat()
        if name not in flat:
            raise AttributeError(f"Profile has no field {name!r}, and RunConfig neither")
        return flat[name]


#: What kinds of profile there are (``Profile.kind``).
PROFILE_KINDS = ("plain", "study")
_PROFILE_FIELDS = frozenset(f.name for f in dataclasses.fields(Profile)) | {"config", "is_study"}


PROFILES: dict[str, Profile] = {
    "smoke": Profile(seeds=(0, 1), overrides={"total_steps": 600, "eval_every": 300, "eval_episodes": 1, "horizon": 100, "start_steps": 200}),
    "quick": Profile(seeds=(0, 1, 2), overrides={"total_steps": 10_000, "eval_every": 2000, "eval_episodes": 3, "horizon": 200}, ablation_steps=6000),
    "study": Profile(
        seeds=(0, 1, 2, 3, 4), kind="study", ablation_steps=100_000, milestone=200_000,
        overrides={"total_steps": 200_000, "eval_every": 20_000, "eval_episodes": 10, "horizon": 500, "observation_set": "robosuite-1.4.0",
                   "early_eval_every": 10_000, "early_eval_until": 100_000, "state_sample_every": 50, "probe_thresholds": (0.1,),
                   "probe_thresholds_std": (2.4,), "checkpoint_every": 10_000},
    ),  # fmt: skip
    # The study's shape at smoke size: CI runs its sweep commands (status, pause, milestone) on it,
    # and seed 2 (beyond the pilot's) gives amendment 1's primary group a run to train.
    "study-smoke": Profile(
        seeds=(0, 1, 2), kind="study", ablation_steps=200, milestone=200,
        overrides={"total_steps": 400, "eval_every": 200, "eval_episodes": 1, "horizon": 100, "start_steps": 100,
                   "observation_set": "robosuite-1.4.0", "early_eval_every": 100, "early_eval_until": 200, "state_sample_every": 50,
                   "probe_thresholds": (0.1,), "probe_thresholds_std": (2.4,), "checkpoint_every": 100},
    ),  # fmt: skip
}


def is_study(profile: str) -> bool:
    """Whether ``profile`` has the pre-registered study's shape (``Profile.kind``)."""
    return _profile(profile).is_study

#: Where each profile's runs live, relative to the repository.
STORES: dict[str, Path] = {"smoke": ROOT / "data" / "smoke", "quick": ROOT / "data" / "runs", "study": ROOT / "data" / "runs",
                           "study-smoke": ROOT / "data" / "smoke"}  # fmt: skip

# -- the study's radii, read off data/novelty/random_actions.csv (python -m eecl_lite.novelty_scan;
# tests/test_experiments.py checks them against it): the fraction of random-action states that
# are novel is 50% at 2.4 on standardised 1.4.0 states, and 50% / 10% at 1.0 / 1.7 on raw ones;
# at the paper's 0.1 every state is novel.
SELECTIVE_EPS_STD = 2.4
RAW_EPS_GRID = (0.1, 1.0, 1.7)
PILOT_STEPS = 500_000
#: After a failed gate the pilot runs continue together, this many steps at a time.
PILOT_STRIDE = 100_000
#: gamma_e with a third, one and six times the paper's half-life (ln 0.5 / ln 0.997 = 231 novel states).
DECAY_GRID = tuple(round(0.5 ** (1 / (f * math.log(0.5) / math.log(0.997))), 6) for f in (1 / 3, 1, 6))
RMAX_GRID = (0.25, 0.75, 2.25)

#: The values each ablation tries (the paper's value is the middle one).
GRIDS: dict[str, tuple[float, ...]] = {
    "threshold": (0.03, 0.1, 0.3),
    "max_exploration_reward": (0.25, 0.75, 2.0),
    "reward_decay": (0.99, 0.997, 0.9995),
}


def _profile(name: str) -> Profile:
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}: choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


def base_config(profile: str) -> RunConfig:
    """Panda Lift, dense reward, with the profile's budget and the paper's hyperparameters."""
    return _profile(profile).config


def _seeds(profile: str, seeds: tuple[int, ...] | list[int] | None) -> tuple[int, ...]:
    return tuple(seeds) if seeds is not None else _profile(profile).seeds


def comparison(profile: str, seeds: tuple[int, ...] | list[int] | None = None) -> list[RunConfig]:
    """TD3 against TD3+EECL (the paper's variant), every seed: the quick profile's comparison
    (its ablation pages' reference; the study's runs are ``study_runs``)."""
    base = base_config(profile)
    return [base.replace(method=m, seed=s) for m in ("td3", "eecl") for s in _seeds(profile, seeds)]


def ablation(knob: str, profile: str, values: tuple[float, ...] | list[float] | None = None, seeds: tuple[int, ...] | list[int] | None = None) -> list[RunConfig]:
    """The quick profile's ablations (chapters 10-12 at ``profile="quick"``; the study's are
    ``study_ablation``): TD3+EECL with one EECL knob varied over ``values``, every seed.

    The runs get the profile's ``ablation_steps``, except at the paper's value of the knob:
    there the comparison's run is reused. Training never depends on the budget (evaluations do not
    touch the training random streams), so the first ``ablation_steps`` steps of that longer
    run are exactly the shorter run; ``budget`` tells readers where to cut its curve.
    """
    if knob not in GRIDS:
        raise ValueError(f"unknown EECL knob {knob!r}: choose one of {', '.join(GRIDS)}")
    paper_value = getattr(EECLConfig(), knob)
    base = base_config(profile).replace(method="eecl")
    short = base.replace(total_steps=budget(profile))
    return [(base if v == paper_value else short).replace(seed=s, **{knob: v}) for v in (values or GRIDS[knob]) for s in _seeds(profile, seeds)]


def budget(profile: str) -> int:
    """Steps of the ablation runs of ``profile`` (their curves, and the references', end here)."""
    p = _profile(profile)
    return p.ablation_steps or p.total_steps


def variants(profile: str, seeds: tuple[int, ...] | list[int] | None = None) -> list[RunConfig]:
    """The quick profile's chapter 4 (the study's is ``study_variants``): the paper's way of adding
    the bonus against the authors' code's, and TD3."""
    base = base_config(profile)
    return [base.replace(method=m, seed=s) for m in ("td3", "eecl", "eecl-authors-code") for s in _seeds(profile, seeds)]


#: The groups whose runs are the headline (the pilot's prefixes, amendment 1's primary seeds and
#: the controls); the ``ablation`` and amendment 2's ``extension`` groups are analysed apart.
HEADLINE_GROUPS = ("pilot", "primary", "headline")

#: Each group as a page names it for a reader: the ``headline`` group holds only the controls, since
#: the pilot and ``primary`` groups hold the headline's TD3 and TD3+EECL runs.
GROUP_NAMES = {"pilot": "pilot (TD3, TD3+EECL)", "primary": "primary (TD3, TD3+EECL, other seeds)", "headline": "controls",
               "ablation": "ablations", "extension": "extension (amendment 2)"}


def study_runs(profile: str = "study") -> list[tuple[str, RunConfig]]:
    """The study's runs as ``(group, config)``, in the order the sweep trains them.

    1. ``pilot``: td3 and eecl, seeds 0-1, defined as ``PILOT_STEPS`` runs (the sweep brings them
       to the milestone first); their prefixes are the headline's seeds 0-1.
    2. ``headline``: td3, eecl, decay-only and EECL on standardised states at the selective
       radius, seeds 0-4 at the profile's budget; eecl-authors-code seeds 0-2.
    3. ``ablation``: 3 seeds at ``ablation_steps``: epsilon on raw states; r_max and gamma_e at the
       selective radius on standardised states (middle values: the headline's runs, by prefix).
    Within each group runs go seed by seed across methods, so a sweep cut short still gives
    paired results. A longer run's first N steps are the shorter run (training never depends on
    the budget), so each run is defined once, at the longest budget it serves.
    """
    p = _profile(profile)
    base = base_config(profile)
    pilot_steps = pilot_budget(profile)
    eps_std = SELECTIVE_EPS_STD
    std = base.replace(method="eecl", standardize=True, threshold=eps_std)
    short = budget(profile)
    runs: list[tuple[str, RunConfig]] = []
    for s in p.seeds[:2]:
        runs += [("pilot", base.replace(method=m, seed=s, total_steps=pilot_steps)) for m in ("td3", "eecl")]
    for s in p.seeds:
        if s not in p.seeds[:2]:
            runs += [("headline", base.replace(method=m, seed=s)) for m in ("td3", "eecl")]
        runs += [("headline", base.replace(method="decay-only", seed=s)), ("headline", std.replace(seed=s))]
        if s in p.seeds[:3]:
            runs.append(("headline", base.replace(method="eecl-authors-code", seed=s)))
    for s in p.seeds[:3]:
        runs += [("ablation", base.replace(method="eecl", seed=s, threshold=e, total_steps=short)) for e in RAW_EPS_GRID if e != 0.1]
        runs += [("ablation", std.replace(seed=s, max_exploration_reward=r, total_steps=short)) for r in RMAX_GRID if r != 0.75]
        runs += [("ablation", std.replace(seed=s, reward_decay=g, total_steps=short)) for g in DECAY_GRID if g != 0.997]
    return runs


#: The study's ablation grids (book/05_plan.md): epsilon on raw states of the authors' observation set
#: (the paper's 0.1, then the radii where 50% and 10% of random-action states are novel); r_max and
#: gamma_e at the selective radius on standardised states. The paper's value of each is its reference.
STUDY_GRIDS: dict[str, tuple[float, ...]] = {"threshold": RAW_EPS_GRID, "max_exploration_reward": RMAX_GRID, "reward_decay": DECAY_GRID}


def defined_runs(profile: str, store: str | os.PathLike[str]) -> list[tuple[str, RunConfig]]:
    """Every run the study defines or may define, as ``(group, config)``, one per run id: the runs
    as the gates in ``store`` define them now first (``current_study_runs``), then the definitions
    the gates did not choose (amendment 1's ``long_study_runs``, then ``study_runs``), which the
    pages fall back on for a run the current plan lacks (a run a gate has not released yet).

    The pages that show part of the study look their runs up here, so they agree with the sweep
    before, during and after each gate decides. Decide it once per page and pass it on: each
    call reads the pilot's evaluations for the gates."""
    first: dict[str, tuple[str, RunConfig]] = {}
    for group, c in current_study_runs(profile, store) + long_study_runs(profile) + study_runs(profile):
        first.setdefault(c.run_id(), (group, c))
    return list(first.values())


def study_ablation(knob: str, profile: str, store: str | os.PathLike[str],
                   defined: Sequence[tuple[str, RunConfig]] | None = None) -> tuple[list[RunConfig], list[RunConfig]]:
    """One ablation of the study as the plan defines it now: the TD3+EECL runs with ``knob`` over
    ``STUDY_GRIDS[knob]`` and the TD3 runs of the same seeds (the first three), each seed by value.

    At the paper's value the run is the headline's (its first ``ablation_steps`` steps are the
    ablation's run; ``budget`` is where to cut it), elsewhere the ablation group's own run.
    ``defined``: ``defined_runs(profile, store)``, if the caller has it already.
    """
    if knob not in STUDY_GRIDS:
        raise ValueError(f"unknown EECL knob {knob!r}: choose one of {', '.join(STUDY_GRIDS)}")
    base = base_config(profile)
    centre = base.replace(method="eecl") if knob == "threshold" else base.replace(method="eecl", standardize=True, threshold=SELECTIVE_EPS_STD)
    runs = [c for _, c in (defined if defined is not None else defined_runs(profile, store))]

    def budgetless(c: RunConfig) -> dict[str, Any]:
        return {k: v for k, v in c.identity().items() if k != "total_steps"}

    def run(target: RunConfig) -> RunConfig:
        return next(c for c in runs if budgetless(c) == budgetless(target))

    seeds = _profile(profile).seeds[:3]
    eecl = [run(centre.replace(seed=s, **{knob: v})) for v in STUDY_GRIDS[knob] for s in seeds]
    return eecl, [run(base.replace(method="td3", seed=s)) for s in seeds]


def study_variants(profile: str, store: str | os.PathLike[str], defined: Sequence[tuple[str, RunConfig]] | None = None) -> list[RunConfig]:
    """Chapter 4 on the study: the authors' code's variant (seeds 0-2) beside the paper's TD3+EECL
    and TD3 on the same seeds, the headline's runs as the plan defines them now (the ones its gates
    have not released yet as amendment 1 defines them). ``defined``: as in ``study_ablation``."""
    seeds = _profile(profile).seeds[:3]
    wanted = {(m, s) for m in ("td3", "eecl", "eecl-authors-code") for s in seeds}
    found: dict[tuple[str, int], RunConfig] = {}
    for g, c in defined if defined is not None else defined_runs(profile, store):
        if g in HEADLINE_GROUPS and (c.method, c.seed) in wanted and not c.eecl.standardize:
            found.setdefault((c.method, c.seed), c)
    return [found[k] for k in sorted(found, key=lambda k: (k[1], ("td3", "eecl", "eecl-authors-code").index(k[0])))]


def pilot_budget(profile: str = "study") -> int:
    """Steps of the pilot's runs (``PILOT_STEPS`` on ``study``; twice the budget on the smoke
    profiles, so the smoke sweep crosses a milestone): after the plan's amendment 1, the
    headline's budget too."""
    return PILOT_STEPS if profile == "study" else 2 * _profile(profile).total_steps


def pilot_runs(profile: str = "study") -> list[RunConfig]:
    """The pilot's runs (``study_runs``' first group): td3 and eecl, seeds 0-1."""
    return [c for g, c in study_runs(profile) if g == "pilot"]


def long_study_runs(profile: str = "study", second_gate_passed: bool = True, added_seeds: tuple[int, ...] = ()) -> list[tuple[str, RunConfig]]:
    """The study as the plan's amendments redefine it after the gate failed at the milestone
    (book/05_plan.md): the headline at the pilot's budget (amendment 1), so the pilot's runs are its
    seeds 0-1, and the seeds the seed rule adds there (amendment 2).

    1. ``pilot``: as in ``study_runs``.
    2. ``primary``: td3 and eecl, the other seeds, seed by seed, at the pilot's budget (trained
       whatever the second gate says).
    3. Only if ``second_gate_passed``: ``headline``, the rest of it at the pilot's budget
       (decay-only and standardised EECL seeds 0-4, eecl-authors-code seeds 0-2), then the
       ``ablation`` group of ``study_runs`` unchanged; then ``extension`` (amendment 2): td3 and
       eecl at the pilot's budget for ``added_seeds``, seed by seed (``seed_count`` decides them).
    Runs the two definitions share keep their ids: the pilot and the ablations are the same configs.
    """
    first = study_runs(profile)
    pilot = [(g, c) for g, c in first if g == "pilot"]
    full = pilot_budget(profile)
    long = lambda group, c: (group, c.replace(total_steps=full))  # noqa: E731
    primary = lambda c: c.method == "td3" or (c.method == "eecl" and not c.eecl.standardize)  # noqa: E731
    runs = pilot + [long("primary", c) for g, c in first if g == "headline" and primary(c)]
    if second_gate_passed:
        runs += [long("headline", c) for g, c in first if g == "headline" and not primary(c)]
        runs += [(g, c) for g, c in first if g == "ablation"]
        base = base_config(profile).replace(total_steps=full)
        runs += [("extension", base.replace(method=m, seed=s)) for s in added_seeds for m in ("td3", "eecl")]
    return runs


def current_study_runs(profile: str, store: str | os.PathLike[str]) -> list[tuple[str, RunConfig]]:
    """The study's runs as the plan defines them now, given the gates the store's logs decide:
    ``study_runs`` unless the gate failed at the milestone, else ``long_study_runs`` (with every
    run the second gate could release while it is undecided, and the seeds amendment 2 adds once
    ``seed_count`` has decided them)."""
    if learning_gate(profile, store).verdict != "failed":
        return study_runs(profile)
    released = learning_gate(profile, store, pilot_budget(profile)).verdict != "failed"
    return long_study_runs(profile, released, seed_count(profile, store).added if released else ())


def headline_budget(profile: str, store: str | os.PathLike[str]) -> int:
    """The headline's budget as the plan defines it now: the profile's, or the pilot's once the
    learning gate has failed at the milestone (amendment 1)."""
    return pilot_budget(profile) if learning_gate(profile, store).verdict == "failed" else _profile(profile).total_steps


def primary_runs(profile: str, store: str | os.PathLike[str]) -> list[RunConfig]:
    """The primary comparison's runs as the plan defines them now: TD3 and the paper's TD3+EECL
    (raw states, the paper's ε), every headline seed, compared at ``headline_budget``. Amendment 2's added
    seeds are not among them: the plan analyses them apart, once all have finished."""
    return [c for g, c in current_study_runs(profile, store)
            if g in HEADLINE_GROUPS and c.method in ("td3", "eecl") and not c.eecl.standardize]  # fmt: skip


#: The plan's learning gate (book/05_plan.md): both TD3 pilot seeds score at least this much.
GATE_RETURN = 100.0


@dataclass(frozen=True)
class Gate:
    """The learning gate at ``step``: "passed", "failed" or "undecided", from TD3's pilot seeds'
    mean evaluation returns there (None: that seed has not reached the step)."""

    step: int
    verdict: str
    returns: dict[int, float | None]

    def sentence(self) -> str:
        if self.verdict == "undecided":
            scores = ", ".join(f"seed {s}: " + (f"{v:.1f}" if v is not None else "not there yet") for s, v in self.returns.items())
            return f"**Learning gate at {self.step:,} steps: not yet decidable** ({scores}; the gate asks for at least {GATE_RETURN:g} on every TD3 pilot seed)."
        each = [f"seed {s} " + (f"scores {v:.1f}" if v is not None else "is not there yet") for s, v in self.returns.items()]
        said = " and ".join([", ".join(each[:-1]), each[-1]]) if len(each) > 1 else "".join(each)
        return f"**Learning gate at {self.step:,} steps: {'passed' if self.verdict == 'passed' else 'not passed'}.** TD3's pilot {said} (the gate asks for at least {GATE_RETURN:g} on every seed)."


def learning_gate(profile: str, store: str | os.PathLike[str], step: int | None = None) -> Gate:
    """The plan's gate at ``step`` (default: the profile's milestone). One seed below the bar
    decides a failure; a pass needs every TD3 pilot seed there."""
    step = step or _profile(profile).milestone
    returns = _returns_at([c for c in pilot_runs(profile) if c.method == "td3"], store, step)
    if any(v is not None and v < GATE_RETURN for v in returns.values()):
        verdict = "failed"
    elif all(v is not None for v in returns.values()):
        verdict = "passed"
    else:
        verdict = "undecided"
    return Gate(step, verdict, returns)


def _returns_at(configs: list[RunConfig], store: str | os.PathLike[str], step: int) -> dict[int, float | None]:
    """Each run's mean evaluation return at ``step``, by seed (None: its logs do not reach it)."""
    started = [c for c in configs if progress(c, store) > 0]
    evals = load_evals(started, store, partial=True) if started else None
    returns: dict[int, float | None] = {}
    for c in configs:
        row = evals[(evals["seed"] == c.seed) & (evals["step"] == step)] if evals is not None and len(evals) else []
        returns[c.seed] = float(row["return_mean"].iloc[0]) if len(row) else None
    return returns


#: Amendment 2 (book/05_plan.md): when the plan's seed rule asks for more seeds than the profile's,
#: the primary comparison grows to at most this many times as many seed pairs, after every other run.
EXTENSION_FACTOR = 2


@dataclass(frozen=True)
class SeedCount:
    """The plan's seed rule at the headline's budget (the pilot's, after amendment 1), from TD3's
    seeds there: ``needed`` seeds per method (None until every seed has reached ``step``, or if
    TD3's IQM is not positive, so a 20% effect means nothing), and the seeds amendment 2 adds."""

    step: int
    returns: dict[int, float | None]
    needed: int | None
    added: tuple[int, ...]
    sd: float | None = None
    """TD3's seed-to-seed standard deviation there (ddof 1; None until ``needed`` is known)."""
    centre: float | None = None
    """TD3's IQM there, the base of the 20% effect (None until ``needed`` is known)."""

    def __post_init__(self) -> None:
        if self.needed is not None and (self.sd is None or self.centre is None):
            raise ValueError(f"SeedCount: a decided count ({self.needed} seeds) needs the sd and centre it came from")

    def sentence(self) -> str:
        if self.needed is None:
            missing = [s for s, v in self.returns.items() if v is None]
            why = f"TD3 seed{'s' if len(missing) > 1 else ''} {', '.join(map(str, missing))} not there yet" if missing else "TD3's IQM there is not positive"
            return f"**Seed count at {self.step:,} steps: not computable yet** ({why})."
        text = (f"**Seed count at {self.step:,} steps:** TD3's {len(self.returns)} seeds have a standard deviation of "
                f"{self.sd:.1f} around an IQM of {self.centre:.1f}, so detecting a 20% effect at α = 0.05 "
                f"with power 0.8 needs {self.needed} seeds per method.")
        if self.added:
            pairs = len(self.returns) + len(self.added)
            text += (f" Amendment 2 adds {seed_list(self.added)} of TD3 and TD3+EECL ({pairs} pairs in all, at most "
                     f"{EXTENSION_FACTOR}× the plan's), after every other run of the plan has finished or failed.")
            if pairs < self.needed:
                planned = len(self.returns)  # the same formula at the plan's pairs, so the two numbers compare
                at_planned = (f" (and {planned} pairs about {min_detectable_effect(self.sd, self.sd, planned, planned):.1f})"
                              if planned else "")
                text += (f" That is fewer than the rule asks for: with TD3's spread for both methods, {pairs} pairs detect a "
                         f"difference of about {min_detectable_effect(self.sd, self.sd, pairs, pairs):.1f}{at_planned}, not "
                         f"{0.2 * self.centre:.1f}. The primary comparison's smallest detectable difference uses both methods' "
                         "spreads instead.")
        else:
            text += " The plan's seeds suffice; amendment 2 adds none."
        return text


def seed_list(seeds: tuple[int, ...] | list[int]) -> str:
    """``seed 5``, ``seeds 5-9`` (consecutive) or ``seeds 5, 7``."""
    seeds = sorted(seeds)
    if len(seeds) == 1:
        return f"seed {seeds[0]}"
    if seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"seeds {seeds[0]}-{seeds[-1]}"
    return "seeds " + ", ".join(map(str, seeds))


def seed_count(profile: str, store: str | os.PathLike[str]) -> SeedCount:
    """The plan's seed rule (book/05_plan.md, amendment 2) on TD3's primary seeds at the pilot's budget:
    n = max(5, ceil(2 (z_0.975 + z_0.8)^2 sd^2 / (0.2 IQM)^2)) per method (sd with ddof 1), and
    the seeds it adds after the profile's, up to ``EXTENSION_FACTOR`` times their number of pairs."""
    p, step = _profile(profile), pilot_budget(profile)
    returns = _returns_at([c for g, c in long_study_runs(profile, False) if c.method == "td3"], store, step)
    scores = [v for v in returns.values() if v is not None]
    if len(scores) < len(returns) or iqm(scores) <= 0:
        return SeedCount(step, returns, None, ())
    sd, centre = float(np.std(scores, ddof=1)), iqm(scores)
    needed = seeds_needed(sd, 0.2 * centre)
    more = min(needed, EXTENSION_FACTOR * len(p.seeds)) - len(p.seeds)
    return SeedCount(step, returns, needed, tuple(range(max(p.seeds) + 1, max(p.seeds) + 1 + max(0, more))), sd, centre)


#: The groups of amendment 1's runs in the order ``study_sweep`` trains them (book/05_plan.md). By
#: amendment 3 the ablations come before the rest of the headline: a 100k-step ablation run
#: (about an hour here) can finish within the sitting it starts in, a 500k-step run only if its
#: checkpoint survives to the next one (checkpoints stay on the machine that wrote them). Order
#: only: no run changes.
TRAINING_ORDER = ("primary", "ablation", "headline")


def study_sweep(profile: str, store: str | os.PathLike[str], **kwargs: Any) -> int:
    """The study in the plan's order, with its learning gate between the stages.

    1. The pilot to the milestone.
    2. The gate there. If it passes: every other run to the milestone, then everything to its
       budget (the pilot to 500k last). If it fails, nothing is spent on the headline: the pilot
       continues to its full budget and the gate is taken again there.
       The pilot's runs move on together, ``PILOT_STRIDE`` steps at a time, so a sweep cut short
       still leaves them paired.
    3. After the gate at the pilot's budget, the runs of the plan's amendment 1
       (``long_study_runs``), group after group: the primary pair's other seeds to the pilot's
       budget whatever the gate says, then, only if it passed, the ablations and the rest of the
       headline (``TRAINING_ORDER``, amendment 3). Each group goes seed by seed (its list order),
       without a milestone.
    4. Once those have finished (or failed), the plan's seed rule on TD3's seeds there
       (``seed_count``), and the seeds it adds (amendment 2), if the second gate passed.
    """
    from eecl_lite.sweep import is_paused, sweep

    pilot = pilot_runs(profile)
    milestone = _profile(profile).milestone
    code = sweep(pilot, store, until=milestone, **kwargs)
    later = {**kwargs, "retry_failed": False, "clear_pause": False}  # once, in the first call
    if code or is_paused(store):  # orphaned runs stop the study here, as they stop a sweep
        return code
    if not _keep_milestone_policies(pilot, store, milestone, kwargs.get("checkpoint_root")):
        return 1
    gate = learning_gate(profile, store, milestone)
    print(gate.sentence().replace("**", ""), flush=True)
    if gate.verdict == "passed":
        return sweep(all_runs(profile), store, milestone=milestone, **later)
    if gate.verdict == "undecided":
        print("the gate cannot be taken (a pilot run failed or its logs are missing): nothing else is trained", flush=True)
        return 0
    full = pilot_budget(profile)
    for step in [*range(milestone + PILOT_STRIDE, full, PILOT_STRIDE), full]:  # seeds move together, so a cut stays paired
        code = sweep(pilot, store, until=step, **later)
        if code or is_paused(store):
            return code
    again = learning_gate(profile, store, full)
    print(again.sentence().replace("**", ""), flush=True)
    if again.verdict == "undecided":
        print("the second gate cannot be taken (a pilot run failed or its logs are missing): nothing else is trained", flush=True)
        return 0
    defined = long_study_runs(profile, again.verdict == "passed")
    stages = [[c for g, c in defined if g == group] for group in TRAINING_ORDER]
    print(f"plan amendment 1 (book/05_plan.md): {sum(map(len, stages))} more runs, the headline at {full:,} steps"
          + ("" if again.verdict == "passed" else " (the primary comparison only: the gate failed again)"), flush=True)  # fmt: skip
    worst = 0
    for stage in [s for s in stages if s]:  # in the plan's order, each group seed by seed
        # these runs are new to this call's --retry-failed, which the pilot's calls kept to themselves
        worst = max(worst, sweep(stage, store, **{**later, "retry_failed": kwargs.get("retry_failed", False)}))
        if worst or is_paused(store):  # orphaned runs in this group: the next one waits, as the plan's order asks
            return worst
    if again.verdict != "passed":
        return worst
    count = seed_count(profile, store)
    print(count.sentence().replace("**", ""), flush=True)
    extension = [c for g, c in long_study_runs(profile, True, count.added) if g == "extension"]
    return sweep(extension, store, **{**later, "retry_failed": kwargs.get("retry_failed", False)}) if extension else 0


def _next_pilot_step(profile: str, store: str | os.PathLike[str]) -> int:
    """After a failed gate: the step the pilot's runs are being brought to together."""
    lowest, full = min(progress(c, store) for c in pilot_runs(profile)), pilot_budget(profile)
    return min(full, (lowest // PILOT_STRIDE + 1) * PILOT_STRIDE)


def _keep_milestone_policies(runs: list[RunConfig], store: str | os.PathLike[str], step: int, checkpoint_root: Any) -> bool:
    """Save each run's policy at the milestone (``policy-<step>.npz``) before training moves on
    and the checkpoint there is dropped: the headline's final policies, for the videos. False
    (and why) if one cannot be saved: training on would lose it for good."""
    from eecl_lite.store import run_dir
    from eecl_lite.video import policy_file, save_checkpoint_policy

    for c in runs:
        if Path(run_dir(c, store), policy_file(step)).exists() or progress(c, store) < step:
            continue
        try:
            print(f"{c.run_id()}: policy at step {step:,} saved to {save_checkpoint_policy(run_dir(c, store), step, checkpoint_root).name}", flush=True)
        except FileNotFoundError as err:
            print(f"{c.run_id()}: {err}; the sweep stops here so that the policy is not lost", flush=True)
            return False
    return True


def all_runs(profile: str) -> list[RunConfig]:
    """Every run of ``profile`` (what ``make sweep`` trains), without duplicates, headline
    comparison first (if a sweep is cut short, what it finished is the most useful part)."""
    if is_study(profile):
        return list({c.run_id(): c for _, c in study_runs(profile)}.values())
    runs = comparison(profile) + variants(profile) + [c for k in GRIDS for c in ablation(k, profile)]
    return list({c.run_id(): c for c in runs}.values())


# -- the exploratory comparison (not a test of the paper) ------------------------------------------
#: RND and TD3 with twice the paper's exploration noise, beside TD3 and TD3+EECL, on the study's
#: Lift: seeds 0-2 to this step. TD3's and TD3+EECL's curves are the first steps of the study's
#: own runs (a run's first steps do not depend on its budget), so only the two new arms train.
EXPLORATION_STEPS = 100_000
#: TD3's other way to explore more: the exploration noise's std, twice the paper's 0.1.
EXPLORATION_NOISE = 0.2


def exploration_runs(profile: str = "study") -> list[RunConfig]:
    """The new runs of the exploratory comparison: TD3+RND (its options fixed in
    ``eecl_lite/methods/rnd.py``) and TD3 with exploration noise ``EXPLORATION_NOISE``, each on the
    study's first three seeds, to ``EXPLORATION_STEPS`` (the profile's budget, if smaller)."""
    p = _profile(profile)
    base = p.config.replace(total_steps=min(EXPLORATION_STEPS, p.total_steps))
    arms = [base.replace(method="rnd"), base.replace(method="td3", expl_noise=EXPLORATION_NOISE)]
    return [arm.replace(seed=s) for arm in arms for s in p.seeds[:3]]


#: Where the exploratory runs live: their own store beside the study's, so no study page ever
#: reads them; at smoke size, the smoke store (CI trains them there).
EXPLORATION_STORES: dict[str, Path] = {"study": ROOT / "data" / "exploration", "study-smoke": STORES["study-smoke"]}


def exploration_arms(profile: str = "study", store: str | os.PathLike[str] | None = None) -> dict[str, list[RunConfig]]:
    """The exploratory comparison's four arms, seeds 0-2 each, by kind: TD3 and TD3+EECL (the
    study's primary runs, in ``STORES[profile]``; their first ``EXPLORATION_STEPS`` are the
    comparison's), TD3+RND and TD3 with exploration noise ``EXPLORATION_NOISE`` (``exploration_runs``,
    in ``EXPLORATION_STORES[profile]``)."""
    seeds = _profile(profile).seeds[:3]
    study = [c for c in primary_runs(profile, store or STORES[profile]) if c.seed in seeds]
    new = exploration_runs(profile)
    return {"td3": [c for c in study if c.method == "td3"], "eecl": [c for c in study if c.method == "eecl"],
            "rnd": [c for c in new if c.method == "rnd"], "td3-noise": [c for c in new if c.method == "td3"]}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.experiments", description="Train every run the book needs (resumable).")
    parser.add_argument("profile", choices=list(PROFILES))
    parser.add_argument("--workers", type=int, default=2, help="training processes at once (default 2)")
    parser.add_argument("--store", type=Path, default=None, help="run store (default: the profile's; with --exploration, EXPLORATION_STORES)")
    parser.add_argument("--checkpoint-dir", type=Path, default=None, help="checkpoint directory (default: $EECL_LITE_CHECKPOINTS or ~/.cache/eecl_lite/checkpoints)")
    parser.add_argument("--milestone", type=int, default=None, help="bring every run to this step before any goes further (default: the profile's)")
    parser.add_argument("--list", action="store_true", help="print the runs and whether they are done, train nothing")
    parser.add_argument("--status", action="store_true", help="runs done / in progress (step, steps/s, time left) / paused / orphaned (logs, no checkpoint here) / failed / not started")
    parser.add_argument("--pause", action="store_true", help="ask every run of the store to stop at its next checkpoint (at an episode end); the sweep then exits")
    parser.add_argument("--retry-failed", action="store_true", help="train failed runs again")
    parser.add_argument("--restart", action="store_true",
                        help="train from step 0 every unfinished run whose logs have no checkpoint here (a new machine, a cleared cache); "
                             "its old logs move to <run>/before-restart/. Without it the sweep names such runs and trains nothing")  # fmt: skip
    parser.add_argument("--exploration", action="store_true", help="the exploratory comparison's runs instead (TD3+RND, TD3 with exploration noise 0.2; see exploration_runs)")
    parser.add_argument("--executor", choices=("local", "ray"), default="local", help="local processes (default) or Ray tasks")
    parser.add_argument("--address", default=None, help="Ray: the cluster to join (default: $RAY_ADDRESS, else a local Ray instance)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    from eecl_lite.sweep import pause, print_status, sweep

    store = args.store or (EXPLORATION_STORES.get(args.profile, STORES[args.profile]) if args.exploration else STORES[args.profile])
    if args.pause:  # at once: it reads no logs
        return pause(store, args.checkpoint_dir)
    runs = all_runs(args.profile)
    if args.exploration:
        runs = exploration_runs(args.profile)
    elif is_study(args.profile):  # the runs the plan defines now, given the gates the store decides
        runs = list({c.run_id(): c for _, c in current_study_runs(args.profile, store)}.values())
    milestone = args.milestone if args.milestone is not None else _profile(args.profile).milestone
    if args.status or args.list:
        gate = learning_gate(args.profile, store) if is_study(args.profile) and not args.exploration else None
        if gate is not None and gate.verdict == "failed" and args.milestone is None:
            milestone = _next_pilot_step(args.profile, store)  # the stride the sweep is training towards
        print_status(runs, store, args.checkpoint_dir, milestone)
        if gate is not None:
            print(gate.sentence().replace("**", ""))
            if gate.verdict == "failed":  # amendment 1's second gate, at the pilot's budget
                second = learning_gate(args.profile, store, pilot_budget(args.profile))
                print(second.sentence().replace("**", ""))
                if second.verdict == "passed":  # amendment 2's seed rule
                    print(seed_count(args.profile, store).sentence().replace("**", ""))
        return 0
    options = {"workers": args.workers, "checkpoint_root": args.checkpoint_dir, "retry_failed": args.retry_failed,
               "executor": args.executor, "address": args.address, "restart": args.restart}  # fmt: skip
    if is_study(args.profile) and args.milestone is None and not args.exploration:
        return study_sweep(args.profile, store, **options)
    return sweep(runs, store, milestone=milestone, **options)


if __name__ == "__main__":
    sys.exit(main())
