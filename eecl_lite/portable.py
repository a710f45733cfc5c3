"""A checkpoint small enough to commit: the replay buffer is replaced by the actions that filled it.

A full checkpoint (``eecl_lite.checkpoints``) is mostly its replay buffer and novelty memories,
about 100 MB for a Lift run at 250,000 steps: too big for git, so it lives in a cache that dies
with the machine. Yet everything large in it follows from a few small things. Each training
episode starts from ``env.reset(seed=episode_seed(seed, episode))`` and the environment is
deterministic, so the actions taken and the episode lengths fix every observation, reward and
bonus that followed; the networks, optimisers, random streams and logs are small. A *portable
checkpoint* keeps just those, plus a SHA-256 digest of the buffer and memories they rebuild::

    <run folder>/resume.pt      committed with the logs; about 10 MB for a 250,000-step Lift run

``pack`` makes one from a full checkpoint (``study --pause`` packs every paused run of the store).
On a machine with no checkpoint for the run, ``rebuild`` steps a fresh environment through the
same episodes with the same actions, refills the buffer and memories, and accepts the result
only if its digest matches: a machine that steps the physics differently (another CPU type can)
gets a clear error, never a run that silently continues from other numbers. Rebuilding costs the
environment's share of training time (about a quarter), and the run then continues bit for bit.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import lzma
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from eecl_lite import checkpoints
from eecl_lite import run_folder as rf
from eecl_lite.envs import episode_seed
from eecl_lite.replay_buffer import ReplayBuffer

__all__ = ["RECORD", "VERSION", "RebuildMismatch", "exists", "pack", "write", "read", "rebuild", "digest", "pack_store"]

#: The portable checkpoint's file in a run folder.
RECORD = rf.RESUME
#: Bumped when the record's layout changes; older records are refused by name.
VERSION = 1
#: The parts of a full checkpoint that ``rebuild`` recomputes instead of storing.
_REBUILT = ("buffer", "novelty", "probes")


class RebuildMismatch(RuntimeError):
    """Stepping the environment again did not reproduce the packed run's buffer and memories."""


def exists(run_dir: Path) -> bool:
    return (Path(run_dir) / RECORD).is_file()


def digest(buffer: Mapping[str, Any], novelty: Sequence[Mapping[str, Any]], probes: Mapping[str, Mapping[str, Any]]) -> str:
    """SHA-256 of the state dicts of a replay buffer and of the bonus and probe memories."""
    h = hashlib.sha256()
    _feed(h, {"buffer": dict(buffer), "novelty": list(novelty), "probes": dict(probes)})
    return h.hexdigest()


def _feed(h: Any, value: Any) -> None:
    """Hash ``value`` by structure, dtype, shape and bytes, so equal digests mean equal contents."""
    if isinstance(value, Mapping):
        h.update(b"{")
        for key in sorted(value):
            h.update(repr(key).encode())
            _feed(h, value[key])
        h.update(b"}")
    elif isinstance(value, (list, tuple)):
        h.update(f"[{len(value)}".encode())
        for item in value:
            _feed(h, item)
    elif isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(value, (bool, int, float, str, np.integer, np.floating)) or value is None:
        h.update(f"{type(value).__name__}:{value!r}".encode())
    else:
        raise TypeError(f"cannot digest a {type(value).__name__}")


def pack(state: Mapping[str, Any]) -> dict[str, Any]:
    """The portable checkpoint of full checkpoint ``state``.

    :raises ValueError: the buffer has wrapped (its oldest transitions, needed to replay the run's
        first episodes, are gone) or the logged episodes do not add up to the run's steps.
    """
    t, buffer = int(state["t"]), state["buffer"]
    lengths = [int(row["length"]) for row in state["episodes"]]
    if int(buffer["size"]) != t:
        raise ValueError(f"the replay buffer holds {buffer['size']:,} of the run's {t:,} transitions (it wrapped): "
                         "its first episodes cannot be replayed, so it cannot be packed")  # fmt: skip
    if len(lengths) != int(state["episode"]) or sum(lengths) != t:
        raise ValueError(f"the checkpoint logs {len(lengths)} episodes of {sum(lengths):,} steps for a run at episode "
                         f"{state['episode']}, step {t:,}: it is not at an episode end and cannot be packed")  # fmt: skip
    record = {k: v for k, v in state.items() if k not in _REBUILT}
    record["portable"] = {
        "version": VERSION, "actions": np.ascontiguousarray(buffer["action"][:t]), "lengths": lengths,
        "digest": digest(buffer, state["novelty"], state.get("probes", {})),
        "cpu_type": rf.cpu_type(), "packed": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }  # fmt: skip
    return record


def write(run_dir: Path, record: Mapping[str, Any]) -> Path:
    """Write ``record`` as ``run_dir/resume.pt`` (xz-compressed), atomically."""
    raw = io.BytesIO()
    torch.save(dict(record), raw)
    path = Path(run_dir) / RECORD
    rf.atomic_write(path, lzma.compress(raw.getbuffer(), preset=6))
    return path


