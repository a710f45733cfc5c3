"""A run's folder in the store: its file names, atomic writes, the lock and the provenance.

One run is one folder ``<store>/<run_id>`` holding logs only (committed to git):

* ``config.json`` -- the config, the command that reruns it, provenance, the algorithm version;
* ``evals.csv``, ``eval_episodes.csv``, ``episodes.csv`` -- the logs, a deterministic function of
  the config (no wall-clock columns), so one run trained twice gives byte-identical files;
* ``states.npy`` -- a float16 sample of the visited training states (when the config asks);
* ``result.json`` once finished (with the SHA-256 of every log), or ``failed.json`` if it diverged.

Checkpoints live elsewhere (``eecl_lite.checkpoints``), outside the work tree.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import json
import math
import os
import platform
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

__all__ = [
    "ALGORITHM_VERSION", "PAUSE_FILE", "CONFIG", "EVALS", "EVAL_EPISODES", "EPISODES", "STATES", "Q_PROBE", "DEAD_UNITS", "POLICY_PT", "POLICY_NPZ", "FINAL_EVAL", "FINAL_EVAL_SUMMARY", "REPLAY", "STATUS", "LEGACY_CHECKPOINT", "RESULT", "RESUME", "FAILED", "FAILED_BEFORE", "LOCK", "LOG_FILES",
    "RunLocked", "EXIT_LOCKED", "EXIT_PAUSED", "EXIT_FAILED", "EXIT_IO", "EXIT_NO_MEMORY", "exclusive", "is_locked", "write_csv", "write_json", "atomic_write",
    "commit", "provenance", "package_versions", "cpu_type", "log_hashes", "last_step", "orphan_step", "BEFORE_RESTART", "set_aside",
]  # fmt: skip

#: Bumped by hand exactly when the golden run's hashes change on purpose
#: (tests/test_golden.py): runs recorded with an older version compute other numbers.
ALGORITHM_VERSION = 2
# 1: every run committed before versioning (config.json without "algorithm_version").
# 2: observation sets, early evaluations, visited-state samples, probes, per-episode evaluations.

CONFIG, EVALS, EVAL_EPISODES, EPISODES = "config.json", "evals.csv", "eval_episodes.csv", "episodes.csv"
STATES, RESULT, FAILED, LOCK = "states.npy", "result.json", "failed.json", ".lock"
#: Where a failed run's failed.json goes when it is tried again (``--retry-failed``).
FAILED_BEFORE = "failed.previous.json"
#: A finished run's exact final actor (local, not committed; ``video.POLICY`` is the committed copy),
#: the live status a training process keeps beside its checkpoints, and where versions before the
#: checkpoint directory kept a run's checkpoint (``checkpoints.adopt_legacy`` moves it).
POLICY_PT, STATUS, LEGACY_CHECKPOINT = "policy.pt", "status.json", "checkpoint.pt"
#: The finished run's final actor small enough to commit (``eecl_lite.video``: videos without retraining).
POLICY_NPZ = "policy.npz"
#: The final policy on 100 fixed initial states, per episode and summed up (``eecl_lite.final_eval``).
FINAL_EVAL, FINAL_EVAL_SUMMARY = "final_eval.csv", "final_eval.json"
#: What a replay of a committed run's prefix found (``eecl_lite.replay``).
REPLAY = "replay.json"
#: The mechanism logs of runs with ``mechanism_at`` (``eecl_lite.mechanism``).
Q_PROBE, DEAD_UNITS = "q_probe.csv", "dead_units.csv"
#: An unfinished run's cost so far (step, wall seconds, phase timers, sittings), rewritten at each
#: checkpoint so the committed logs carry it; result.json replaces it when the run finishes.
PROGRESS = "progress.json"
#: An unfinished run's portable checkpoint (``eecl_lite.portable``): committed, unlike the full ones.
RESUME = "resume.pt"
#: A file in a store that asks every run training into it to stop at its next checkpoint.
PAUSE_FILE = ".pause"
#: The logs a finished run's result.json records the hashes of (those that exist).
LOG_FILES = (EVALS, EVAL_EPISODES, EPISODES, STATES, Q_PROBE, DEAD_UNITS)

#: Exit statuses of ``python -m eecl_lite train`` besides 0 (finished) and 2 (bad input).
EXIT_LOCKED = 75  # another process is training this run (EX_TEMPFAIL)
EXIT_PAUSED = 76  # stopped at a checkpoint on request (pause file, --stop-at); resume by rerunning
EXIT_FAILED = 3  # the run diverged; failed.json says where
EXIT_IO = 74  # a file could not be written or read (permission, disk full; EX_IOERR)
EXIT_NO_MEMORY = 71  # the run's buffers do not fit in the memory available (EX_OSERR)


class RunLocked(RuntimeError):
    """Another process holds the run's lock (it is training that run now)."""


@contextlib.contextmanager
def exclusive(run_dir: Path) -> Iterator[None]:
    """Hold a lock on the run folder so two processes never train the same run."""
    with open(run_dir / LOCK, "a") as fh:
        for _ in range(10):  # a sweep may be probing the lock for a moment (is_locked)
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                time.sleep(0.2)
        else:
            raise RunLocked(f"run {run_dir.name} is being trained by another process")
        yield


