"""A checkpoint small enough to commit: the replay buffer is replaced by the actions that filled it.

A full checkpoint (``eecl_lite.checkpoints``) is mostly its replay buffer and novelty memories,
about 100 MB for a Lift run at 250,000 steps: too big for git, so it lives in a cache that dies
with the machine. Yet everything large in it follows from a few small things. Each training
episode starts from ``env.reset(seed=episode_seed(seed, episode))`` and the environment is
deterministic, so the actions taken and the episode lengths fix every observation, reward and
bonus that followed; the networks, optimisers, random streams and logs are small. A *portable
checkpoint* keeps just those, plus a SHA-256 digest of the buffer and memories they rebuild::

    <run folder>/resume.pt      committed with the logs; xz-compressed, about 6 MB at 40,000 steps of Lift

``pack`` makes one from a full checkpoint (``study --pause`` packs every paused run of the store).
On a machine with no checkpoint for the run, ``rebuild`` steps a fresh environment through the
same episodes with the same actions and refills the buffer and memories. Nothing is accepted on
trust: ``check_here`` first refuses a machine whose CPU type, vector unit, package versions or
thread count differ from the packing one's; each replayed episode must match its logged return,
bonus and novelty counts; the rebuilt contents must match the digest; and two TD3 updates on a
fixed batch (one of the actor) must give the packed networks' fingerprint, so the torch kernels that continue the
run are the ones that began it. A failure is an error naming what differs, never a run that
silently continues from other numbers.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import io
import lzma
import pickle
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from eecl_lite import checkpoints
from eecl_lite import run_folder as rf
from eecl_lite import method as method_registry
from eecl_lite.config import RunConfig
from eecl_lite.envs import episode_seed
from eecl_lite.replay_buffer import Batch, ReplayBuffer
from eecl_lite.td3 import TD3
from eecl_lite.transition import Transition

__all__ = ["RECORD", "VERSION", "RebuildMismatch", "exists", "pack", "write", "read", "check_here", "rebuild", "digest",
           "torch_fingerprint", "pack_store"]  # fmt: skip

#: The portable checkpoint's file in a run folder.
RECORD = rf.RESUME
#: Bumped when the record's layout changes; older records are refused by name.
VERSION = 1
#: The parts of a full checkpoint that ``rebuild`` recomputes instead of storing.
_REBUILT = ("buffer", "novelty", "probes")
#: What a record's numbers depend on besides its own contents (``check_here`` compares them).
_PACKAGES = ("torch", "numpy", "gymnasium", "robosuite", "mujoco", "scipy")


class RebuildMismatch(RuntimeError):
    """Stepping the environment again did not reproduce the packed run."""


def exists(run_dir: Path) -> bool:
    return (Path(run_dir) / RECORD).is_file()


# -- what makes two runs the same ------------------------------------------------------------
def digest(buffer: Mapping[str, Any], novelty: Sequence[Mapping[str, Any]], probes: Mapping[str, Mapping[str, Any]]) -> str:
    """SHA-256 of the state dicts of a replay buffer and of the bonus and probe memories."""
    h = hashlib.sha256()
    _feed(h, {"buffer": dict(buffer), "novelty": list(novelty), "probes": dict(probes)})
    return h.hexdigest()


def _feed(h: Any, value: Any) -> None:
    """Hash ``value`` by structure, dtype, shape and bytes, so equal digests mean equal contents."""
    if isinstance(value, Mapping):
        h.update(b"{")
        for key in sorted(value, key=repr):
            h.update(repr(key).encode())
            _feed(h, value[key])
        h.update(b"}")
    elif isinstance(value, (list, tuple)):
        h.update(f"[{len(value)}".encode())
        for item in value:
            _feed(h, item)
    elif isinstance(value, (np.ndarray, torch.Tensor)):
        a = np.ascontiguousarray(value.detach().numpy() if isinstance(value, torch.Tensor) else value)
        if a.dtype == object:
            raise TypeError("cannot digest an object array (its bytes are pointers)")
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(memoryview(a).cast("B"))
    elif isinstance(value, (bool, int, float, str, np.generic)) or value is None:
        h.update(f"{type(value).__name__}:{value!r}".encode())
    else:
        raise TypeError(f"cannot digest a {type(value).__name__}")


def torch_fingerprint(agent: Mapping[str, Any], config: RunConfig, buffer: Mapping[str, Any]) -> str:
    """SHA-256 of the networks after ``policy_freq`` TD3 updates (one of them the actor's) from the state
    ``agent`` on a fixed batch of ``buffer``: which float kernels this machine's torch runs on
    the run's shapes (another vector unit may round differently). Touches no random stream."""
    state_dim, action_dim = buffer["state"].shape[1], buffer["action"].shape[1]
    idx = np.random.default_rng(0).integers(0, int(buffer["size"]), size=config.td3.batch_size)
    batch = Batch(*(torch.from_numpy(np.ascontiguousarray(buffer[k][idx])) for k in ("state", "action", "reward", "next_state", "not_done")))
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(config.torch_threads)
        with torch.random.fork_rng():
            torch.manual_seed(0)
            probe = TD3(state_dim, -np.ones(action_dim, np.float32), np.ones(action_dim, np.float32), config.td3)
            probe.load_state_dict(copy.deepcopy(dict(agent)))
            for _ in range(config.td3.policy_freq):  # one actor update among them
                probe.update(batch)
    finally:
        torch.set_num_threads(threads)
    h = hashlib.sha256()
    _feed(h, {**probe.actor.state_dict(), **{f"critic.{k}": v for k, v in probe.critic.state_dict().items()}})
    return h.hexdigest()


def _machine() -> dict[str, Any]:
    """What, besides the record, decides the numbers a run continues with here."""
    versions = rf.package_versions()  # not provenance(): that asks git, which a record does not depend on
    return {"cpu_type": rf.cpu_type(), "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "versions": {k: versions.get(k) for k in _PACKAGES}}  # fmt: skip


# -- packing ----------------------------------------------------------------------------------
def pack(state: Mapping[str, Any]) -> dict[str, Any]:
    """The portable checkpoint of full checkpoint ``state``.

    :raises ValueError: the checkpoint does not name its run, its buffer has wrapped (the oldest
        transitions, needed to replay the first episodes, are gone), or it is not at an episode end.
    """
    t, buffer = int(state["t"]), state["buffer"]
    if not isinstance(state.get("meta"), dict) or "run_id" not in state["meta"]:
        raise ValueError("the checkpoint does not name its run (written by a version without meta): it cannot be packed")
    lengths = [int(row["length"]) for row in state["episodes"]]
    if int(buffer["size"]) != t:
        raise ValueError(f"the replay buffer holds {buffer['size']:,} of the run's {t:,} transitions (it wrapped): "
                         "its first episodes cannot be replayed, so it cannot be packed")  # fmt: skip
    if len(lengths) != int(state["episode"]) or sum(lengths) != t:
        raise ValueError(f"the checkpoint logs {len(lengths)} episodes of {sum(lengths):,} steps for a run at episode "
                         f"{state['episode']}, step {t:,}: it is not at an episode end and cannot be packed")  # fmt: skip
    config = RunConfig.from_dict(state["meta"]["config"])
    if not method_registry.get(config.method).rebuildable:
        raise ValueError(f"method {config.method}'s bonus learns, so replaying actions cannot rebuild it: a run of it is not packed "
                         "(finish it where it trains)")  # fmt: skip
    record = {k: v for k, v in state.items() if k not in _REBUILT}
    record["portable"] = {
        "version": VERSION, "actions": np.ascontiguousarray(buffer["action"][:t]), "lengths": lengths,
        "digest": digest(buffer, state["novelty"], state.get("probes", {})),
        "torch_fingerprint": torch_fingerprint(state["agent"], config, buffer) if t else None,
        "machine": _machine(), "packed": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }  # fmt: skip
    return record


def write(run_dir: Path, record: Mapping[str, Any]) -> Path:
    """Write ``record`` as ``run_dir/resume.pt`` (xz-compressed), atomically."""
    raw = io.BytesIO()
    torch.save(dict(record), raw)
    path = Path(run_dir) / RECORD
    rf.atomic_write(path, lzma.compress(raw.getbuffer(), preset=6))
    return path


def _safe_globals() -> list[Any]:
    """What a record may contain besides tensors and plain Python: numpy arrays, scalars, dtypes."""
    dtypes = {type(np.dtype(c)) for c in np.typecodes["All"] if c not in "OMmV"}
    return [np.core.multiarray._reconstruct, np.core.multiarray.scalar, np.ndarray, np.dtype, *dtypes]


def read(run_dir: Path) -> dict[str, Any]:
    """The portable checkpoint in ``run_dir``. It arrives through git, so it is unpickled with
    torch's ``weights_only`` loader: tensors, numpy arrays and plain Python only, no code.

    :raises ValueError: the file is damaged, holds anything else, or is of another version.
    """
    path = Path(run_dir) / RECORD
    try:
        with torch.serialization.safe_globals(_safe_globals()):
            record = torch.load(io.BytesIO(lzma.decompress(path.read_bytes())), weights_only=True, map_location="cpu")
        p = record["portable"]
        t, lengths, actions = int(record["t"]), [int(n) for n in p["lengths"]], p["actions"]
        meta_ok = isinstance(record["meta"]["run_id"], str) and isinstance(record["agent"], dict)
    except (lzma.LZMAError, EOFError, RuntimeError, pickle.UnpicklingError, KeyError, TypeError, AttributeError) as err:
        raise ValueError(f"{path} is damaged or not a portable checkpoint ({type(err).__name__}: {str(err)[:80]})") from err
    if p.get("version") != VERSION:
        raise ValueError(f"{path} is not a version-{VERSION} portable checkpoint (version {p.get('version')!r})")
    if not meta_ok or sum(lengths) != t or len(lengths) != int(record["episode"]) or getattr(actions, "shape", (None,))[0] != t:
        raise ValueError(f"{path} is inconsistent: {len(lengths)} episodes of {sum(lengths):,} steps and "
                         f"{getattr(actions, 'shape', ('no',))[0]} actions for a run at step {t:,}")  # fmt: skip
    return record


# -- unpacking ---------------------------------------------------------------------------------
def check_here(record: Mapping[str, Any], config: RunConfig) -> None:
    """Refuse, before any stepping, a record that cannot continue bit for bit on this machine.

    :raises ValueError: it belongs to another run, or the CPU type, vector unit, package versions
        or torch thread count differ from those it was packed with.
    """
    if record["meta"]["run_id"] != config.run_id():
        raise ValueError(f"it belongs to run {record['meta']['run_id']}, not {config.run_id()}")
    packed, here = record["portable"]["machine"], _machine()
    differ = [f"{k} {packed.get(k)!r} there, {here[k]!r} here" for k in ("cpu_type", "cpu_capability") if packed.get(k) != here[k]]
    differ += [f"{k} {v!r} there, {here['versions'].get(k)!r} here" for k, v in packed.get("versions", {}).items() if v != here["versions"].get(k)]
    started = record["meta"]["provenance"]["torch_threads"]
    if started != torch.get_num_threads():
        differ.append(f"torch threads {started} there, {torch.get_num_threads()} here (resume with --torch-threads {started})")
    if differ:
        raise ValueError("it was packed on a machine whose numbers may differ from this one's: " + "; ".join(differ))


def rebuild(record: Mapping[str, Any], env: Any, buffer: ReplayBuffer, novelty: Sequence[Any], probes: Mapping[str, Any],
            config: RunConfig, on_episode: Callable[[int], None] | None = None) -> dict[str, Any]:  # fmt: skip
    """The full checkpoint ``record`` was packed from, by replaying its actions in ``env``.

    ``buffer``, ``novelty`` and ``probes`` must be fresh (as a run builds them); they are filled
    by the training loop's own ``eecl_lite.transition.Transition``, so exactly as it filled them.

    :raises RebuildMismatch: an episode replayed differently from its log, or the rebuilt buffer,
        memories or networks' fingerprint differ from the packed ones.

    ``on_episode`` is called after each replayed episode with the steps replayed so far (a rebuild
    of a long run takes many minutes; the caller can say how far it is).
    """
    p = record["portable"]
    actions, t = p["actions"], 0
    if len(buffer) or any(m.n_novel for m in (*novelty, *probes.values())):
        raise ValueError("rebuild needs an empty buffer and fresh bonus and probe modules")
    transition = Transition(env, buffer, novelty, probes, config)  # the training loop's own transition
    for episode, (length, logged) in enumerate(zip(p["lengths"], record["episodes"])):
        obs, _ = env.reset(seed=episode_seed(config.seed, episode))
        env_return, bonus_sum = 0.0, 0.0
        probes_before = {k: m.n_novel for k, m in probes.items()}
        for _ in range(length):
            step = transition(obs, actions[t], t)
            env_return += step.reward
            bonus_sum += step.r_e
            obs, t = step.next_obs, t + 1
        replayed = {"env_return": env_return, "bonus_sum": bonus_sum, "n_novel": novelty[0].n_novel if novelty else 0,
                    **{k: m.n_novel - probes_before[k] for k, m in probes.items()}}  # fmt: skip
        wrong = [f"{k} {logged[k]!r} logged, {v!r} replayed" for k, v in replayed.items() if k in logged and logged[k] != v]
        if wrong:
            raise RebuildMismatch(f"episode {episode} (steps {t - length:,} to {t:,}) replayed differently from its log: {'; '.join(wrong)}")
        if on_episode is not None:
            on_episode(t)
    state = {k: v for k, v in record.items() if k != "portable"}
    state.update(buffer=buffer.state_dict(), novelty=[m.state_dict() for m in novelty],
                 probes={k: m.state_dict() for k, m in probes.items()})  # fmt: skip
    if digest(state["buffer"], state["novelty"], state["probes"]) != p["digest"]:
        raise RebuildMismatch(f"replaying the {t:,} packed actions matched every episode's log but not the packed buffer and memories")
    if t and torch_fingerprint(state["agent"], config, state["buffer"]) != p["torch_fingerprint"]:
        raise RebuildMismatch("torch here updates the run's networks to other bits than where it was packed (another vector unit or build)")
    return state


# -- a store at a time --------------------------------------------------------------------------
def pack_store(store: str | Path, checkpoint_root: str | Path | None = None, running: bool = False) -> tuple[list[tuple[str, int, int]], list[str]]:
    """Pack the newest checkpoint of every unfinished run of ``store`` that has one on this machine
    into its run folder: the paused runs, and with ``running`` also those training now (a record
    to commit mid-sitting, at their last checkpoint). A record already at that step, or newer, is
    kept (no new bytes to commit). Returns ``(run_id, step, bytes)`` per record written, and what
    could not be packed, run by run (the others are packed all the same)."""
    written, problems = [], []
    for run_dir in sorted(p for p in Path(store).iterdir() if p.is_dir()) if Path(store).is_dir() else []:
        if (run_dir / rf.RESULT).exists() or (run_dir / rf.FAILED).exists() or (rf.is_locked(run_dir) and not running):
            continue
        state, _, notes = checkpoints.load_latest(checkpoints.checkpoint_dir(store, run_dir.name, checkpoint_root))
        for note in notes:
            print(f"eecl_lite: {note}", file=sys.stderr)
        if state is None:
            continue
        try:
            packed = int(read(run_dir)["t"]) if exists(run_dir) else -1
        except ValueError:
            packed = -1  # a damaged record is replaced
        if packed >= int(state["t"]):
            if packed > int(state["t"]):
                print(f"eecl_lite: {run_dir.name}: its portable checkpoint (step {packed:,}) is newer than the checkpoint here "
                      f"(step {int(state['t']):,}); kept", file=sys.stderr)  # fmt: skip
            continue
        try:
            path = write(run_dir, pack(state))
        except (ValueError, TypeError, KeyError) as err:
            problems.append(f"{run_dir.name}: {err}")
            continue
        written.append((run_dir.name, int(state["t"]), path.stat().st_size))
    return written, problems


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.portable", description=__doc__.split("\n\n")[0])
    parser.add_argument("--store", required=True, help="the run store whose unfinished runs to pack, e.g. data/runs")
    parser.add_argument("--checkpoint-dir", default=None, help="checkpoint directory (default: $EECL_LITE_CHECKPOINTS or ~/.cache/eecl_lite/checkpoints)")
    parser.add_argument("--running", action="store_true", help="also pack the runs training now, at their last checkpoint")
    args = parser.parse_args(argv)
    written, problems = pack_store(args.store, args.checkpoint_dir, args.running)
    for run_id, step, size in written:
        print(f"{run_id}: packed at step {step:,} ({size / 2**20:.1f} MB)")
    for problem in problems:
        print(f"not packed: {problem}", file=sys.stderr)
    print(f"{len(written)} portable checkpoint(s) written into {args.store}; commit them with the logs")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
