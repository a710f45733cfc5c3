"""The training loop of the paper's Algorithm 1, with evaluation and resumable checkpoints.

Methods (``RunConfig.method``; the modules are built by ``eecl_lite.bonus``):

* ``td3`` -- plain TD3; the stored reward is the environment reward r.
* ``eecl`` -- the paper (Section III-E): after each step the bonus of s' is computed and the
  stored reward is ``r + r_e(s')``.
* ``eecl-authors-code`` -- what the public code does: the bonus of the *current* state s from two
  modules, one with the configured knobs (0.75 / 0.997 by default) and one with 0.5 / 0.999, both
  added: ``r + r_e1(s) + r_e2(s)``.
* ``decay-only`` -- the control: ``r + r_max * gamma_e**t`` at every step t, no novelty test.

Every log keeps the environment reward and the bonus apart; evaluation returns are environment
reward only. Probe memories (``probe_thresholds``) measure novel-state discovery and pay nothing.

Checkpoints are taken at episode ends (``eecl_lite.checkpoints``) and every reset is seeded by
(seed, episode index), so a run that is killed and resumed computes exactly what an
uninterrupted run computes. The run's folder and its files are ``eecl_lite.run_folder``'s.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from eecl_lite import checkpoints, mechanism, portable
from eecl_lite import run_folder as rf
from eecl_lite.bonus import AUTHORS_SECOND_MODULE, bonus_modules, probe_modules
from eecl_lite.config import ConfigError, RunConfig
from eecl_lite.envs import episode_seed, run_env
from eecl_lite.replay_buffer import ReplayBuffer
from eecl_lite.run_record import EPISODE_COLUMNS, EVAL_COLUMNS, EVAL_EPISODE_COLUMNS, NoCheckpoint, RunRecord, guard_orphan_logs
from eecl_lite.td3 import TD3
from eecl_lite.transition import Diverged, Step, Transition

__all__ = [
    "train", "evaluate", "episode_seed", "EVAL_COLUMNS", "EVAL_EPISODE_COLUMNS", "EPISODE_COLUMNS", "AUTHORS_SECOND_MODULE",
    "Diverged", "StopRequest", "NoCheckpoint",
]  # fmt: skip


class StopRequest:
    """Set by a signal handler: the loop checkpoints at the next episode end and returns."""

    signal: int | None = None


def evaluate(agent: TD3, env: Any, seed: int, episodes: int,
             trace: list[tuple[np.ndarray, list[float]]] | None = None) -> tuple[dict[str, float], list[dict[str, Any]]]:  # fmt: skip
    """``episodes`` noise-free episodes, each reset from ``episode_seed(seed, j)``, so every
    evaluation of a run sees the same initial states: their summary and one row per episode.
    ``success_steps`` counts the steps robosuite's ``_check_success`` held; ``longest_success``
    is its longest unbroken streak (a momentary knock makes a short one). ``trace``, if given,
    receives each episode's initial observation and rewards (``eecl_lite.mechanism``)."""
    rows = []
    for j in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed, j))
        rewards: list[float] = []
        if trace is not None:
            trace.append((obs, rewards))
        ret, length, succ, streak, longest, done = 0.0, 0, 0, 0, 0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(agent.select_action(obs))
            rewards.append(float(reward))
            ret += float(reward)
            length += 1
            if info.get("is_success", False):
                succ, streak = succ + 1, streak + 1
                longest = max(longest, streak)
            else:
                streak = 0
            done = terminated or truncated
        rows.append({"episode": j, "return": ret, "length": length, "success_steps": succ, "longest_success": longest})
    returns = [r["return"] for r in rows]
    summary = {
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "success_rate": float(np.mean([r["success_steps"] > 0 for r in rows])),
        "length_mean": float(np.mean([r["length"] for r in rows])),
    }
    return summary, rows


