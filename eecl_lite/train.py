"""The training loop of the paper's Algorithm, with evaluation, logs and resumable checkpoints.

Methods (``RunConfig.method``):

* ``td3`` -- plain TD3; the stored reward is the environment reward r.
* ``eecl`` -- the paper (Section III-E): after each step the bonus of s' is computed and the
  stored reward is ``r + r_e(s')``.
* ``eecl-authors-code`` -- what the public code does: the bonus of the *current* state s from two
  modules, one with the configured knobs (0.75 / 0.997 by default) and one with 0.5 / 0.999, both
  added: ``r + r_e1(s) + r_e2(s)``.

Every log keeps the environment reward and the bonus apart; evaluation returns are environment
reward only.

A run folder holds ``config.json`` (every field, package versions, git commit), ``evals.csv``,
``episodes.csv``, ``checkpoint.pt`` while the run is unfinished, and ``result.json`` plus
``policy.pt`` once it is done. Checkpoints are taken at episode boundaries and every reset is
seeded by (seed, episode index), so a run that is killed and resumed computes exactly what an
uninterrupted run computes.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from eecl_lite.cli import config_to_argv
from eecl_lite.config import ConfigError, RunConfig
from eecl_lite.eecl import EECL
from eecl_lite.envs import make_env
from eecl_lite.replay_buffer import ReplayBuffer
from eecl_lite.td3 import TD3

__all__ = ["train", "evaluate", "RunLocked", "episode_seed", "EVAL_COLUMNS", "EPISODE_COLUMNS", "AUTHORS_SECOND_MODULE", "provenance"]

EVAL_COLUMNS = ["step", "return_mean", "return_std", "success_rate", "length_mean"]
EPISODE_COLUMNS = [
    "episode", "step", "length", "env_return", "bonus_sum", "novel_states", "n_novel", "success",
    "critic_loss", "actor_loss",
]  # fmt: skip
# The CSVs are a deterministic function of the config (no wall-clock columns), so one seed run
# twice gives byte-identical files; timings go to result.json.
#: The second EECL module that the authors' ``main.py`` builds (r_max, decay).
AUTHORS_SECOND_MODULE = {"max_exploration_reward": 0.5, "reward_decay": 0.999}
TIMERS = ("env", "act", "sample", "update", "eecl", "eval")


class RunLocked(RuntimeError):
    """Another process holds the run's lock (it is training that run now)."""


def episode_seed(base: int, episode: int) -> int:
    """The reset seed of an episode: a function of (base seed, episode index) only."""
    return int(np.random.SeedSequence([base, episode]).generate_state(1)[0])


def evaluate(agent: TD3, env: Any, seed: int, episodes: int) -> dict[str, float]:
    """Mean environment return of ``episodes`` noise-free episodes, each reset from
    ``episode_seed(seed, j)``: every evaluation of a run sees the same initial states."""
    returns, successes, lengths = [], [], []
    for j in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed, j))
        ret, success, length, done = 0.0, False, 0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(agent.select_action(obs))
            ret += float(reward)
            success = success or bool(info.get("is_success", False))
            length += 1
            done = terminated or truncated
        returns.append(ret)
        successes.append(success)
        lengths.append(length)
    return {
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "success_rate": float(np.mean(successes)),
        "length_mean": float(np.mean(lengths)),
    }


def train(config: RunConfig, store: str | os.PathLike[str] = "data/runs", progress: bool | None = None) -> Path:
    """Train one run into ``store/<run_id>``, resuming a checkpoint if there is one.

    A finished run (its ``result.json`` exists) is not trained again. Returns the run folder.

    :param config: the run; its ``run_id()`` names the folder.
    :param store: folder holding run folders.
    :param progress: show a tqdm bar with steps/s (default: when stderr is a terminal).
    """
    run_dir = Path(store) / config.run_id()
    if (run_dir / "result.json").exists():
        return run_dir
    # Build everything that can fail on bad input before writing anything.
    env_kwargs = {} if config.env != "Lift" else dict(
        horizon=config.horizon, reward_shaping=config.reward_shaping,
        control_freq=config.control_freq, controller=config.controller,
        seed=config.seed,
    )  # fmt: skip
    # The evaluation env is built like the training one, cube included; only its episodes differ.
    env, eval_env = make_env(config.env, **env_kwargs), make_env(config.env, **env_kwargs)
    run_dir.mkdir(parents=True, exist_ok=True)
    with _exclusive(run_dir):
        if (run_dir / "result.json").exists():  # finished by another process meanwhile
            return run_dir
        _Run(config, run_dir, env, eval_env).loop(progress if progress is not None else sys.stderr.isatty())
    env.close()
    eval_env.close()
    return run_dir


