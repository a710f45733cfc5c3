"""A run's record: what it leaves in its folder (logs, cost, sittings) and how a checkpoint
carries them (``save``, ``load``, ``finish``).

The training loop (``eecl_lite.train``) owns the learner (agent, replay buffer, bonus and
probe memories, random streams); this module owns everything a reader of the run folder sees.
A checkpoint is the two side by side: ``RunRecord.state()`` plus the learner's state, under
the keys ``checkpoints`` has always saved, so every existing checkpoint still resumes.
The file names are ``eecl_lite.run_folder``'s.
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from eecl_lite import checkpoints, mechanism, portable
from eecl_lite import run_folder as rf
from eecl_lite.config import ConfigError, RunConfig
from eecl_lite.video import save_policy

__all__ = ["RunRecord", "NoCheckpoint", "EVAL_COLUMNS", "EVAL_EPISODE_COLUMNS", "EPISODE_COLUMNS", "TIMERS", "guard_orphan_logs"]

EVAL_COLUMNS = ["step", "return_mean", "return_std", "success_rate", "length_mean"]
#: One row per evaluation episode: enough to define success any way after the fact.
EVAL_EPISODE_COLUMNS = ["step", "episode", "return", "length", "success_steps", "longest_success"]
EPISODE_COLUMNS = [
    "episode", "step", "length", "env_return", "bonus_sum", "novel_states", "n_novel", "success",
    "critic_loss", "actor_loss",
]  # fmt: skip
#: Where a run's time goes (``result.json``'s ``time_s``); "bonus" is scoring, probing and learning bonuses.
TIMERS = ("env", "act", "sample", "update", "bonus", "eval")


class NoCheckpoint(RuntimeError):
    """The run folder holds logs that no checkpoint can continue; restarting would overwrite them."""


class RunRecord:
    """The logs of one run as they grow, its cost (wall seconds, phase timers) and its sittings
    (one entry per process that trained it), with the files that hold them."""

    def __init__(self, config: RunConfig, run_dir: Path, ckpt_dir: Path, probe_columns: list[str]) -> None:
        self.config, self.run_dir, self.ckpt_dir = config, run_dir, ckpt_dir
        self.episode_columns = EPISODE_COLUMNS + probe_columns
        self.evals: list[dict[str, Any]] = []
        self.eval_episodes: list[dict[str, Any]] = []
        self.episodes: list[dict[str, Any]] = []
        self.states: list[np.ndarray] = []  # the visited-state sample, float16
        self.q_probe: list[dict[str, Any]] = []  # the mechanism logs (eecl_lite.mechanism)
        self.dead_units: list[dict[str, Any]] = []
        self.wall = 0.0  # training seconds before this process (resumed runs)
        self.timers = dict.fromkeys(TIMERS, 0.0)
        self.sittings: list[dict[str, Any]] = []
        self.meta: dict[str, Any] = {}
        self.last_checkpoint = 0

    # -- a run's beginning -------------------------------------------------------------
    def begin(self) -> None:
        """A new run: ``config.json`` with the command that reruns it and its provenance."""
        config = self.config
        self.meta = {
            "run_id": config.run_id(), "command": " ".join(["python -m eecl_lite train", *config.to_argv()]),
            "config": config.to_dict(), "algorithm_version": rf.ALGORITHM_VERSION, "provenance": rf.provenance(),
        }  # fmt: skip
        rf.write_json(self.run_dir / rf.CONFIG, self.meta)

    def add_sitting(self, t: int, rebuilt: dict[str, Any]) -> None:
        """This process trains the run from step ``t`` (``rebuilt``: how its checkpoint was rebuilt, if it was)."""
        prov = rf.provenance()
        self.sittings.append({"from_step": t, "started": prov["started"], "git_commit": prov["git_commit"],
                              "git_dirty": prov["git_dirty"], "env_backend": self.config.env_backend, "machine": prov["machine"],
                              "cpu_type": prov["cpu_type"], **rebuilt})  # fmt: skip

    # -- logs as they grow ---------------------------------------------------------------
    def add_evaluation(self, t: int, summary: dict[str, float], rows: list[dict[str, Any]]) -> None:
        """An evaluation at step ``t``, written at once so it is visible while the run trains."""
        self.evals.append({"step": t, **summary})
        self.eval_episodes += [{"step": t, **r} for r in rows]
        rf.write_csv(self.run_dir / rf.EVALS, self.evals, EVAL_COLUMNS)
        rf.write_csv(self.run_dir / rf.EVAL_EPISODES, self.eval_episodes, EVAL_EPISODE_COLUMNS)

    def add_mechanism(self, q_probe: list[dict[str, Any]], dead_units: list[dict[str, Any]]) -> None:
        self.q_probe += q_probe
        self.dead_units += dead_units
        self._write_mechanism()

    def _write_mechanism(self) -> None:
        rf.write_csv(self.run_dir / rf.Q_PROBE, self.q_probe, mechanism.Q_PROBE_COLUMNS)
        rf.write_csv(self.run_dir / rf.DEAD_UNITS, self.dead_units, mechanism.DEAD_UNIT_COLUMNS)

    def write_logs(self) -> None:
        rf.write_csv(self.run_dir / rf.EPISODES, self.episodes, self.episode_columns)
        rf.write_csv(self.run_dir / rf.EVALS, self.evals, EVAL_COLUMNS)
        rf.write_csv(self.run_dir / rf.EVAL_EPISODES, self.eval_episodes, EVAL_EPISODE_COLUMNS)
        if self.config.state_sample_every:
            rf.atomic_write(self.run_dir / rf.STATES, _npy_bytes(np.asarray(self.states, dtype=np.float16).reshape(len(self.states), -1)))
        if self.config.mechanism_at:
            self._write_mechanism()

    def status(self, step: int, sitting: tuple[float, int], now: float, rebuilding: tuple[int, int] | None = None) -> None:
        """Where the run stands, for the sweep's status view (not a log: it has wall-clock times).
        ``sitting``: (clock, step) when this process began; ``rebuilding``: (steps replayed, of
        how many) while a portable checkpoint is rebuilt."""
        elapsed = now - sitting[0]
        status = {"step": step, "total_steps": self.config.total_steps, "updated": time.time(),
                  "steps_per_s": (step - sitting[1]) / elapsed if elapsed > 0 else None, "pid": os.getpid()}  # fmt: skip
        if rebuilding is not None:
            status["rebuilding_to"] = rebuilding[1]
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.ckpt_dir / (rf.STATUS + ".tmp")
        tmp.write_text(json.dumps(status))
        os.replace(tmp, self.ckpt_dir / rf.STATUS)  # readers never see half a file

    # -- checkpoints ---------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """The record's part of a checkpoint."""
        return {
            "wall": self.wall, "timers": self.timers, "evals": self.evals, "eval_episodes": self.eval_episodes,
            "episodes": self.episodes, "states": self.states, "q_probe": self.q_probe, "dead_units": self.dead_units,
            "meta": self.meta, "sittings": self.sittings,
        }  # fmt: skip

    def save(self, learner: dict[str, Any], t: int) -> None:
        """A checkpoint at step ``t``: the logs first, then the learner's state with the record's."""
        self.write_logs()
        checkpoints.save({**learner, **self.state()}, self.ckpt_dir, t)
        # after the checkpoint: the cost it states is never ahead of a state that can resume
        rf.write_json(self.run_dir / rf.PROGRESS, {"step": t, "wall_s": self.wall, "time_s": self.timers, "sittings": self.sittings})
        self.last_checkpoint = t

    def load(self, state: dict[str, Any], t: int) -> None:
        """The record's part of checkpoint ``state`` (at step ``t``); the run folder's logs are
        rewritten to it, since rows logged after the checkpoint belong to work about to be redone."""
        self.meta = state.get("meta") or json.loads((self.run_dir / rf.CONFIG).read_text())
        started = self.meta["provenance"]["torch_threads"]
        if started != torch.get_num_threads():
            # Float reductions depend on the thread count; a resumed run must continue bit for bit.
            raise ConfigError(f"torch_threads: run {self.run_dir.name} was started with {started} torch thread(s); "
                              f"resume it with --torch-threads {started}, not {torch.get_num_threads()}")  # fmt: skip
        self.wall = state["wall"]
        self.timers.update({("bonus" if k == "eecl" else k): v for k, v in state["timers"].items()})  # "eecl": the bonus timer's old name
        self.evals, self.episodes = state["evals"], state["episodes"]
        self.eval_episodes, self.states = state.get("eval_episodes", []), state.get("states", [])
        self.q_probe, self.dead_units = state.get("q_probe", []), state.get("dead_units", [])
        self.sittings = state.get("sittings", [{"from_step": 0, "note": "sittings before this one were not recorded"}])
        self.last_checkpoint = t
        try:
            json.loads((self.run_dir / rf.CONFIG).read_text())
        except (OSError, ValueError):  # missing (a fresh clone) or garbled: the checkpoint carries it
            print(f"eecl_lite: {self.run_dir / rf.CONFIG} was missing or unreadable; restored from the checkpoint", file=sys.stderr)
            rf.write_json(self.run_dir / rf.CONFIG, self.meta)
        self.write_logs()

    # -- a run's end ---------------------------------------------------------------------
    def finish(self, t: int, episode: int, actor: torch.nn.Module, n_novel: int, wall: float) -> None:
        """The finished run: its logs, its final actor (exact, and small enough to commit) and
        ``result.json`` with the hash of every log; its checkpoints are no longer needed."""
        self.write_logs()
        (self.run_dir / rf.PROGRESS).unlink(missing_ok=True)  # result.json below says it all
        rf.atomic_write(self.run_dir / rf.POLICY_PT, lambda fh: torch.save(actor.state_dict(), fh))
        save_policy(actor, self.run_dir)  # small enough to commit: videos without retraining
        last = self.evals[-1]
        rf.write_json(self.run_dir / rf.RESULT, {
            "run_id": self.config.run_id(), "steps": t, "episodes": episode,
            "final_return_mean": last["return_mean"], "final_success_rate": last["success_rate"],
            "wall_s": wall, "steps_per_s": t / wall if wall > 0 else math.nan,
            "time_s": self.timers, "n_novel": n_novel, "log_sha256": rf.log_hashes(self.run_dir),
            "algorithm_version": self.meta.get("algorithm_version", 1), "sittings": self.sittings,
        })  # fmt: skip
        checkpoints.discard(self.ckpt_dir)
        (self.run_dir / portable.RECORD).unlink(missing_ok=True)  # the finished run needs no resuming

    def fail(self, why: str, t: int) -> None:
        """``failed.json``: the run diverged at step ``t``; its last finite evaluation, if any."""
        finite = [e for e in self.evals if math.isfinite(e["return_mean"])]
        rf.write_json(self.run_dir / rf.FAILED, {"why": why, "step": t, "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                                 "last_finite_eval": finite[-1] if finite else None})  # fmt: skip


def guard_orphan_logs(config: RunConfig, run_dir: Path, ckpt_dir: Path, restart: bool) -> None:
    """Logs without a checkpoint (another machine's run, a cleared cache) are not overwritten
    silently (``run_folder.orphan_step`` says when nothing would be lost)."""
    last = rf.orphan_step(run_dir, config.checkpoint_every)
    if last == 0:
        return
    if not restart:
        raise NoCheckpoint(f"run {run_dir.name} has logs up to step {last:,} but no checkpoint in {ckpt_dir}; it cannot resume here. "
                           "Rerun with --restart to train it from step 0 (its logs are moved to before-restart/)")  # fmt: skip
    aside = rf.set_aside(run_dir)
    print(f"eecl_lite: restarting {run_dir.name} from step 0; its earlier logs (to step {last:,}) are in {aside}", file=sys.stderr)


def _npy_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array)
    return buf.getvalue()