def train(
    config: RunConfig,
    store: str | os.PathLike[str] = "data/scratch",
    progress: bool | None = None,
    checkpoint_root: str | os.PathLike[str] | None = None,
    stop_at: int | None = None,
    restart: bool = False,
) -> Path:
    """Train one run into ``store/<run_id>``, resuming its newest good checkpoint if there is one.

    A finished run (its ``result.json`` exists) is not trained again. Returns the run folder;
    it has ``result.json`` when the run finished, and lacks it when training stopped early at a
    checkpoint (``stop_at`` reached, the store's pause file, a signal).

    :param config: the run; its ``run_id()`` names the folder.
    :param store: folder holding run folders.
    :param progress: show a tqdm bar with steps/s (default: when stderr is a terminal).
    :param checkpoint_root: where checkpoints live (default: ``checkpoints.checkpoint_root()``).
    :param stop_at: stop at the first episode end at or after this step, with a checkpoint.
    :param restart: train from step 0 a run whose logs no checkpoint can continue (the old logs
        are moved to ``<run>/before-restart/``); without it such a run raises ``NoCheckpoint``.
    :raises Diverged: training produced a non-finite number; ``failed.json`` records it.
    """
    run_dir = Path(store) / config.run_id()
    if (run_dir / rf.RESULT).exists():
        return run_dir
    if (run_dir / rf.FAILED).exists():
        raise Diverged(f"run {run_dir.name} failed before ({run_dir / rf.FAILED}); retry it with --retry-failed")
    # Build everything that can fail on bad input before writing anything.
    # The evaluation env is built like the training one, cube included; only its episodes differ.
    env, eval_env = run_env(config), run_env(config)
    _check_memory(config, int(np.prod(env.observation_space.shape)), int(np.prod(env.action_space.shape)))
    if Path(store).exists() and not Path(store).is_dir():
        raise NotADirectoryError(20, "the run store is a file, not a folder", str(store))
    ckpt_dir = checkpoints.checkpoint_dir(store, config.run_id(), checkpoint_root)
    threads = torch.get_num_threads()
    created = not run_dir.exists()
    try:
        # One BLAS thread and the config's torch threads, whatever imported numpy first.
        with threadpool_limits(limits=1, user_api="blas"):
            torch.set_num_threads(config.torch_threads)
            run_dir.mkdir(parents=True, exist_ok=True)
            with rf.exclusive(run_dir):
                if not (run_dir / rf.RESULT).exists():  # else finished by another process meanwhile
                    for stale in run_dir.glob("*.tmp"):  # left by a process killed mid-write
                        stale.unlink()
                    run = _Run(config, run_dir, ckpt_dir, env, eval_env, restart)
                    try:
                        run.loop(progress if progress is not None else sys.stderr.isatty(), stop_at, Path(store) / rf.PAUSE_FILE)
                    except Diverged as err:
                        run.record.fail(str(err), run.t)
                        raise
    except BaseException:
        if created and run_dir.is_dir() and {p.name for p in run_dir.iterdir()} <= {rf.LOCK}:
            shutil.rmtree(run_dir, ignore_errors=True)  # failed before writing anything: leave no debris
        raise
    finally:
        torch.set_num_threads(threads)
        env.close()
        eval_env.close()
    return run_dir


