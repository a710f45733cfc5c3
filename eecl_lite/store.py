"""The run store: find, train (what is missing) and load runs by their configs.

Notebooks and sweeps describe the runs they need as ``RunConfig`` objects; ``ensure`` trains the
missing ones, each in its own process with one torch thread (independent runs scale across cores
that way, and a crash of one run does not take the others down), and ``load_evals`` /
``load_episodes`` return tidy tables with the config fields as columns. A sweep that is killed
resumes where it stopped: finished runs are skipped and unfinished ones continue from their last
checkpoint.
"""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from eecl_lite.cli import EXIT_LOCKED, config_to_argv
from eecl_lite.config import RunConfig

__all__ = ["run_dir", "is_done", "is_locked", "ensure", "load_evals", "load_episodes", "load_results", "describe"]


def run_dir(config: RunConfig, store: str | os.PathLike[str]) -> Path:
    """The folder of ``config`` in ``store`` (it may not exist yet)."""
    return Path(store) / config.run_id()


def is_done(config: RunConfig, store: str | os.PathLike[str]) -> bool:
    return (run_dir(config, store) / "result.json").exists()


def is_locked(config: RunConfig, store: str | os.PathLike[str]) -> bool:
    """True while some process (this sweep's or another's) is training ``config``."""
    lock = run_dir(config, store) / ".lock"
    if not lock.exists():
        return False
    with open(lock, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(fh, fcntl.LOCK_UN)
    return False


def ensure(
    configs: Sequence[RunConfig],
    store: str | os.PathLike[str],
    workers: int = 2,
    log_dir: str | os.PathLike[str] | None = None,
) -> list[Path]:
    """Train every run of ``configs`` that ``store`` lacks, ``workers`` processes at a time.

    A run that another process is already training (a second sweep, a run started by hand)
    is waited for and counts against ``workers``, so the machine is never oversubscribed. Each
    run's output goes to ``log_dir/<run_id>.log`` (default: the store), so notebooks stay clean.
    Raises ``RuntimeError`` naming the runs that failed.
    """
    todo = [c for c in {c.run_id(): c for c in configs}.values() if not is_done(c, store)]
    running: list[tuple[RunConfig, subprocess.Popen[bytes] | None, Path | None]] = []  # None: another process
    failed: list[str] = []
    while todo or running:
        for config in [c for c in todo if is_locked(c, store)]:
            todo.remove(config)
            running.append((config, None, None))
        while todo and len(running) < workers:
            config = todo.pop(0)
            log = Path(log_dir or store) / f"{config.run_id()}.log"
            log.parent.mkdir(parents=True, exist_ok=True)
            cmd = [sys.executable, "-m", "eecl_lite", "train", *config_to_argv(config), "--out", str(store), "--no-progress"]
            with open(log, "ab") as fh:
                running.append((config, subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT), log))
        time.sleep(0.2 if all(proc is not None for _, proc, _ in running) else 2.0)
        for item in list(running):
            config, proc, log = item
            if proc is None:
                if not is_locked(config, store):
                    running.remove(item)
                    if not is_done(config, store):
                        todo.insert(0, config)  # the other process stopped early: train it here
            elif proc.poll() is not None:
                running.remove(item)
                if proc.returncode == EXIT_LOCKED:  # another process got there first: wait for it
                    running.append((config, None, None))
                elif proc.returncode != 0:
                    failed.append(f"{config.run_id()} (exit {proc.returncode}, see {log})")
    if failed:
        raise RuntimeError("runs failed: " + "; ".join(failed))
    return [run_dir(c, store) for c in configs]


def _config_columns(config: RunConfig) -> dict[str, object]:
    """Flat description of a run for tables: run fields plus TD3/EECL fields by their own names."""
    d = config.to_dict()
    flat = {k: v for k, v in d.items() if k not in ("td3", "eecl")}
    flat.update(d["eecl"])
    flat["run_id"] = config.run_id()
    return flat


def _load(configs: Iterable[RunConfig], store: str | os.PathLike[str], name: str) -> pd.DataFrame:
    frames = []
    for config in configs:
        path = run_dir(config, store) / name
        if not is_done(config, store):
            raise FileNotFoundError(f"run {config.run_id()} is not finished in {store}; call ensure() first")
        df = pd.read_csv(path)
        for k, v in _config_columns(config).items():
            df[k] = v if not isinstance(v, tuple) else str(v)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def load_evals(configs: Iterable[RunConfig], store: str | os.PathLike[str]) -> pd.DataFrame:
    """All evaluation rows of the given (finished) runs, with their config fields as columns."""
    return _load(configs, store, "evals.csv")


def load_episodes(configs: Iterable[RunConfig], store: str | os.PathLike[str]) -> pd.DataFrame:
    """All training-episode rows of the given (finished) runs, with their config fields."""
    return _load(configs, store, "episodes.csv")


def load_results(configs: Iterable[RunConfig], store: str | os.PathLike[str]) -> pd.DataFrame:
    """One row per run: ``result.json`` plus the provenance recorded when it started."""
    rows = []
    for config in configs:
        folder = run_dir(config, store)
        result = json.loads((folder / "result.json").read_text())
        prov = json.loads((folder / "config.json").read_text())["provenance"]
        rows.append({**_config_columns(config), **{k: v for k, v in result.items() if k != "time_s"},
                     **{f"time_{k}_s": v for k, v in result["time_s"].items()},
                     "git_commit": prov["git_commit"], "machine": prov["machine"]})  # fmt: skip
    return pd.DataFrame(rows)


def describe(store: str | os.PathLike[str]) -> pd.DataFrame:
    """Every finished run in ``store``: its config and result, whatever produced it."""
    configs = []
    for cfg_path in sorted(Path(store).glob("*/config.json")):
        if (cfg_path.parent / "result.json").exists():
            configs.append(RunConfig.from_dict(json.loads(cfg_path.read_text())["config"]))
    return load_results(configs, store) if configs else pd.DataFrame()