class _Run:
    """The state of one run: agent, buffers, novelty memories, random streams and logs."""

    def __init__(self, config: RunConfig, run_dir: Path, env: Any, eval_env: Any) -> None:
        self.config, self.run_dir, self.env, self.eval_env = config, run_dir, env, eval_env
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        state_dim = int(np.prod(env.observation_space.shape))
        low, high = env.action_space.low, env.action_space.high
        self.agent = TD3(state_dim, low, high, config.td3)
        self.buffer = ReplayBuffer(state_dim, len(low), config.td3.buffer_size)
        e = config.eecl
        self.novelty: list[EECL] = []
        if config.method in ("eecl", "eecl-authors-code"):
            self.novelty.append(EECL(state_dim, e.threshold, e.max_exploration_reward, e.reward_decay, e.max_states))
        if config.method == "eecl-authors-code":
            self.novelty.append(EECL(state_dim, e.threshold, max_states=e.max_states, **AUTHORS_SECOND_MODULE))
        self.t = 0  # environment steps taken
        self.episode = 0
        self.evals: list[dict[str, Any]] = []
        self.episodes: list[dict[str, Any]] = []
        self.wall = 0.0  # training seconds before this process (resumed runs)
        self.timers = dict.fromkeys(TIMERS, 0.0)
        self.last_checkpoint = 0
        ckpt = run_dir / "checkpoint.pt"
        if ckpt.exists():
            self._load(ckpt)
        else:
            command = " ".join(["python -m eecl_lite train", *config_to_argv(config)])
            _write_json(run_dir / "config.json", {"run_id": config.run_id(), "command": command, "config": config.to_dict(), "provenance": provenance()})

    # -- the loop -----------------------------------------------------------------------
    def loop(self, progress: bool) -> None:
        cfg, agent, env, T = self.config, self.agent, self.env, self.timers
        clock = time.perf_counter
        start = clock() - self.wall
        bar = _progress_bar(cfg, self.t, progress)
        if self.t == 0:
            self._evaluate()
        while self.t < cfg.total_steps:
            # -- one episode ------------------------------------------------------------
            obs, _ = env.reset(seed=episode_seed(cfg.seed, self.episode))
            env_return, bonus_sum, length, success = 0.0, 0.0, 0, False
            n_novel_before = self._n_novel()
            losses: list[dict[str, float]] = []
            done = False
            while not done and self.t < cfg.total_steps:
                t0 = clock()
                if self.t < cfg.td3.start_steps:  # purely exploratory warm-up
                    action = self.rng.uniform(agent.action_low, agent.action_high).astype(np.float32)
                else:
                    action = agent.explore(obs, self.rng)
                t1 = clock()
                r_e = self._bonus(obs) if cfg.method == "eecl-authors-code" else 0.0  # bonus of s
                t2 = clock()
                next_obs, reward, terminated, truncated, info = env.step(action)
                t3 = clock()
                if cfg.method == "eecl":
                    r_e = self._bonus(next_obs)  # bonus of s'
                t4 = clock()
                # A time limit is a truncation: the target still bootstraps from s'.
                self.buffer.add(obs, action, reward + r_e, next_obs, terminated)
                self.t += 1
                if self.t > cfg.td3.start_steps:
                    batch = self.buffer.sample(cfg.td3.batch_size, self.rng)
                    t5 = clock()
                    out = agent.update(batch)
                    if out is not None:
                        losses.append(out)
                    T["sample"] += t5 - t4
                    T["update"] += clock() - t5
                T["act"] += t1 - t0
                T["eecl"] += (t2 - t1) + (t4 - t3)
                T["env"] += t3 - t2
                env_return += reward
                bonus_sum += r_e
                length += 1
                success = success or bool(info.get("is_success", False))
                done = terminated or truncated
                obs = next_obs
                if self.t % cfg.eval_every == 0:
                    self._evaluate()
                if bar is not None:
                    bar.update(1)
            if not done:
                break  # the budget ended mid-episode: that partial episode is not logged
            self.episodes.append({
                "episode": self.episode, "step": self.t, "length": length, "env_return": env_return,
                "bonus_sum": bonus_sum, "novel_states": self._n_novel() - n_novel_before, "n_novel": self._n_novel(),
                "success": int(success),
                "critic_loss": float(np.mean([x["critic_loss"] for x in losses])) if losses else math.nan,
                "actor_loss": float(np.mean([x["actor_loss"] for x in losses])) if losses else math.nan,
            })  # fmt: skip
            self.episode += 1
            if bar is not None:
                bar.set_postfix(ret=f"{env_return:.1f}", refresh=False)
            if self.t - self.last_checkpoint >= cfg.checkpoint_every and self.t < cfg.total_steps:
                self.wall = clock() - start
                self._save()
        if self.evals[-1]["step"] != self.t:  # the budget is not a multiple of eval_every
            self._evaluate()
        if bar is not None:
            bar.close()
        self._finish(clock() - start)

    def _bonus(self, state: np.ndarray) -> float:
        """Sum of the bonuses of all novelty modules for ``state`` (one module for the paper)."""
        return sum(m.bonus(state) for m in self.novelty)

    def _n_novel(self) -> int:
        """Novel states found so far by the configured module (0 for plain TD3)."""
        return self.novelty[0].n_novel if self.novelty else 0

    def _evaluate(self) -> None:
        t0 = time.perf_counter()
        row = {"step": self.t, **evaluate(self.agent, self.eval_env, self.config.seed + 100, self.config.eval_episodes)}
        self.timers["eval"] += time.perf_counter() - t0
        self.evals.append(row)
        _write_csv(self.run_dir / "evals.csv", self.evals, EVAL_COLUMNS)  # visible while training

    # -- persistence --------------------------------------------------------------------
    def _save(self) -> None:
        state = {
            "t": self.t, "episode": self.episode, "wall": self.wall, "timers": self.timers,
            "evals": self.evals, "episodes": self.episodes,
            "agent": self.agent.state_dict(), "buffer": self.buffer.state_dict(),
            "novelty": [m.state_dict() for m in self.novelty],
            "rng": self.rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
        }  # fmt: skip
        _write_csv(self.run_dir / "episodes.csv", self.episodes, EPISODE_COLUMNS)
        _write_csv(self.run_dir / "evals.csv", self.evals, EVAL_COLUMNS)
        _torch_save_atomic(state, self.run_dir / "checkpoint.pt")
        self.last_checkpoint = self.t

    def _load(self, path: Path) -> None:
        started = json.loads((self.run_dir / "config.json").read_text())["provenance"]["torch_threads"]
        if started != torch.get_num_threads():
            # Float reductions depend on the thread count; a resumed run must continue bit for bit.
            raise ConfigError(f"torch_threads: run {self.run_dir.name} was started with {started} torch thread(s); "
                              f"resume it with --torch-threads {started}, not {torch.get_num_threads()}")  # fmt: skip
        state = torch.load(path, weights_only=False)
        self.t, self.episode, self.wall = state["t"], state["episode"], state["wall"]
        self.timers.update(state["timers"])
        self.evals, self.episodes = state["evals"], state["episodes"]
        self.agent.load_state_dict(state["agent"])
        self.buffer.load_state_dict(state["buffer"])
        for module, d in zip(self.novelty, state["novelty"]):
            module.load_state_dict(d)
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        self.last_checkpoint = self.t
        # Rows logged after the checkpoint belong to work that is about to be redone.
        _write_csv(self.run_dir / "evals.csv", self.evals, EVAL_COLUMNS)
        _write_csv(self.run_dir / "episodes.csv", self.episodes, EPISODE_COLUMNS)

    def _finish(self, wall: float) -> None:
        _write_csv(self.run_dir / "episodes.csv", self.episodes, EPISODE_COLUMNS)
        _write_csv(self.run_dir / "evals.csv", self.evals, EVAL_COLUMNS)
        _torch_save_atomic(self.agent.actor.state_dict(), self.run_dir / "policy.pt")
        last = self.evals[-1]
        _write_json(self.run_dir / "result.json", {
            "run_id": self.config.run_id(), "steps": self.t, "episodes": self.episode,
            "final_return_mean": last["return_mean"], "final_success_rate": last["success_rate"],
            "wall_s": wall, "steps_per_s": self.t / wall if wall > 0 else math.nan,
            "time_s": self.timers, "n_novel": self._n_novel(),
        })  # fmt: skip
        (self.run_dir / "checkpoint.pt").unlink(missing_ok=True)