class _Run:
    """The learner of one run (agent, replay buffer, bonus and probe memories, random streams)
    and the loop that trains it; what the run leaves behind is its ``record`` (``eecl_lite.run_record``)."""

    def __init__(self, config: RunConfig, run_dir: Path, ckpt_dir: Path, env: Any, eval_env: Any, restart: bool = False) -> None:
        self.config, self.run_dir, self.ckpt_dir, self.env, self.eval_env = config, run_dir, ckpt_dir, env, eval_env
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        state_dim = int(np.prod(env.observation_space.shape))
        low, high = env.action_space.low, env.action_space.high
        self.agent = TD3(state_dim, low, high, config.td3)
        self._fresh_modules()
        self.record = RunRecord(config, run_dir, ckpt_dir, list(self.probes))
        self.t = 0  # environment steps taken
        self.episode = 0
        self._resume(restart)

    def _fresh_modules(self) -> None:
        """An empty replay buffer, bonus and probe memories, as a run starts with them."""
        state_dim, action_dim = int(np.prod(self.env.observation_space.shape)), len(self.env.action_space.low)
        # A buffer larger than the budget never wraps, so its unused tail is not allocated.
        self.buffer = ReplayBuffer(state_dim, action_dim, min(self.config.td3.buffer_size, self.config.total_steps))
        self.novelty = bonus_modules(self.config, state_dim)
        self.probes = probe_modules(self.config, state_dim)
        self.transition = Transition(self.env, self.buffer, self.novelty, self.probes, self.config)

    # -- the loop: Algorithm 1 -------------------------------------------------------------
    def step(self, obs: np.ndarray, lap: _Laps) -> tuple[Step, dict[str, float] | None]:
        """Algorithm 1's lines 3-8 at step t, from state ``obs``: act, take the transition, learn.
        Returns the transition and the update's losses (None when nothing, or only the critics, learned)."""
        td3 = self.config.td3
        if self.t < td3.start_steps:  # line 3: a random action in the warm-up,
            action = self._warmup_action()
        else:  # then the policy's, with exploration noise (eq-explore)
            action = self.agent.explore(obs, self.rng)
            _check_finite(action, "action", self.t)
        lap("act")
        step = self.transition(obs, action, self.t, lap)  # line 4: step; store (s, a, r + r_e, s', done)
        if self.config.state_sample_every and self.t % self.config.state_sample_every == 0:
            self.record.states.append(obs.astype(np.float16))  # a log of visited states; changes nothing
        self.t += 1
        out = None
        if td3.learns_at(self.t):
            batch = self.buffer.sample(td3.batch_size, self.rng)  # line 5
            lap("sample")
            out = self.agent.update(batch)  # lines 6-8: the target, both critics, every d-th the actor and targets
            if out is not None:
                _check_finite(np.array([out["critic_loss"], out["actor_loss"]]), "loss", self.t)
            lap("update")
            self.transition.learn(batch)  # a bonus that learns (RND) learns from the same batch
            lap("bonus")
        return step, out

    def run_episode(self, lap: _Laps, bar: Any) -> dict[str, Any] | None:
        """One training episode from its seeded reset, evaluating on schedule: its log row, or
        None when the budget ended mid-episode (a partial episode is not logged)."""
        cfg = self.config
        obs, _ = self.env.reset(seed=episode_seed(cfg.seed, self.episode))
        env_return, bonus_sum, length, success, done = 0.0, 0.0, 0, False, False
        n_novel_before = self.transition.n_novel()
        probes_before = {k: p.n_novel for k, p in self.probes.items()}
        losses: list[dict[str, float]] = []
        while not done and self.t < cfg.total_steps:
            lap.start()
            step, out = self.step(obs, lap)
            if out is not None:
                losses.append(out)
            env_return += step.reward
            bonus_sum += step.r_e
            length += 1
            success = success or bool(step.info.get("is_success", False))
            done = step.terminated or step.truncated
            obs = step.next_obs
            if cfg.evaluates_at(self.t):
                self._evaluate()
            if bar is not None:
                bar.update(1)
        if not done:
            return None
        row = {
            "episode": self.episode, "step": self.t, "length": length, "env_return": env_return,
            "bonus_sum": bonus_sum, "novel_states": self.transition.n_novel() - n_novel_before, "n_novel": self.transition.n_novel(),
            "success": int(success),
            "critic_loss": float(np.mean([x["critic_loss"] for x in losses])) if losses else math.nan,
            "actor_loss": float(np.mean([x["actor_loss"] for x in losses])) if losses else math.nan,
        }  # fmt: skip
        row.update({k: p.n_novel - probes_before[k] for k, p in self.probes.items()})
        return row

    def loop(self, progress: bool, stop_at: int | None, pause_file: Path) -> None:
        """Episodes until the budget, with a checkpoint at an episode end every ``checkpoint_every``
        steps; stops early, checkpointed, at ``stop_at``, on a signal or when ``pause_file`` exists."""
        cfg, clock = self.config, time.perf_counter
        lap = _Laps(self.record.timers, clock)
        start = clock() - self.record.wall
        sitting = (clock(), self.t)
        bar = _progress_bar(cfg, self.t, progress)
        if self.t == 0:
            self._evaluate()
        while self.t < cfg.total_steps:
            row = self.run_episode(lap, bar)
            if row is None:
                break  # the budget ended mid-episode
            self.record.episodes.append(row)
            self.episode += 1
            if bar is not None:
                bar.set_postfix(ret=f"{row['env_return']:.1f}", refresh=False)
            self.record.status(self.t, sitting, clock())
            if self.t >= cfg.total_steps:
                break
            stop = (stop_at is not None and self.t >= stop_at) or StopRequest.signal is not None or pause_file.exists()
            if stop or self.t - self.record.last_checkpoint >= cfg.checkpoint_every:
                self.record.wall = clock() - start
                if self.record.last_checkpoint != self.t:
                    self._save()
                if stop:
                    if bar is not None:
                        bar.close()
                    return
        if self.record.evals[-1]["step"] != self.t:  # the budget is not a multiple of eval_every
            self._evaluate()
        if bar is not None:
            bar.close()
        self.record.finish(self.t, self.episode, self.agent.actor, self.transition.n_novel(), clock() - start)

    def _warmup_action(self) -> np.ndarray:
        """A warm-up action: uniform over the bounds, or (``start_action_std``) Gaussian around their centre."""
        agent, std = self.agent, self.config.td3.start_action_std
        if std == 0:
            return self.rng.uniform(agent.action_low, agent.action_high).astype(np.float32)
        centre, half = (agent.action_high + agent.action_low) / 2, (agent.action_high - agent.action_low) / 2
        return np.clip(centre + self.rng.normal(0.0, std, size=agent.action_dim) * half, agent.action_low, agent.action_high).astype(np.float32)

    def _evaluate(self) -> None:
        t0 = time.perf_counter()
        cfg = self.config
        trace: list[tuple[np.ndarray, list[float]]] | None = [] if self.t in cfg.mechanism_at else None
        summary, rows = evaluate(self.agent, self.eval_env, cfg.seed + 100, cfg.eval_episodes, trace)
        self.record.timers["eval"] += time.perf_counter() - t0
        self.record.add_evaluation(self.t, summary, rows)
        if trace is not None:
            self.record.add_mechanism(mechanism.q_probe_rows(self.agent, trace, cfg.td3.discount, self.t),
                                      mechanism.dead_unit_rows(self.agent, self.buffer, self.t, cfg.seed))

    # -- checkpoints: the learner's state beside the record's ------------------------------
    def _save(self) -> None:
        for name, p in [*self.agent.actor.named_parameters(), *self.agent.critic.named_parameters()]:
            _check_finite(p.detach().numpy(), f"parameter {name}", self.t)
        self.record.save({
            "t": self.t, "episode": self.episode, "agent": self.agent.state_dict(), "buffer": self.buffer.state_dict(),
            "novelty": [m.state_dict() for m in self.novelty], "probes": {k: p.state_dict() for k, p in self.probes.items()},
            "rng": self.rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
        }, self.t)  # fmt: skip

    def _load(self, state: dict[str, Any]) -> None:
        self.record.load(state, int(state["t"]))  # first: it refuses a thread count the run did not start with
        self.t, self.episode = state["t"], state["episode"]
        self.agent.load_state_dict(state["agent"])
        self.buffer.load_state_dict(state["buffer"])
        for module, d in zip(self.novelty, state["novelty"]):
            module.load_state_dict(d)
        for name, d in state.get("probes", {}).items():
            self.probes[name].load_state_dict(d)
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])

    def _resume(self, restart: bool) -> None:
        """Continue from the newest good checkpoint here, or from the run folder's portable one
        (rebuilt) when it is further on; else begin the run, unless that would overwrite logs."""
        checkpoints.adopt_legacy(self.run_dir, self.ckpt_dir)
        state, _, notes = checkpoints.load_latest(self.ckpt_dir)
        rebuilt: dict[str, Any] = {}  # set when this sitting began by rebuilding a portable checkpoint
        if portable.exists(self.run_dir):
            rebuilt = self._unpack(restart, None if state is None else int(state["t"]))
            if rebuilt:
                state, _, more = checkpoints.load_latest(self.ckpt_dir)
                notes += more
        if state is None and notes:  # said only now: a rebuilt portable checkpoint would have saved the run
            notes.append("no readable checkpoint is left: the run restarts from step 0")
        for note in notes:
            print(f"eecl_lite: {note}", file=sys.stderr)
        if state is not None:
            self._load(state)
        else:
            guard_orphan_logs(self.config, self.run_dir, self.ckpt_dir, restart or bool(notes))  # every checkpoint damaged: restart, as the note says
            self.record.begin()
        self.record.add_sitting(self.t, rebuilt)

    def _unpack(self, restart: bool, local_step: int | None) -> dict[str, Any]:
        """Turn the run folder's portable checkpoint into a full one in the checkpoint directory
        (``eecl_lite.portable``) when no checkpoint here is as far on (``local_step``); True when
        it did, how (for the sitting's entry), else an empty dict. Another machine paused this
        run, and its cache is gone."""
        record_path = self.run_dir / portable.RECORD
        try:
            record = portable.read(self.run_dir)
            t = int(record["t"])
            if local_step is not None and local_step >= t:
                return {}  # the checkpoint here continues the run as far or further
            portable.check_here(record, self.config)
            print(f"eecl_lite: rebuilding {self.run_dir.name}'s checkpoint at step {t:,} from {portable.RECORD} "
                  "(stepping the environment through its episodes again)", file=sys.stderr)  # fmt: skip
            began = time.perf_counter()
            state = portable.rebuild(record, self.env, self.buffer, self.novelty, self.probes, self.config,
                                     on_episode=lambda n: self.record.status(n, (began, 0), time.perf_counter(), rebuilding=(n, t)))  # fmt: skip
        except (ValueError, portable.RebuildMismatch) as err:
            if not restart:
                then = (f"to drop it and resume from the checkpoint here at step {local_step:,}" if local_step is not None
                        else "to train it from step 0 (its logs are moved to before-restart/)")  # fmt: skip
                raise NoCheckpoint(f"run {self.run_dir.name} cannot resume from its portable checkpoint {record_path}: {err}. "
                                   f"Rerun with --restart {then}") from err  # fmt: skip
            if local_step is not None:  # git still has the record; the checkpoint here carries on
                record_path.unlink()
                print(f"eecl_lite: {record_path}: {err}; removed, resuming from the checkpoint here at step {local_step:,}", file=sys.stderr)
            else:
                aside = rf.set_aside(self.run_dir)  # the record goes with the logs it belongs to
                print(f"eecl_lite: {record_path}: {err}; restarting {self.run_dir.name} from step 0, its earlier logs and "
                      f"{portable.RECORD} are in {aside}", file=sys.stderr)  # fmt: skip
            return {}
        finally:  # a rebuild that began leaves filled modules; fresh ones for whatever comes next
            self._fresh_modules()
        checkpoints.save(state, self.ckpt_dir, t)
        # to the millisecond: a small run rebuilds in well under 0.1 s, which one decimal recorded as 0.0
        return {"rebuilt_from_portable_at": t, "rebuild_s": round(time.perf_counter() - began, 3)}


