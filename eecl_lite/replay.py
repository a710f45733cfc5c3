"""A committed run's prefix trained again, with the mechanism logs it did not keep.

Runs are deterministic on the CPU type that trained them, and training never depends on the
budget, so a run's first N steps trained again are the committed run's first N steps; the
replay adds ``mechanism_at`` (``eecl_lite.mechanism``), which changes no number. The replay is a
run of its own (its budget differs, so its id does), in ``data/replays``; ``replay.json`` beside it
says whether its ``evals.csv`` matches the committed one row for row up to its budget. Where it
does not (another CPU type, another package version), the replay is a new sample of that seed,
and says so.

``python -m eecl_lite.replay --mechanism`` replays the runs the study's mechanism figure needs
(TD3, TD3+EECL and decay-only, seeds 0-2, to 100,000 steps, logged at ``MECHANISM_STEPS``);
``python -m eecl_lite.replay data/runs/<run> --until 100000`` replays any one.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from eecl_lite import run_folder as rf
from eecl_lite.config import ConfigError, RunConfig
from eecl_lite.store import ensure, is_done

__all__ = ["STORE", "MECHANISM_STEPS", "MECHANISM_RUNS", "replay_config", "prefix_matches", "replay", "mechanism_logs", "main"]

ROOT = Path(__file__).resolve().parent.parent
STORE = ROOT / "data" / "replays"
#: The study's runs evaluate every 10,000 steps to 100,000, so its mechanism steps are evaluation
#: steps there (the paper's-setting runs, which evaluate every 5,000, log at 25,000 instead of 20,000).
MECHANISM_STEPS = (10_000, 20_000, 50_000, 100_000)
#: The study's runs the mechanism figure replays: TD3, TD3+EECL and decay-only, seeds 0-2 at 500,000 steps.
MECHANISM_RUNS = ("Lift-td3-s0-8a89e4d881", "Lift-eecl-s0-769db9b5e9", "Lift-decay-only-s0-af284ba625",
                  "Lift-td3-s1-a98a2fe4ef", "Lift-eecl-s1-54f362b642", "Lift-decay-only-s1-645deda8cb",
                  "Lift-td3-s2-7ccff81c80", "Lift-eecl-s2-e70438b559", "Lift-decay-only-s2-e6a43ade39")  # fmt: skip


def replay_config(run_dir: str | Path, until: int, mechanism_at: Sequence[int] = MECHANISM_STEPS) -> RunConfig:
    """The committed run's config with budget ``until`` and the mechanism logs at ``mechanism_at``.

    :raises ConfigError: ``until`` exceeds the run's budget or is not one of its evaluation steps,
        or a mechanism step is not an evaluation step.
    """
    config = RunConfig.from_dict(json.loads((Path(run_dir) / rf.CONFIG).read_text())["config"])
    if not 0 < until <= config.total_steps:
        raise ConfigError(f"until: a replay of {Path(run_dir).name} ends within its budget of {config.total_steps:,} steps, not at {until:,}")
    if not (config.evaluates_at(until) or until == config.total_steps):
        # the replay evaluates at its own last step; the log has no row there to compare it with
        raise ConfigError(f"until: a replay of {Path(run_dir).name} ends at one of its evaluation steps (every {config.eval_every:,}"
                          f"{f', and every {config.early_eval_every:,} to {config.early_eval_until:,}' if config.early_eval_every else ''}), not at {until:,}")  # fmt: skip
    return config.replace(total_steps=until, mechanism_at=tuple(s for s in mechanism_at if s <= until))


def prefix_matches(replayed: Path, committed: Path, until: int) -> bool:
    """Whether the replay's evaluations equal the committed run's, row for row, up to ``until``."""
    def rows(folder: Path) -> list[str]:
        lines = (folder / rf.EVALS).read_text().splitlines()
        return [lines[0]] + [line for line in lines[1:] if int(line.split(",")[0]) <= until]

    return rows(replayed) == rows(committed)


def replay(run_dir: str | Path, until: int, store: str | Path = STORE, mechanism_at: Sequence[int] = MECHANISM_STEPS) -> dict:
    """Train the replay (resumable, like any run), then record whether it matches the log; a
    replay stopped before ``until`` (a pause) records nothing and says so (``prefix_matches`` None)."""
    run_dir = Path(run_dir)
    config = replay_config(run_dir, until, mechanism_at)
    folder = ensure([config], store)[0]
    if not is_done(config, store):  # paused: its evaluations so far are no verdict on the prefix
        return {"of": run_dir.name, "until": until, "prefix_matches": None, "note": "stopped before its budget (paused); it resumes"}
    matches = prefix_matches(folder, run_dir, until)
    record = {"of": run_dir.name, "until": until, "prefix_matches": matches,
              "note": "the committed run's prefix, reproduced row for row" if matches else
                      "its evaluations differ from the committed run's: a new sample of the seed (another CPU type or package version)"}  # fmt: skip
    rf.write_json(folder / rf.REPLAY, record)
    return record


def mechanism_logs(store: str | Path = STORE, runs: Sequence[str] = MECHANISM_RUNS,
                   source: str | Path = ROOT / "data" / "runs", until: int = 100_000) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """What the replays to ``until`` of ``runs`` (committed run ids in ``source``) have logged so far:
    their ``q_probe.csv`` and ``dead_units.csv`` rows with ``method`` and ``seed`` added, and one
    row per replay (``method``, ``seed``, ``of``, ``logged to``: its last evaluation, and ``prefix``:
    "matches the committed run", "a new sample", "matches so far" while it trains, or "not started")."""
    from eecl_lite.store import progress

    q, dead, state = [], [], []
    for run in runs:
        config = replay_config(Path(source) / run, until)
        folder = Path(store) / config.run_id()
        record = json.loads((folder / rf.REPLAY).read_text()) if (folder / rf.REPLAY).exists() else None
        logged = progress(config, store)
        if record is not None:
            prefix = "matches the committed run" if record["prefix_matches"] else "a new sample"
        elif logged:  # still training: its evaluations so far against the committed ones
            prefix = "matches so far" if prefix_matches(folder, Path(source) / run, logged) else "a new sample"
        else:
            prefix = "not started"
        state.append({"method": config.method, "seed": config.seed, "of": run, "logged to": logged, "prefix": prefix})
        for name, rows in ((rf.Q_PROBE, q), (rf.DEAD_UNITS, dead)):
            if (folder / name).exists():
                rows.append(pd.read_csv(folder / name).assign(method=config.method, seed=config.seed))
    return (pd.concat(q, ignore_index=True) if q else pd.DataFrame(), pd.concat(dead, ignore_index=True) if dead else pd.DataFrame(),
            pd.DataFrame(state))  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.replay", description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path, help="committed run folders (e.g. data/runs/Lift-td3-s0-8a89e4d881)")
    parser.add_argument("--mechanism", action="store_true", help="the study's mechanism runs (MECHANISM_RUNS) to 100,000 steps")
    parser.add_argument("--until", type=int, default=100_000, help="the replay's budget (default 100000)")
    parser.add_argument("--store", type=Path, default=STORE, help="where replays go (default data/replays)")
    args = parser.parse_args(argv)
    runs = list(args.runs) + ([ROOT / "data" / "runs" / r for r in MECHANISM_RUNS] if args.mechanism else [])
    if not runs:
        parser.error("name committed run folders, or --mechanism")
    for run in runs:
        if not (run / rf.CONFIG).is_file():
            parser.error(f"{run} is not a run folder (no {rf.CONFIG})")
    for run in runs:
        r = replay(run, args.until, args.store)
        print(f"{run.name} to {args.until:,}: {r['note']}", flush=True)
        if r["prefix_matches"] is None:
            break  # paused: the rest wait for the next start
    return 0


if __name__ == "__main__":
    sys.exit(main())