# -- helpers ---------------------------------------------------------------------------
def provenance() -> dict[str, Any]:
    """Package versions, machine and git commit: enough to say where a number came from."""
    from importlib import metadata

    versions = {}
    for pkg in ("eecl_lite", "torch", "numpy", "gymnasium", "robosuite", "mujoco", "scipy"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    root = Path(__file__).resolve().parent.parent
    commit = _git(root, "rev-parse", "HEAD")
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {
        "versions": versions,
        "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()}, {_cpu_model()}, {os.cpu_count()} cores",
        "torch_threads": torch.get_num_threads(),
        "git_commit": commit,
        "git_dirty": bool(dirty) if commit else None,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _cpu_model() -> str:
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown CPU"


def _write_csv(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    _atomic_write(path, buf.getvalue())


def _write_json(path: Path, obj: Any) -> None:
    _atomic_write(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def _atomic_write(path: Path, text: str) -> None:
    """Write to a temporary file and rename it over ``path``: readers never see half a file."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
    _commit(tmp, path)


def _torch_save_atomic(obj: Any, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        torch.save(obj, fh)
    _commit(tmp, path)


def _commit(tmp: Path, path: Path) -> None:
    """fsync ``tmp``, rename it over ``path``, fsync the folder: the rename survives a crash."""
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def _exclusive(run_dir: Path) -> Iterator[None]:
    """Hold a lock on the run folder so two processes never train the same run."""
    with open(run_dir / ".lock", "a") as fh:
        for _ in range(10):  # a sweep may be probing the lock for a moment (store.is_locked)
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                time.sleep(0.2)
        else:
            raise RunLocked(f"run {run_dir.name} is being trained by another process")
        yield


def _progress_bar(config: RunConfig, initial: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=config.total_steps, initial=initial, unit="step", desc=config.run_id(), dynamic_ncols=True)
