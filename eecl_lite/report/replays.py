"""Policies seen rolling out: a run's median evaluation episode replayed from its committed
policy, how well the replay matches the log, and its frames shown as a GIF with stills."""

from __future__ import annotations

import base64
import html
from typing import Any

import numpy as np
import pandas as pd

from eecl_lite.run_folder import cpu_type
from eecl_lite.store import load_eval_episodes, run_dir, trained_on
from eecl_lite.video import frame_strip, gif_bytes, load_policy, rollout_frames, strip_picks

__all__ = ["REPLAY_EVERY", "replay_median_episode", "replay_match", "show_replay"]  # fmt: skip


#: Every how many control steps a replay keeps a frame (the stills' time stamps follow from it).
REPLAY_EVERY = 5


def replay_median_episode(config: Any, store: Any, step: int, checkpoint: bool = False, size: int = 192,
                          every: int = REPLAY_EVERY, camera: str = "frontview") -> tuple[list[np.ndarray], float, pd.Series, str]:  # fmt: skip
    """Replay a run's lower-median evaluation episode at ``step`` offscreen, from its final policy
    (with ``checkpoint``: the policy saved at ``step``), from the same initial state and with the
    same thread count as the run's evaluation. Returns the frames (every ``every``-th step), the
    replayed return, the logged episode's row and the policy file used (``camera``: robosuite's
    camera name; rendering leaves the physics alone)."""
    ep = load_eval_episodes([config], store, partial=True)
    ep = ep[ep["step"] == step].sort_values("return", kind="stable")
    if ep.empty:
        raise ValueError(f"{config.run_id()}: no evaluation episodes at step {step:,} to replay")
    logged = ep.iloc[(len(ep) - 1) // 2]
    folder, policy_step = run_dir(config, store), (step if checkpoint else None)
    frames, ret = rollout_frames(folder, episode=int(logged["episode"]), size=size, every=every, camera=camera, step=policy_step)
    return frames, ret, logged, load_policy(folder, policy_step)[2]


def replay_match(config: Any, store: Any, replayed: float, logged: float) -> str:
    """How a replayed return compares with the one the run logged, as a caption says it after
    the logged return: "replayed exactly", or, on another CPU type than the one that trained the
    run, the replay's return (to as many decimals as tell it from the logged one) and both types:
    float kernels differ between types, so a long episode drifts apart and the replay, from the
    same start with the same policy, checks nothing. On the same type a difference is a fault in
    the replay and raises."""
    if replayed == logged:
        return "replayed exactly"
    trained, here = trained_on(config, store), cpu_type()
    if trained is None or trained == here:
        raise RuntimeError(f"{config.run_id()}: the replay returned {replayed!r}, the run logged {logged!r}, on the same CPU type ({here})")
    digits = next((d for d in range(1, 7) if round(replayed, d) != round(logged, d)), 7)  # enough to show they differ
    return f"a new sample, not a check: return {replayed:.{digits}f}, not the logged {logged:.{digits}f} (trained on {trained}, replayed on {here})"


def show_replay(frames: list[np.ndarray], title: str, stills_title: str, every: int = REPLAY_EVERY) -> None:
    """An evaluation episode on a page: an animated GIF captioned ``title`` (any browser plays
    it, no codec needed) and a strip of six evenly spaced stills titled ``stills_title``, each
    with its control step (frames kept every ``every`` steps, as ``replay_median_episode``)."""
    import matplotlib.pyplot as plt
    from IPython.display import HTML, display

    gif = base64.b64encode(gif_bytes(frames, fps=10)).decode()
    caption = html.escape(title)
    display(HTML(f'<figure><img src="data:image/gif;base64,{gif}" alt="{caption}" width="384"><figcaption>{caption}</figcaption></figure>'))
    fig, ax = plt.subplots(figsize=(12, 2.5))
    ax.imshow(frame_strip(frames, 6))
    width = frames[0].shape[1]
    for k, i in enumerate(strip_picks(len(frames), 6)):
        ax.text((k + 0.03) * width, 0.06 * frames[0].shape[0], f"t = {i * every}", fontsize=8, va="top",
                bbox={"facecolor": "white", "alpha": 0.7, "lw": 0, "pad": 1.5})
    ax.set_axis_off()
    ax.set_title(stills_title, fontsize=9)
    plt.show()
