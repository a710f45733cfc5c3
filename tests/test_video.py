"""Videos of learned policies, from the committed float16 weights alone."""

import numpy as np
import torch

from eecl_lite import RunConfig
from eecl_lite.train import train
from eecl_lite.video import POLICY_FP16, frame_strip, load_policy, rollout_frames, save_gif


def test_finished_lift_run_renders_from_its_committed_fp16_policy(tmp_path):
    config = RunConfig(env="Lift", method="td3", total_steps=200, eval_every=200, eval_episodes=1, horizon=40,
                       observation_set="robosuite-1.4.0").replace(start_steps=100, hidden_sizes=(32, 32), batch_size=16)  # fmt: skip
    folder = train(config, tmp_path)
    exact, _, _ = load_policy(folder)
    (folder / "policy.pt").unlink()  # a fresh clone has only the committed files
    assert (folder / POLICY_FP16).stat().st_size < 400_000
    rounded, _, used = load_policy(folder)
    assert used == POLICY_FP16
    obs = torch.zeros(1, 42)
    assert torch.allclose(exact(obs), rounded(obs), atol=1e-2)
    frames, ret = rollout_frames(folder, size=64, every=4)
    assert len(frames) == 1 + 40 // 4 and frames[0].shape == (64, 64, 3) and np.isfinite(ret)
    assert frames[0].std() > 0  # a rendered scene, not a blank image
    assert save_gif(frames, tmp_path / "policy.gif").stat().st_size > 0
    assert frame_strip(frames, n=4).shape == (64, 4 * 64, 3)
