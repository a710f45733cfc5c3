"""Where resumable checkpoints live: outside the work tree, keyed by store and run id.

A checkpoint holds everything a run needs to continue bit for bit (networks, optimisers, replay
buffer, novelty memories, random streams, the logs so far). It is large and machine-local, so it
never goes into git: it lives under ``checkpoint_root()``::

    $EECL_LITE_CHECKPOINTS  (default ~/.cache/eecl_lite/checkpoints)
        <store key>/<run id>/checkpoint-<step>.pt      the last two good ones

The store key is the store's path relative to the git repository that holds it (``data-runs``),
so a fresh clone on the same machine resumes the same runs, whatever its path, and so does a
sweep started from another checkout; stores outside any repository are keyed by their absolute path. Tests and CI point ``EECL_LITE_CHECKPOINTS`` elsewhere, so they never pick up a
sweep's checkpoints. On a cluster the root must be storage every node sees.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
from pathlib import Path
from typing import Any

import torch

from eecl_lite import run_folder as rf
from eecl_lite.run_folder import atomic_write

__all__ = ["checkpoint_root", "checkpoint_dir", "exists", "files", "save", "load_latest", "adopt_legacy", "discard", "KEEP"]

ENV_VAR = "EECL_LITE_CHECKPOINTS"
KEEP = 2  # a damaged newest checkpoint falls back to the one before it


def checkpoint_root(override: str | os.PathLike[str] | None = None) -> Path:
    """The checkpoint directory: ``override``, else ``$EECL_LITE_CHECKPOINTS``, else the cache."""
    if override is not None:
        return Path(override).expanduser()
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR]).expanduser()
    return Path.home() / ".cache" / "eecl_lite" / "checkpoints"


def store_key(store: str | os.PathLike[str]) -> str:
    """A folder name for ``store``: its path inside its git repository, or a hash of its absolute path."""
    path = Path(store).resolve()
    for top in path.parents:
        if (top / ".git").exists():
            return "-".join(path.relative_to(top).parts)
    return f"{path.name}-{hashlib.sha256(str(path).encode()).hexdigest()[:10]}"


def checkpoint_dir(store: str | os.PathLike[str], run_id: str, root: str | os.PathLike[str] | None = None) -> Path:
    return checkpoint_root(root) / store_key(store) / run_id


def files(folder: Path) -> list[Path]:
    """Checkpoint files in ``folder``, newest (highest step) first: unread and untouched (a sweep may
    be training the run; ``load_latest`` moves damaged ones aside, this never does)."""
    found = []
    for path in folder.glob("checkpoint-*.pt"):
        step = path.stem.removeprefix("checkpoint-")
        if step.isdigit():
            found.append((int(step), path))
    return [p for _, p in sorted(found, reverse=True)]


def exists(folder: Path) -> bool:
    """True when ``folder`` holds a checkpoint file (readable or not: loading is what tells)."""
    return folder.is_dir() and bool(files(folder))


def save(state: dict[str, Any], folder: Path, step: int) -> Path:
    """Write ``checkpoint-<step>.pt`` atomically, then drop all but the newest ``KEEP``."""
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob("*.tmp"):  # left by a process killed mid-write
        stale.unlink(missing_ok=True)
    path = folder / f"checkpoint-{step}.pt"
    atomic_write(path, lambda fh: torch.save(state, fh))
    for old in files(folder)[KEEP:]:
        old.unlink(missing_ok=True)
    return path


def load_latest(folder: Path) -> tuple[dict[str, Any] | None, Path | None, list[str]]:
    """The newest readable checkpoint in ``folder``: ``(state, path, notes)``; ``(None, None, notes)``
    when there is none (the run starts from step 0).

    A checkpoint that cannot be read (truncated, garbage, empty) is moved aside to
    ``<name>.damaged`` and the previous one is tried; ``notes`` says what happened, file by file
    (non-empty with no state: every checkpoint was damaged).
    """
    notes: list[str] = []
    for path in files(folder) if folder.is_dir() else []:
        try:
            state = torch.load(path, weights_only=False, map_location="cpu")
            if not isinstance(state, dict) or "t" not in state:
                raise ValueError("not an eecl_lite checkpoint")
        # What a truncated, empty or garbage file raises; an I/O error, a full memory or a missing
        # module is not damage and propagates (the file is left alone).
        except (EOFError, pickle.UnpicklingError, RuntimeError, ValueError, KeyError, IndexError) as err:
            damaged = path.with_name(path.name + ".damaged")
            path.replace(damaged)
            notes.append(f"checkpoint {path} is damaged ({type(err).__name__}: {str(err)[:80]}); moved to {damaged.name}")
            continue
        return state, path, notes
    return None, None, notes


def adopt_legacy(run_dir: Path, folder: Path) -> Path | None:
    """Move a checkpoint kept in the run folder by earlier versions (``checkpoint.pt``) into ``folder``."""
    legacy = run_dir / rf.LEGACY_CHECKPOINT
    if not legacy.exists():
        return None
    state = torch.load(legacy, weights_only=False, map_location="cpu")
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"checkpoint-{int(state['t'])}.pt"
    shutil.move(str(legacy), target)
    return target


def discard(folder: Path) -> None:
    """Remove a finished run's checkpoints (its logs and policy are in the store)."""
    if folder.is_dir():
        shutil.rmtree(folder)