# -- helpers ---------------------------------------------------------------------------
class _Laps:
    """Adds the time since the last lap to a named timer: ``lap.start()``, then ``lap("env")``..."""

    def __init__(self, timers: dict[str, float], clock: Any) -> None:
        self.timers, self.clock, self.last = timers, clock, clock()

    def start(self) -> None:
        self.last = self.clock()

    def __call__(self, part: str) -> None:
        now = self.clock()
        self.timers[part] += now - self.last
        self.last = now


def _check_memory(config: RunConfig, state_dim: int, action_dim: int) -> None:
    """Refuse a run whose replay buffer (filled, plus its copy in a checkpoint) cannot fit."""
    rows = min(config.td3.buffer_size, config.total_steps)
    need = 2 * rows * (2 * state_dim + action_dim + 2) * 4
    available = _available_memory()
    if available is not None and need > available:
        raise ConfigError(f"buffer_size: {rows:,} transitions need {need / 2**30:.1f} GiB with their checkpoint copy, "
                          f"{available / 2**30:.1f} GiB of memory is available")  # fmt: skip


def _available_memory() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _check_finite(x: np.ndarray, what: str, step: int) -> None:
    if not np.isfinite(x).all():
        raise Diverged(f"{what} is not finite at step {step}")


def _progress_bar(config: RunConfig, initial: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=config.total_steps, initial=initial, unit="step", desc=config.run_id(), dynamic_ncols=True)