def read(run_dir: Path) -> dict[str, Any]:
    """The portable checkpoint in ``run_dir``.

    :raises ValueError: the file is damaged, not a portable checkpoint, or of another version.
    """
    path = Path(run_dir) / RECORD
    try:
        record = torch.load(io.BytesIO(lzma.decompress(path.read_bytes())), weights_only=False, map_location="cpu")
    except (lzma.LZMAError, EOFError, RuntimeError) as err:
        raise ValueError(f"{path} is damaged ({type(err).__name__}: {str(err)[:80]})") from err
    version = record.get("portable", {}).get("version") if isinstance(record, dict) else None
    if version != VERSION:
        raise ValueError(f"{path} is not a version-{VERSION} portable checkpoint (version {version!r})")
    return record


def rebuild(record: Mapping[str, Any], env: Any, buffer: ReplayBuffer, novelty: Sequence[Any], probes: Mapping[str, Any],
            method: str, seed: int) -> dict[str, Any]:  # fmt: skip
    """The full checkpoint ``record`` was packed from, by replaying its actions in ``env``.

    ``buffer``, ``novelty`` and ``probes`` must be fresh (as a run builds them); they are filled
    in the order of the training loop (``train._Run.loop``): the authors'-code variant scores s
    before the step, ``eecl`` and ``decay-only`` score s' after it, probes score s'.

    :raises RebuildMismatch: the rebuilt buffer and memories differ from the packed ones.
    """
    p = record["portable"]
    actions, t = p["actions"], 0
    if len(buffer) or any(getattr(m, "n_novel", 0) for m in (*novelty, *probes.values())):
        raise ValueError("rebuild needs an empty buffer and fresh bonus and probe modules")
    for episode, length in enumerate(p["lengths"]):
        obs, _ = env.reset(seed=episode_seed(seed, episode))
        for _ in range(length):
            action = actions[t]
            r_e = sum(m.bonus(obs) for m in novelty) if method == "eecl-authors-code" else 0.0
            next_obs, reward, terminated, _, _ = env.step(action)
            if method in ("eecl", "decay-only"):
                r_e = sum(m.bonus(next_obs) for m in novelty)
            for probe in probes.values():
                probe.bonus(next_obs)
            buffer.add(obs, action, reward + r_e, next_obs, terminated)
            obs, t = next_obs, t + 1
    state = {k: v for k, v in record.items() if k != "portable"}
    state.update(buffer=buffer.state_dict(), novelty=[m.state_dict() for m in novelty],
                 probes={k: m.state_dict() for k, m in probes.items()})  # fmt: skip
    got = digest(state["buffer"], state["novelty"], state["probes"])
    if got != p["digest"]:
        raise RebuildMismatch(f"replaying the {t:,} packed actions did not reproduce the run's buffer and memories "
                              f"(packed on {p['cpu_type']}, replayed on {rf.cpu_type()}): this machine steps the environment "
                              "differently, so the run cannot continue bit for bit here")  # fmt: skip
    return state


def pack_store(store: str | Path, checkpoint_root: str | Path | None = None) -> list[tuple[str, int, int]]:
    """Pack the newest checkpoint of every unfinished run of ``store`` that has one on this machine
    into its run folder; a record already at that step is kept as it is (no new bytes to commit).
    Returns ``(run_id, step, bytes)`` for each record written."""
    written = []
    for run_dir in sorted(p for p in Path(store).iterdir() if p.is_dir()) if Path(store).is_dir() else []:
        if (run_dir / rf.RESULT).exists() or (run_dir / rf.FAILED).exists():
            continue
        state, _, notes = checkpoints.load_latest(checkpoints.checkpoint_dir(store, run_dir.name, checkpoint_root))
        for note in notes:
            print(f"eecl_lite: {note}", file=sys.stderr)
        if state is None:
            continue
        if exists(run_dir):
            try:
                if int(read(run_dir)["t"]) == int(state["t"]):
                    continue
            except ValueError:
                pass  # a damaged record is replaced
        path = write(run_dir, pack(state))
        written.append((run_dir.name, int(state["t"]), path.stat().st_size))
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.portable", description=__doc__.split("\n\n")[0])
    parser.add_argument("--store", required=True, help="the run store whose unfinished runs to pack, e.g. data/runs")
    parser.add_argument("--checkpoint-dir", default=None, help="checkpoint directory (default: $EECL_LITE_CHECKPOINTS or ~/.cache/eecl_lite/checkpoints)")
    args = parser.parse_args(argv)
    written = pack_store(args.store, args.checkpoint_dir)
    for run_id, step, size in written:
        print(f"{run_id}: packed at step {step:,} ({size / 2**20:.1f} MB)")
    print(f"{len(written)} portable checkpoint(s) written into {args.store}; commit them with the logs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
