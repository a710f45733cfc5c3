"""Videos of learned policies: roll a finished run's policy out offscreen and save the frames.

A finished run keeps its policy twice: ``policy.pt`` (float32, local, not committed) and
``policy.npz`` (float16, about 0.3 MB, committed), so a video can be rendered again on any clone
without retraining. ``load_policy`` prefers the exact float32 weights and says which it used.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from eecl_lite import run_folder as rf
from eecl_lite.config import RunConfig
from eecl_lite.envs import episode_seed, make_env, render_frame
from eecl_lite.td3 import Actor

__all__ = ["save_policy_fp16", "load_policy", "rollout_frames", "save_gif", "frame_strip", "POLICY_FP16"]

POLICY_FP16 = "policy.npz"


def save_policy_fp16(actor: Actor, run_dir: Path) -> None:
    """The actor's weights in float16, compressed, beside the run's logs."""
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: v.detach().numpy().astype(np.float16 if k.startswith("net.") else np.float32)
                                for k, v in actor.state_dict().items()})  # fmt: skip
    rf.atomic_write(run_dir / POLICY_FP16, buf.getvalue())


def load_policy(run_dir: Path) -> tuple[Actor, RunConfig, str]:
    """The run's actor (float32 ``policy.pt`` if present, else the float16 copy), its config, and which file."""
    config = RunConfig.from_dict(json.loads((run_dir / rf.CONFIG).read_text())["config"])
    exact = run_dir / "policy.pt"
    state = torch.load(exact, weights_only=True) if exact.exists() else {k: torch.as_tensor(v.astype(np.float32)) for k, v in np.load(run_dir / POLICY_FP16).items()}
    env = make_env(config.env, horizon=config.horizon, seed=config.seed, observation_set=config.observation_set) if config.env == "Lift" else make_env(config.env)
    actor = Actor(env.observation_space.shape[0], env.action_space.shape[0], config.td3.hidden_sizes, env.action_space.low, env.action_space.high)
    env.close()
    actor.load_state_dict(state)
    return actor.eval(), config, exact.name if exact.exists() else POLICY_FP16


@torch.no_grad()
def rollout_frames(run_dir: Path, episode: int = 0, size: int = 256, every: int = 2, camera: str = "frontview") -> tuple[list[np.ndarray], float]:
    """Frames (every ``every``-th step) and the return of one noise-free evaluation episode of a
    finished Lift run: the same initial state as its evaluation episode ``episode``."""
    actor, config, _ = load_policy(run_dir)
    env = make_env("Lift", horizon=config.horizon, seed=config.seed, observation_set=config.observation_set, render_size=size)
    obs, _ = env.reset(seed=episode_seed(config.seed + 100, episode))
    frames, ret, done, t = [render_frame(env, camera, size)], 0.0, False, 0
    while not done:
        action = actor(torch.as_tensor(obs).reshape(1, -1))[0].numpy()
        obs, reward, terminated, truncated, _ = env.step(action)
        ret, t, done = ret + reward, t + 1, terminated or truncated
        if t % every == 0:
            frames.append(render_frame(env, camera, size))
    env.close()
    return frames, ret


def save_gif(frames: list[np.ndarray], path: Path, fps: int = 10) -> Path:
    """An animated GIF (plays in any browser, no codec needed)."""
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0, optimize=True)
    return path


def frame_strip(frames: list[np.ndarray], n: int = 6) -> np.ndarray:
    """``n`` evenly spaced frames side by side: a still summary of an episode."""
    picks = np.linspace(0, len(frames) - 1, n).round().astype(int)
    return np.concatenate([frames[i] for i in picks], axis=1)
