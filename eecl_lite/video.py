"""Videos of learned policies: roll a finished run's policy out offscreen and save the frames.

A finished run keeps its policy twice: ``policy.pt`` (local, not committed) and ``policy.npz``
(float32, compressed, about 0.5 MB, committed), so a video can be rendered again on any clone
without retraining, and its episode replays the logged evaluation exactly. (Runs that finished
before the study's seed 2 committed float16 copies, about 0.3 MB, whose replays drift; the
pilot's were rewritten from their ``policy.pt``.) ``load_policy`` says which file it used.

A run still training has a policy at each checkpoint. ``save_checkpoint_policy`` copies the
actor of the checkpoint at a given step into ``policy-<step>.npz`` (float32, compressed, about
0.5 MB, committed), so its video replays the logged evaluation episode exactly. The study's long
runs use it at the 200k milestone, whose policy is the headline's final one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from eecl_lite import run_folder as rf
from eecl_lite.config import RunConfig
from eecl_lite.envs import episode_seed, render_frame, run_env
from eecl_lite.td3 import Actor

__all__ = ["save_policy", "save_checkpoint_policy", "load_policy", "rollout_frames", "save_gif", "gif_bytes", "frame_strip", "strip_picks", "POLICY"]

POLICY = rf.POLICY_NPZ


def policy_file(step: int | None) -> str:
    """``policy.npz`` for a finished run's final policy, ``policy-<step>.npz`` for a checkpoint's."""
    return POLICY if step is None else f"policy-{int(step)}.npz"


def _save_npz(state: dict[str, torch.Tensor], path: Path) -> Path:
    """The actor's weights, float32 (not rounded: a replay is then the logged episode), compressed."""
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: v.detach().numpy().astype(np.float32) for k, v in state.items()})
    rf.atomic_write(path, buf.getvalue())
    return path


def save_policy(actor: Actor, run_dir: Path) -> Path:
    """A finished run's final policy, ``policy.npz``, beside its logs (small enough to commit)."""
    return _save_npz(actor.state_dict(), run_dir / POLICY)


def save_checkpoint_policy(run_dir: Path, step: int, checkpoint_root: str | Path | None = None) -> Path:
    """Copy the actor of the run's checkpoint at ``step`` to ``policy-<step>.npz`` in the run folder."""
    from eecl_lite import checkpoints

    run_dir = Path(run_dir)
    path = checkpoints.checkpoint_dir(run_dir.parent, run_dir.name, checkpoint_root) / f"checkpoint-{int(step)}.pt"
    if not path.exists():
        raise FileNotFoundError(f"{run_dir.name}: no checkpoint at step {step} ({path}); the last two are kept, so export it while it exists")
    state = torch.load(path, weights_only=False, map_location="cpu")
    if int(state["t"]) != int(step):
        raise ValueError(f"{path} holds step {state['t']}, not {step}")
    return _save_npz(state["agent"]["actor"], run_dir / policy_file(step))


def load_policy(run_dir: Path, step: int | None = None) -> tuple[Actor, RunConfig, str]:
    """The run's actor, its config, and which file it came from.

    Without ``step``: the final policy (``policy.pt`` if present, else the committed ``policy.npz``).
    With ``step``: the checkpoint's policy saved by ``save_checkpoint_policy``.
    """
    config = RunConfig.from_dict(json.loads((run_dir / rf.CONFIG).read_text())["config"])
    exact, committed = run_dir / rf.POLICY_PT, run_dir / policy_file(step)
    if step is None and exact.exists():
        source, state = exact, torch.load(exact, weights_only=True)
    elif committed.exists():  # float32, or float16 in a run that finished before the change to float32
        with np.load(committed) as arrays:
            source, state = committed, {k: torch.as_tensor(arrays[k].astype(np.float32)) for k in arrays.files}
    else:
        hint = "save_checkpoint_policy writes it" if step is not None else "the run has not finished"
        raise FileNotFoundError(f"{run_dir.name}: no {committed.name} ({hint})")
    # The sizes and bounds are in the weights themselves (first and last layer, the tanh's scale
    # and bias), so no environment is built to read them.
    weights = [k for k in state if k.startswith("net.") and k.endswith(".weight")]
    scale, bias = state["scale"].numpy(), state["bias"].numpy()
    actor = Actor(state[weights[0]].shape[1], state[weights[-1]].shape[0], config.td3.hidden_sizes, bias - scale, bias + scale)
    actor.load_state_dict(state)
    return actor.eval(), config, source.name


@torch.no_grad()
def rollout_frames(run_dir: Path, episode: int = 0, size: int = 256, every: int = 2, camera: str = "frontview",
                   step: int | None = None) -> tuple[list[np.ndarray], float]:  # fmt: skip
    """Frames (every ``every``-th step) and the return of one noise-free evaluation episode of a
    Lift run's policy (the final one, or the checkpoint's at ``step``): the same initial state
    as its evaluation episode ``episode``."""
    actor, config, _ = load_policy(run_dir, step)
    # The run's own thread count: another would sum the products in another order, and the
    # episode would drift away from the one the run logged.
    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    try:
        return _rollout(actor, config, episode, size, every, camera)
    finally:
        torch.set_num_threads(threads)


def _rollout(actor: Actor, config: RunConfig, episode: int, size: int, every: int, camera: str) -> tuple[list[np.ndarray], float]:
    env = run_env(config, render_size=size)  # the run's controller, rate and reward, not the defaults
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


def gif_bytes(frames: list[np.ndarray], fps: int = 10) -> bytes:
    """An animated GIF (plays in any browser, no codec needed), as bytes."""
    import io

    from PIL import Image

    # One palette for the whole clip, and no dithering. Per-frame palettes with dither noise change
    # nearly every pixel of every frame, which made a replay of 100 frames at 192 px weigh ~2.5 MB;
    # the shared palette leaves it ~5x smaller and as sharp.
    palette = Image.fromarray(np.concatenate(frames, axis=0)).quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0, optimize=True)
    return buf.getvalue()


def save_gif(frames: list[np.ndarray], path: Path, fps: int = 10) -> Path:
    """An animated GIF file."""
    rf.atomic_write(Path(path), gif_bytes(frames, fps))
    return Path(path)


def strip_picks(n_frames: int, n: int = 6) -> list[int]:
    """The indices of ``n`` evenly spaced frames of ``n_frames``, first and last included."""
    return np.linspace(0, n_frames - 1, n).round().astype(int).tolist()


def frame_strip(frames: list[np.ndarray], n: int = 6) -> np.ndarray:
    """``n`` evenly spaced frames side by side (``strip_picks``): a still summary of an episode."""
    return np.concatenate([frames[i] for i in strip_picks(len(frames), n)], axis=1)
