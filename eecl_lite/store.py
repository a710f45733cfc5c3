"""The run store: find, train (what is missing) and load runs by their configs.

Notebooks and sweeps describe the runs they need as ``RunConfig`` objects; ``ensure`` trains the
missing ones, each in its own process (independent runs scale across cores that way, and a crash
of one run does not take the others down), and ``load_evals`` / ``load_episodes`` return tidy
tables with the config fields as columns. A sweep that is stopped resumes where it stopped:
finished runs are skipped and unfinished ones continue from their last checkpoint.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from eecl_lite import run_folder as rf
from eecl_lite.config import RunConfig

__all__ = ["interpreter", "run_dir", "config_columns", "is_done", "is_failed", "is_locked", "ensure", "load_evals", "load_episodes", "load_eval_episodes",
           "load_results", "describe", "progress", "verify", "restarts", "rebuilds", "trained_on"]  # fmt: skip


def run_dir(config: RunConfig, store: str | os.PathLike[str]) -> Path:
    """The folder of ``config`` in ``store`` (it may not exist yet)."""
    return Path(store) / config.run_id()


def is_done(config: RunConfig, store: str | os.PathLike[str]) -> bool:
    return (run_dir(config, store) / rf.RESULT).exists()


def is_failed(config: RunConfig, store: str | os.PathLike[str]) -> bool:
    return (run_dir(config, store) / rf.FAILED).exists()


def is_locked(config: RunConfig, store: str | os.PathLike[str]) -> bool:
    """True while some process (this sweep's or another's) is training ``config``."""
    return rf.is_locked(run_dir(config, store))


def progress(config: RunConfig, store: str | os.PathLike[str]) -> int:
    """The step the run's committed logs reach: its total when finished, else the last evaluation."""
    folder = run_dir(config, store)
    if (folder / rf.RESULT).exists():
        return int(json.loads((folder / rf.RESULT).read_text())["steps"])
    return rf.last_step(folder)


def interpreter(config: RunConfig) -> str:
    """The Python that trains ``config``: this one, or robosuite 1.4.0's for the authors' setting
    (robosuite 1.4.0 and 1.5.2 cannot share a process)."""
    return config.task().python()