def is_locked(run_dir: Path) -> bool:
    """True while some process is training the run of ``run_dir``."""
    lock = run_dir / LOCK
    if not lock.exists():
        return False
    with open(lock, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(fh, fcntl.LOCK_UN)
    return False


# -- writing ----------------------------------------------------------------------------------
def write_csv(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write(path, buf.getvalue().encode())


def write_json(path: Path, obj: Any) -> None:
    """Strict JSON (NaN and infinity are written as null), atomically."""
    atomic_write(path, (json.dumps(_strict(obj), indent=2, sort_keys=True, allow_nan=False) + "\n").encode())


def _strict(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    return obj


def atomic_write(path: Path, data: bytes | Callable[[BinaryIO], object]) -> None:
    """Write ``data`` (bytes, or a function that writes to the open file, so that a large
    checkpoint streams without a second copy in memory) to a temporary file and rename it over
    ``path``: readers never see half a file. A failed write leaves no temporary file behind (a
    full disk must not stay full)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as fh:
            data(fh) if callable(data) else fh.write(data)
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def commit(tmp: Path, path: Path) -> None:
    """fsync ``tmp``, rename it over ``path``, fsync the folder: the rename survives a crash."""
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def log_hashes(run_dir: Path) -> dict[str, str]:
    """SHA-256 of each log file the run has (recorded in result.json, checked on load)."""
    return {name: hashlib.sha256((run_dir / name).read_bytes()).hexdigest() for name in LOG_FILES if (run_dir / name).exists()}


# -- provenance -------------------------------------------------------------------------------
def package_versions() -> dict[str, str | None]:
    """The installed versions of eecl_lite and of what its numbers depend on (None: not installed)."""
    from importlib import metadata

    versions: dict[str, str | None] = {}
    for pkg in ("eecl_lite", "torch", "numpy", "gymnasium", "robosuite", "mujoco", "scipy"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return versions


def provenance() -> dict[str, Any]:
    """Package versions, machine, thread counts in effect and git commit: where a number came from."""
    import torch
    from threadpoolctl import threadpool_info

    versions = package_versions()
    root = Path(__file__).resolve().parent.parent
    commit_id = _git(root, "rev-parse", "HEAD")
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {
        "versions": versions,
        "python": platform.python_version(),
        "machine": f"{platform.system()} {cpu_type()}, {os.cpu_count()} cores",
        "cpu_type": cpu_type(),  # what bit-identical logs hold on (the machine line above says it for people)
        "torch_threads": torch.get_num_threads(),
        # Every thread pool loaded in the process (numpy's OpenBLAS, torch's OpenMP), as in effect.
        "thread_pools": sorted({f"{p['internal_api']}:{p['num_threads']}" for p in threadpool_info()}),
        "git_commit": commit_id,
        "git_dirty": bool(dirty) if commit_id else None,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def cpu_type() -> str:
    """The machine's architecture and CPU model, e.g. "x86_64, AMD EPYC". Bit-identical logs hold
    per CPU type: float kernels differ between types (a run's first training episode, random
    actions only, already differed in the sixth digit between an Intel Xeon and an AMD EPYC)."""
    return f"{platform.machine()}, {_cpu_model()}"


def recorded_cpu_type(record: dict[str, Any]) -> str | None:
    """The CPU type a provenance or sitting record names: its ``cpu_type``, or, in records written
    before that field existed, the type within its ``machine`` line ("<system> <arch>, <model>, <n>
    cores"); None if it names neither."""
    if record.get("cpu_type"):
        return str(record["cpu_type"])
    machine = record.get("machine")
    return machine.split(" ", 1)[-1].rsplit(",", 1)[0] if machine else None


def _cpu_model() -> str:
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown CPU"


def last_step(run_dir: Path) -> int:
    """The step of the last evaluation a run folder logs (0 without one, or with a header only)."""
    evals = run_dir / EVALS
    if not evals.exists() or not evals.stat().st_size:
        return 0
    import pandas as pd

    steps = pd.read_csv(evals)["step"]
    return int(steps.max()) if len(steps) else 0


def orphan_step(run_dir: Path, checkpoint_every: int) -> int:
    """The step the logs of a run with no checkpoint reach: what training it from step 0 would
    throw away. 0 when nothing would be lost: no logs, only the step-0 evaluation, or only the
    first checkpoint interval, logged on this machine (retraining it recomputes the same numbers)."""
    last = last_step(run_dir)
    try:
        logged_on = recorded_cpu_type(json.loads((run_dir / CONFIG).read_text())["provenance"])
    except (OSError, ValueError, KeyError):
        logged_on = None
    if last <= checkpoint_every and logged_on == cpu_type():
        return 0
    return last


#: Where a restart from step 0 keeps a run's old logs (``before-restart-2`` and so on after more).
BEFORE_RESTART = "before-restart"


def set_aside(run_dir: Path) -> Path:
    """Move a run's config and logs into ``before-restart/`` (``before-restart-2/`` and so on if
    it was restarted before, so no earlier logs are overwritten), leaving the folder for a run
    that starts from step 0. Returns the folder they went to."""
    aside, k = run_dir / BEFORE_RESTART, 1
    while aside.exists():
        k += 1
        aside = run_dir / f"{BEFORE_RESTART}-{k}"
    aside.mkdir()
    for name in (CONFIG, PROGRESS, RESUME, *LOG_FILES):
        if (run_dir / name).exists():
            (run_dir / name).replace(aside / name)
    return aside
