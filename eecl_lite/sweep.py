"""Sweep operations for work that spans many sittings: run, bring to a milestone, pause, status.

``sweep`` trains every missing run of a list (``store.ensure``), first bringing each to the
milestone step if one is given, so a sweep cut short leaves every run comparable at that step.
``pause`` asks every run training into the store to stop at its next episode end with a
checkpoint (the pause file); the sweep then starts nothing new and exits. Running the sweep again
clears the pause and resumes every run from its checkpoint. ``print_status`` shows each run's state.

Checkpoints are machine-local (``checkpoints``), the logs are committed: on a new machine, or
after the cache was cleared, an unfinished run has logs that no checkpoint here continues (it is
*orphaned*). The sweep then trains nothing and names those runs, since training around them would
break the plan's order; ``restart=True`` trains them from step 0, their old logs kept in
``<run>/before-restart/`` (``before-restart-2/`` after a second restart). On the same CPU type and
package versions the numbers are recomputed bit for bit, so the old logs are a check
(``store.restarts``); elsewhere they may differ, as the golden run's hashes do. ``restart`` goes
to every training process of the sweep, so a run that another process was training during the
check, and that lost its checkpoint after it, restarts too.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path

from eecl_lite import checkpoints, portable
from eecl_lite import run_folder as rf
from eecl_lite.config import RunConfig
from eecl_lite.store import ensure, is_done, is_failed, is_locked, progress, run_dir

__all__ = ["sweep", "pause", "is_paused", "orphaned_at", "status", "print_status", "EXIT_ORPHANS"]

#: ``sweep``'s status when it trained nothing because some runs are orphaned (bad input, as for ``train``).
EXIT_ORPHANS = 2


def orphaned_at(config: RunConfig, store: str | os.PathLike[str], checkpoint_root: str | os.PathLike[str] | None = None) -> int:
    """The step an unfinished run's logs reach when no checkpoint here continues them; 0 for a run
    that is not orphaned: it has a checkpoint (or an old in-folder one that ``train`` adopts, or a
    portable one it rebuilds from), a
    process is training it, it finished or failed, or restarting it loses nothing
    (``run_folder.orphan_step``)."""
    folder = run_dir(config, store)
    if checkpoints.exists(checkpoints.checkpoint_dir(store, config.run_id(), checkpoint_root)) or (folder / rf.LEGACY_CHECKPOINT).exists() \
            or portable.exists(folder):  # a portable checkpoint rebuilds a full one
        return 0
    if is_locked(config, store) or is_done(config, store) or is_failed(config, store):  # done last: a finishing run drops its checkpoints first
        return 0
    return rf.orphan_step(folder, config.checkpoint_every)


def sweep(
    runs: Sequence[RunConfig],
    store: str | os.PathLike[str],
    workers: int = 2,
    milestone: int | None = None,
    checkpoint_root: str | os.PathLike[str] | None = None,
    retry_failed: bool = False,
    executor: str = "local",
    address: str | None = None,
    until: int | None = None,
    clear_pause: bool = True,
    restart: bool = False,
) -> int:
    """Train ``runs`` into ``store``: to ``milestone`` first, then to their budgets (or only to
    step ``until``, where a run stops with a checkpoint). Exit status 0, or ``EXIT_ORPHANS``
    when some runs are orphaned and ``restart`` is false (nothing is trained then).

    Starting a sweep ends a pause (``clear_pause``); a sweep made of several calls clears it only
    in its first, so a pause asked for between two calls is kept.

    ``executor`` is "local" (``store.ensure``: one process per run, ``workers`` at a time) or
    "ray" (``ray_executor.ensure_ray``: one Ray task per run, locally or on the cluster at ``address``).
    """
    pause_file = Path(store) / rf.PAUSE_FILE
    if clear_pause:
        pause_file.unlink(missing_ok=True)  # starting the sweep is how a pause ends
    elif pause_file.exists():
        return 0
    if retry_failed:
        for c in runs:
            if is_failed(c, store):  # trained again from step 0, its diverged logs kept aside
                (run_dir(c, store) / rf.FAILED).replace(run_dir(c, store) / rf.FAILED_BEFORE)
                checkpoints.discard(checkpoints.checkpoint_dir(store, c.run_id(), checkpoint_root))
                if rf.last_step(run_dir(c, store)):
                    rf.set_aside(run_dir(c, store))
    todo = [c for c in runs if not is_done(c, store) and (until is None or progress(c, store) < min(until, c.total_steps))]
    orphans = {c.run_id(): step for c in todo if (step := orphaned_at(c, store, checkpoint_root))}
    if orphans and not restart:
        print(f"{len(orphans)} run(s) have logs but no checkpoint in {checkpoints.checkpoint_root(checkpoint_root)} (a new machine or a cleared cache): "
              + ", ".join(f"{run_id} (to step {step:,})" for run_id, step in orphans.items())
              + ". Nothing was trained. Rerun with --restart to train them from step 0 (their logs move to before-restart/)", flush=True)  # fmt: skip
        return EXIT_ORPHANS
    for run_id, step in orphans.items():
        print(f"{run_id}: no checkpoint for its logs to step {step:,}: trained again from step 0", flush=True)
    print(f"{len(todo)} of {len(runs)} runs to train into {store}" + (f" (to step {until:,})" if until is not None else ""), flush=True)
    if until is not None:
        stages: list[int | None] = [until]
    else:
        stages = [milestone, None] if milestone is not None and any(c.total_steps > milestone for c in todo) else [None]
    for stop_at in stages:
        if stop_at is not None and until is None:
            print(f"milestone: every run to step {stop_at} first", flush=True)
        if executor == "ray":
            from eecl_lite.ray_executor import ensure_ray

            for run_id, outcome in ensure_ray(todo, store, address=address, stop_at=stop_at, checkpoint_root=checkpoint_root,
                                              num_cpus=workers, restart=restart).items():  # fmt: skip
                if outcome.startswith("failed"):
                    print(f"{run_id}: {outcome}", flush=True)
        else:
            ensure(todo, store, workers=workers, stop_at=stop_at, checkpoint_root=checkpoint_root, restart=restart)
        if pause_file.exists():
            print("paused: every run stopped at a checkpoint; run the sweep again to resume", flush=True)
            return 0
    failed = [c.run_id() for c in runs if is_failed(c, store)]
    if failed:
        print(f"{len(failed)} run(s) failed (see their failed.json; retry with --retry-failed): {', '.join(failed)}")
    return 0


def is_paused(store: str | os.PathLike[str]) -> bool:
    """Whether a pause was asked for (the sweep stops starting runs while it is)."""
    return (Path(store) / rf.PAUSE_FILE).exists()


def pause(store: str | os.PathLike[str], checkpoint_root: str | os.PathLike[str] | None = None) -> int:
    """Create the pause file; wait until no run in ``store`` is training, pack each paused run's
    checkpoint into its run folder (``portable``: another machine can resume it). Returns 0, or 1
    when some run could not be packed (each is named)."""
    Path(store).mkdir(parents=True, exist_ok=True)
    (Path(store) / rf.PAUSE_FILE).touch()
    print("pause requested: each run stops at its next episode end with a checkpoint", flush=True)
    while any(rf.is_locked(d) for d in Path(store).iterdir() if d.is_dir()):
        time.sleep(1.0)
    print("paused: no run is training", flush=True)
    written, problems = portable.pack_store(store, checkpoint_root)
    for run_id, step, size in written:
        print(f"{run_id}: portable checkpoint at step {step:,} ({size / 2**20:.1f} MB); commit it with the logs", flush=True)
    for problem in problems:
        print(f"not packed (it resumes on this machine only): {problem}", flush=True)
    return 1 if problems else 0


def status(runs: Sequence[RunConfig], store: str | os.PathLike[str], checkpoint_root: str | os.PathLike[str] | None = None,
           milestone: int | None = None) -> list[dict]:
    """One row per run: state (done, running, rebuilding, paused, orphaned, failed, not started), step,
    steps/s, time left to the run's next goal (the milestone while below it, else its budget; for a
    run rebuilding its portable checkpoint, the step it was packed at)."""
    rows = []
    for c in runs:
        live = checkpoints.checkpoint_dir(store, c.run_id(), checkpoint_root) / rf.STATUS
        info = json.loads(live.read_text()) if live.exists() else {}
        if "rebuilding_to" in info and not is_locked(c, store):
            info = {}  # a rebuild that was stopped: the logs say where the run stands
        step = info.get("step", progress(c, store))
        rate = info.get("steps_per_s")
        if is_done(c, store):
            state, step, rate = "done", c.total_steps, None
        elif is_failed(c, store):
            state = "failed"
        elif is_locked(c, store):
            state = "rebuilding" if "rebuilding_to" in info else "running"  # replaying its portable checkpoint first
        elif step and orphaned_at(c, store, checkpoint_root):
            state = "orphaned"  # logs, but no checkpoint here: --restart trains it from step 0
        else:
            state = "paused" if step else "not started"
        goal = milestone if milestone is not None and step < milestone < c.total_steps else c.total_steps
        if state == "rebuilding":
            goal = info["rebuilding_to"]  # step counts the steps replayed; training goes on from there
        left = (goal - step) / rate if rate and state in ("running", "rebuilding") else None
        rows.append({"run_id": c.run_id(), "state": state, "step": step, "total_steps": c.total_steps, "steps_per_s": rate,
                     "goal": goal, "eta_s": left})  # fmt: skip
    return rows


def print_status(runs: Sequence[RunConfig], store: str | os.PathLike[str], checkpoint_root: str | os.PathLike[str] | None = None,
                 milestone: int | None = None) -> None:
    rows = status(runs, store, checkpoint_root, milestone)
    for r in rows:
        rate = f"{r['steps_per_s']:6.1f} steps/s" if r["steps_per_s"] else " " * 13
        eta = f"{r['eta_s'] / 3600:5.1f} h to {r['goal']:,}" if r["eta_s"] is not None else ""
        print(f"{r['state']:<12}{r['step']:>9,}/{r['total_steps']:<9,} {rate}  {eta:<18} {r['run_id']}")
    counts = {s: sum(r["state"] == s for r in rows) for s in ("done", "running", "rebuilding", "paused", "orphaned", "failed", "not started")}
    print(", ".join(f"{n} {s}" for s, n in counts.items() if n or s not in ("orphaned", "rebuilding")) + f" of {len(rows)} runs; store {store}")
    if counts["orphaned"]:
        print("orphaned: logs but no checkpoint on this machine; the sweep's --restart trains them from step 0 (make sweep RESTART=1)")