def ensure(
    configs: Sequence[RunConfig],
    store: str | os.PathLike[str],
    workers: int = 2,
    log_dir: str | os.PathLike[str] | None = None,
    stop_at: int | None = None,
    checkpoint_root: str | os.PathLike[str] | None = None,
    restart: bool = False,
) -> list[Path]:
    """Train every run of ``configs`` that ``store`` lacks, ``workers`` processes at a time.

    With ``stop_at`` each run is brought only to that step (a milestone: every run reaches it
    before any goes further). A run that another process is already training is waited for and
    counts against ``workers``, so the machine is never oversubscribed. Each run's output goes to
    ``log_dir/<run_id>.log`` (default: the store), so notebooks stay clean. Stops starting runs
    when the store's pause file appears. With ``restart``, a run whose logs no checkpoint here
    continues is trained from step 0 (``train --restart``). Raises ``RuntimeError`` naming the
    runs that failed.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    pause = Path(store) / rf.PAUSE_FILE
    reached = lambda c: stop_at is not None and progress(c, store) >= min(stop_at, c.total_steps)  # noqa: E731
    todo = [c for c in {c.run_id(): c for c in configs}.values() if not is_done(c, store) and not is_failed(c, store) and not reached(c)]
    running: list[tuple[RunConfig, subprocess.Popen[bytes] | None, Path | None]] = []  # None: another process
    failed: list[str] = []
    while todo or running:
        if pause.exists():
            todo.clear()  # the running ones stop at their next checkpoint
        for config in [c for c in todo if is_locked(c, store)]:
            todo.remove(config)
            running.append((config, None, None))
        while todo and len(running) < workers:
            config = todo.pop(0)
            log = Path(log_dir or store) / f"{config.run_id()}.log"
            log.parent.mkdir(parents=True, exist_ok=True)
            cmd = [interpreter(config), "-m", "eecl_lite", "train", *config.to_argv(), "--out", str(store), "--no-progress"]
            if stop_at is not None:
                cmd += ["--stop-at", str(stop_at)]
            if checkpoint_root is not None:
                cmd += ["--checkpoint-dir", str(checkpoint_root)]
            if restart:
                cmd.append("--restart")
            with open(log, "ab") as fh:
                running.append((config, subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT), log))
        time.sleep(0.2 if all(proc is not None for _, proc, _ in running) else 2.0)
        for item in list(running):
            config, proc, log = item
            if proc is None:
                if not is_locked(config, store):
                    running.remove(item)
                    if not is_done(config, store) and not pause.exists() and not reached(config):
                        todo.insert(0, config)  # the other process stopped early: train it here
            elif proc.poll() is not None:
                running.remove(item)
                if proc.returncode == rf.EXIT_LOCKED:  # another process got there first: wait for it
                    running.append((config, None, None))
                elif proc.returncode not in (0, rf.EXIT_PAUSED, rf.EXIT_FAILED):  # a diverged run is recorded in failed.json
                    failed.append(f"{config.run_id()} (exit {proc.returncode}, see {log})")
    if failed:
        raise RuntimeError("runs failed: " + "; ".join(failed))
    return [run_dir(c, store) for c in configs]


def config_columns(config: RunConfig) -> dict[str, object]:
    """Flat description of a run for tables: every field by its own name, and the run id."""
    flat = config.flat()
    flat["run_id"] = config.run_id()
    return flat


def verify(config: RunConfig, store: str | os.PathLike[str]) -> str:
    """'verified' when a finished run's logs match the hashes its result.json records,
    'unverified' for runs finished before hashes were recorded; raises naming a changed file."""
    folder = run_dir(config, store)
    recorded = json.loads((folder / rf.RESULT).read_text()).get("log_sha256")
    if recorded is None:
        return "unverified"
    now = rf.log_hashes(folder)
    for name, digest in recorded.items():
        if now.get(name) != digest:
            raise ValueError(f"{folder / name} does not match the hash its result.json records: the log was changed or lost after the run finished")
    return "verified"


def _load(configs: Iterable[RunConfig], store: str | os.PathLike[str], name: str, partial: bool = False) -> pd.DataFrame:
    frames = []
    for config in configs:
        path = run_dir(config, store) / name
        done = is_done(config, store)
        if done:
            verify(config, store)
        elif not partial or not path.exists():
            raise FileNotFoundError(f"run {config.run_id()} is not finished in {store}; run the sweep (make sweep) first")
        df = pd.read_csv(path, float_precision="round_trip")  # the logged numbers, not the nearest neighbour
        for k, v in config_columns(config).items():
            df[k] = v if not isinstance(v, tuple) else str(v)
        df["finished"] = done
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def load_evals(configs: Iterable[RunConfig], store: str | os.PathLike[str], partial: bool = False) -> pd.DataFrame:
    """All evaluation rows of the given runs, with their config fields as columns; with
    ``partial``, unfinished runs contribute the prefix their logs hold (column ``finished``)."""
    return _load(configs, store, rf.EVALS, partial)


def load_eval_episodes(configs: Iterable[RunConfig], store: str | os.PathLike[str], partial: bool = False) -> pd.DataFrame:
    """One row per evaluation episode (return, success streaks) of the given runs."""
    return _load(configs, store, rf.EVAL_EPISODES, partial)


def load_episodes(configs: Iterable[RunConfig], store: str | os.PathLike[str], partial: bool = False) -> pd.DataFrame:
    """All training-episode rows of the given runs, with their config fields."""
    return _load(configs, store, rf.EPISODES, partial)


def _sittings(folder: Path) -> list[dict]:
    """The sittings (one per process that trained the run) of its ``result.json``, else of its
    ``progress.json``; none before it started."""
    for name in (rf.RESULT, rf.PROGRESS):
        try:
            return list(json.loads((folder / name).read_text()).get("sittings", []))
        except (OSError, ValueError):
            continue  # not written yet, or torn by a crash (train resumes from the checkpoint)
    return []


def trained_on(config: RunConfig, store: str | os.PathLike[str]) -> str | None:
    """The CPU type that trained a run's current logs (``run_folder.cpu_type``'s form), or None
    before it started (or when its logs name none). Each process that trained it is a sitting
    (``result.json``, else ``progress.json``); a run whose sittings ran on several types is named
    "A then B", since its logs are then bit-reproducible on none of them. Runs without sittings
    fall back to the provenance their ``config.json`` recorded at step 0."""
    folder = run_dir(config, store)
    types = list(dict.fromkeys(t for r in _sittings(folder) if (t := rf.recorded_cpu_type(r))))
    if not types:
        try:
            provenance = json.loads((folder / rf.CONFIG).read_text()).get("provenance", {})
        except (OSError, ValueError):
            provenance = {}
        types = [t] if (t := rf.recorded_cpu_type(provenance)) else []
    return " then ".join(types) or None


def load_results(configs: Iterable[RunConfig], store: str | os.PathLike[str]) -> pd.DataFrame:
    """One row per run: ``result.json`` plus the provenance recorded when it started."""
    rows = []
    for config in configs:
        folder = run_dir(config, store)
        result = json.loads((folder / rf.RESULT).read_text())
        meta = json.loads((folder / rf.CONFIG).read_text())
        prov = meta["provenance"]
        rows.append({**config_columns(config), **{k: v for k, v in result.items() if k not in ("time_s", "log_sha256")},
                     **{f"time_{'bonus' if k == 'eecl' else k}_s": v for k, v in result["time_s"].items()},  # "eecl": the bonus timer's old name
                     "algorithm_version": meta.get("algorithm_version", 1), "logs": verify(config, store),
                     "git_commit": prov["git_commit"], "machine": prov["machine"], "cpu_type": rf.recorded_cpu_type(prov)})  # fmt: skip
    return pd.DataFrame(rows)


def describe(store: str | os.PathLike[str]) -> pd.DataFrame:
    """Every finished run in ``store``: its config and result, whatever produced it."""
    configs = []
    for cfg_path in sorted(Path(store).glob(f"*/{rf.CONFIG}")):
        if (cfg_path.parent / rf.RESULT).exists():
            configs.append(RunConfig.from_dict(json.loads(cfg_path.read_text())["config"]))
    return load_results(configs, store) if configs else pd.DataFrame()


def _same_prefix(old: Path, new: Path) -> bool | None:
    """Whether the shorter of two logs is the start of the longer (None: one is missing). Rows
    are appended at checkpoints and the state sample row by row, so a shorter log is a prefix."""
    if not (old.exists() and new.exists()):
        return None
    if old.suffix == ".npy":
        import numpy as np

        a, b = np.load(old), np.load(new)
        n = min(len(a), len(b))
        return a.shape[1:] == b.shape[1:] and a[:n].tobytes() == b[:n].tobytes()
    a, b = old.read_bytes(), new.read_bytes()
    return a.startswith(b) if len(a) >= len(b) else b.startswith(a)


def restarts(store: str | os.PathLike[str]) -> pd.DataFrame:
    """Every run trained again from step 0 (``train --restart``): one row per ``before-restart*``
    folder, with the step its old logs reached, the step the new ones reach, the CPU types that
    wrote them, the training hours lost, and whether the logs agree where both exist (every log
    file either side has: ``identical`` is False if any differs, None while one side lacks a file)."""
    rows = []
    for aside in sorted(Path(store).glob(f"*/{rf.BEFORE_RESTART}*")):
        folder = aside.parent
        cpu = lambda d: rf.recorded_cpu_type(json.loads((d / rf.CONFIG).read_text())["provenance"]) if (d / rf.CONFIG).exists() else None  # noqa: E731
        same = {name: _same_prefix(aside / name, folder / name) for name in rf.LOG_FILES if (aside / name).exists() or (folder / name).exists()}
        cost = aside / rf.PROGRESS
        old_step, new_step = rf.last_step(aside), rf.last_step(folder)
        rows.append({"run_id": folder.name, "aside": aside.name, "old_step": old_step, "new_step": new_step,
                     "compared_to_step": min(old_step, new_step),
                     "identical": False if False in same.values() else (None if None in same.values() else True),
                     "differs": [n for n, v in same.items() if v is False], "old_cpu_type": cpu(aside), "new_cpu_type": cpu(folder),
                     "lost_hours": json.loads(cost.read_text())["wall_s"] / 3600 if cost.exists() else None})  # fmt: skip
    return pd.DataFrame(rows)


def rebuilds(store: str | os.PathLike[str]) -> pd.DataFrame:
    """Every sitting that began by rebuilding a run's checkpoint from its portable record
    (``eecl_lite.portable``): the run, when, on which CPU type, the step rebuilt and the seconds it
    took. The run's ``wall_s`` leaves these out (it counts training), so they are its other cost."""
    rows = []
    for folder in sorted(p for p in Path(store).iterdir() if p.is_dir()) if Path(store).is_dir() else []:
        rows += [{"run_id": folder.name, "started": s.get("started"), "cpu_type": rf.recorded_cpu_type(s),
                  "step": s["rebuilt_from_portable_at"], "rebuild_s": s["rebuild_s"]}
                 for s in _sittings(folder) if "rebuilt_from_portable_at" in s]  # fmt: skip
    return pd.DataFrame(rows, columns=["run_id", "started", "cpu_type", "step", "rebuild_s"])
