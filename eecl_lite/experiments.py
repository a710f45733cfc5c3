"""The book's experiments: profiles (how big) and the runs each chapter needs.

A profile fixes the budget of every run; the chapters fix what varies. Notebooks, ``make
reproduce`` and ``python -m eecl_lite.experiments PROFILE`` all build their run lists here, so
the runs a chapter reads are exactly the runs the sweep trained.

Profiles:

* ``smoke`` -- CI: every chapter in a minute or two (tiny Lift runs, 2 seeds); its store is
  ``data/smoke`` and is not committed.
* ``quick`` -- the published results of this version of the book: Panda Lift, horizon 200, 3
  seeds; 10,000 steps per run for the comparison and the variants (twice the paper's "5000 time
  steps"), 6,000 for the ablations; about two hours of training on two cores. Store
  ``data/runs`` (committed).
* ``full`` -- room for the paper-scale study: 5 seeds, 500,000 steps, horizon 500, 10 evaluation
  episodes. Not yet run.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path

from eecl_lite.config import EECLConfig, RunConfig

__all__ = ["Profile", "PROFILES", "GRIDS", "STORES", "base_config", "comparison", "ablation", "budget", "variants", "all_runs"]

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Profile:
    """The budget shared by every run of a profile."""

    seeds: tuple[int, ...]
    total_steps: int
    eval_every: int
    eval_episodes: int
    horizon: int
    start_steps: int = 1000
    ablation_steps: int | None = None
    """Budget of the ablation runs (None: ``total_steps``); see ``ablation``."""


PROFILES: dict[str, Profile] = {
    "smoke": Profile(seeds=(0, 1), total_steps=600, eval_every=300, eval_episodes=1, horizon=100, start_steps=200),
    "quick": Profile(seeds=(0, 1, 2), total_steps=10_000, eval_every=2000, eval_episodes=3, horizon=200, ablation_steps=6000),
    "full": Profile(seeds=(0, 1, 2, 3, 4), total_steps=500_000, eval_every=10_000, eval_episodes=10, horizon=500),
}

#: Where each profile's runs live, relative to the repository.
STORES: dict[str, Path] = {"smoke": ROOT / "data" / "smoke", "quick": ROOT / "data" / "runs", "full": ROOT / "data" / "runs"}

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
    p = _profile(profile)
    config = RunConfig(env="Lift", total_steps=p.total_steps, eval_every=p.eval_every, eval_episodes=p.eval_episodes, horizon=p.horizon)
    return config.replace(start_steps=p.start_steps)


def _seeds(profile: str, seeds: tuple[int, ...] | list[int] | None) -> tuple[int, ...]:
    return tuple(seeds) if seeds is not None else _profile(profile).seeds


def comparison(profile: str, seeds: tuple[int, ...] | list[int] | None = None) -> list[RunConfig]:
    """Chapter 4: TD3 against TD3+EECL (the paper's variant), every seed."""
    base = base_config(profile)
    return [base.replace(method=m, seed=s) for m in ("td3", "eecl") for s in _seeds(profile, seeds)]


def ablation(knob: str, profile: str, values: tuple[float, ...] | list[float] | None = None, seeds: tuple[int, ...] | list[int] | None = None) -> list[RunConfig]:
    """Chapters 5-7: TD3+EECL with one EECL knob varied over ``values``, every seed.

    The runs get the profile's ``ablation_steps``, except at the paper's value of the knob:
    there the chapter-4 run is reused. Training never depends on the budget (evaluations do not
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
    """Chapter 8: the paper's way of adding the bonus against the authors' code's, and TD3."""
    base = base_config(profile)
    return [base.replace(method=m, seed=s) for m in ("td3", "eecl", "eecl-authors-code") for s in _seeds(profile, seeds)]


def all_runs(profile: str) -> list[RunConfig]:
    """Every run the book needs at ``profile``, without duplicates, headline comparison first
    (if a sweep is cut short, what it finished is the most useful part)."""
    runs = comparison(profile) + variants(profile) + [c for k in GRIDS for c in ablation(k, profile)]
    return list({c.run_id(): c for c in runs}.values())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.experiments", description="Train every run the book needs (resumable).")
    parser.add_argument("profile", choices=list(PROFILES))
    parser.add_argument("--workers", type=int, default=2, help="training processes at once (default 2)")
    parser.add_argument("--store", type=Path, default=None, help="run store (default: the profile's)")
    parser.add_argument("--list", action="store_true", help="print the runs and whether they are done, train nothing")
    args = parser.parse_args(argv)
    from eecl_lite.store import ensure, is_done

    store = args.store or STORES[args.profile]
    runs = all_runs(args.profile)
    if args.list:
        for c in runs:
            print(("done   " if is_done(c, store) else "missing"), c.run_id(), dataclasses.asdict(c.eecl) if c.method != "td3" else "")
        return 0
    print(f"{sum(not is_done(c, store) for c in runs)} of {len(runs)} runs to train into {store}", flush=True)
    ensure(runs, store, workers=args.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
