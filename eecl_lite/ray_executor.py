"""Sweeps on Ray: each missing run is a Ray task, on this machine or on a cluster.

``python -m eecl_lite.experiments PROFILE --executor ray`` starts a local Ray instance (one CPU
per run), or joins a cluster with ``--address`` / ``RAY_ADDRESS``. A task trains its run in the
worker process (``train.train``, the same code as the local executor), so a worker that dies
takes its run with it; Ray then retries the task, which resumes from the run's last checkpoint
and ends with the logs an uninterrupted run writes. The store and the checkpoint directory must
be storage every node sees: on a multi-node cluster a node-local path is refused.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path

from eecl_lite import checkpoints
from eecl_lite import run_folder as rf
from eecl_lite.config import RunConfig

__all__ = ["ensure_ray", "check_shared", "LOCAL_FILESYSTEMS"]

#: Filesystems that only one machine sees.
LOCAL_FILESYSTEMS = frozenset({"ext2", "ext3", "ext4", "xfs", "btrfs", "tmpfs", "overlay", "zfs", "f2fs", "vfat"})


def _filesystem(path: Path) -> str:
    """The type of the filesystem holding ``path`` (Linux /proc/mounts; 'unknown' elsewhere)."""
    path, best, kind = path.resolve(), "", "unknown"
    try:
        for line in Path("/proc/mounts").read_text().splitlines():
            _, mount, fstype, *_ = line.split()
            if (str(path) == mount or str(path).startswith(mount.rstrip("/") + "/")) and len(mount) > len(best):
                best, kind = mount, fstype
    except OSError:
        pass
    return kind


def check_shared(paths: Sequence[Path], nodes: int) -> None:
    """Refuse node-local storage when the cluster has more than one node."""
    if nodes <= 1:
        return
    for path in paths:
        kind = _filesystem(path)
        if kind in LOCAL_FILESYSTEMS:
            raise RuntimeError(f"{path} is on a node-local {kind} filesystem, but the Ray cluster has {nodes} nodes: "
                               "put the store and the checkpoint directory (EECL_LITE_CHECKPOINTS) on shared storage")  # fmt: skip


def _train_task(config_dict: dict, store: str, stop_at: int | None, checkpoint_root: str, restart: bool = False) -> str:
    """One run, inside a Ray worker. A run another process holds is waited for, then resumed."""
    from eecl_lite.train import train

    config = RunConfig.from_dict(config_dict)
    while True:
        try:
            folder = train(config, store, progress=False, checkpoint_root=checkpoint_root, stop_at=stop_at, restart=restart)
            return "done" if (folder / rf.RESULT).exists() else "stopped"
        except rf.RunLocked:
            time.sleep(2.0)  # e.g. the process of a killed worker that has not exited yet


def ensure_ray(
    configs: Sequence[RunConfig],
    store: str | os.PathLike[str],
    address: str | None = None,
    stop_at: int | None = None,
    checkpoint_root: str | os.PathLike[str] | None = None,
    max_retries: int = 3,
    num_cpus: int | None = None,
    restart: bool = False,
) -> dict[str, str]:
    """Train every run of ``configs`` that ``store`` lacks as Ray tasks; returns run id -> outcome."""
    import ray

    store = Path(store).resolve()
    root = checkpoints.checkpoint_root(checkpoint_root).resolve()
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address or os.environ.get("RAY_ADDRESS"), num_cpus=num_cpus if not (address or os.environ.get("RAY_ADDRESS")) else None,
                 include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": {"EECL_LITE_CHECKPOINTS": str(root)}})  # fmt: skip
    try:
        check_shared([store, root], len([n for n in ray.nodes() if n.get("Alive")]))
        task = ray.remote(num_cpus=1, max_retries=max_retries)(_train_task)
        todo = [c for c in {c.run_id(): c for c in configs}.values() if not (store / c.run_id() / rf.RESULT).exists()]
        refs = {c.run_id(): task.remote(c.to_dict(), str(store), stop_at, str(root), restart) for c in todo}
        outcomes: dict[str, str] = {}
        for run_id, ref in refs.items():
            try:
                outcomes[run_id] = ray.get(ref)
            except Exception as err:  # the task failed max_retries + 1 times (or diverged)
                outcomes[run_id] = f"failed: {type(err).__name__}: {str(err).splitlines()[0][:200]}"
        return outcomes
    finally:
        if started_here:
            ray.shutdown()
