"""Videos of learned policies, from the committed weights alone."""

import numpy as np
import torch

from eecl_lite import RunConfig
from eecl_lite.train import train
from eecl_lite.video import POLICY, frame_strip, gif_bytes, load_policy, rollout_frames, save_gif


def test_finished_lift_run_replays_its_final_evaluation_exactly_from_the_committed_policy(tmp_path):
    import pandas as pd

    config = RunConfig(env="Lift", method="td3", total_steps=200, eval_every=200, eval_episodes=1, horizon=40,
                       observation_set="robosuite-1.4.0").replace(start_steps=100, hidden_sizes=(32, 32), batch_size=16)  # fmt: skip
    folder = train(config, tmp_path)
    exact, _, _ = load_policy(folder)
    (folder / "policy.pt").unlink()  # a fresh clone has only the committed files
    committed, _, used = load_policy(folder)
    assert used == POLICY
    obs = torch.randn(8, 42, generator=torch.Generator().manual_seed(0))
    assert torch.equal(exact(obs), committed(obs))  # the weights themselves, not a rounding of them
    frames, ret = rollout_frames(folder, size=64, every=4)
    logged = pd.read_csv(folder / "eval_episodes.csv", float_precision="round_trip").query("step == 200")["return"].iloc[0]
    assert ret == logged
    assert len(frames) == 1 + 40 // 4 and frames[0].shape == (64, 64, 3)
    assert frames[0].std() > 0  # a rendered scene, not a blank image
    assert save_gif(frames, tmp_path / "policy.gif").stat().st_size > 0
    assert frame_strip(frames, n=4).shape == (64, 4 * 64, 3)


def test_a_run_with_its_own_control_rate_replays_its_evaluation_at_that_rate(tmp_path):
    """The video steps the run's own environment (controller, control rate, reward), not the defaults
    (it once stepped this 10 Hz run at 20 Hz, and scored about twice the logged return)."""
    import pandas as pd

    config = RunConfig(env="Lift", method="td3", total_steps=200, eval_every=200, eval_episodes=1, horizon=40,
                       control_freq=10).replace(start_steps=100, hidden_sizes=(32, 32), batch_size=16)  # fmt: skip
    folder = train(config, tmp_path)
    _, ret = rollout_frames(folder, size=32, every=40)
    logged = pd.read_csv(folder / "eval_episodes.csv", float_precision="round_trip").query("step == 200")["return"].iloc[0]
    assert ret == logged


def test_checkpoint_policy_replays_the_logged_evaluation_episode_exactly(tmp_path):
    """A policy saved from a checkpoint (the study's 200k milestone) renders the very episode the
    run evaluated: the same return, bit for bit, whatever thread count the caller uses."""
    import pandas as pd

    from eecl_lite.video import save_checkpoint_policy

    config = RunConfig(env="Lift", method="td3", total_steps=400, eval_every=200, eval_episodes=2, horizon=40,
                       observation_set="robosuite-1.4.0", checkpoint_every=200).replace(start_steps=100, hidden_sizes=(32, 32), batch_size=16)  # fmt: skip
    ckpts = tmp_path / "ckpt"
    folder = train(config, tmp_path / "runs", stop_at=200, checkpoint_root=ckpts)
    path = save_checkpoint_policy(folder, 200, ckpts)
    assert path.name == "policy-200.npz"
    logged = pd.read_csv(folder / "eval_episodes.csv", float_precision="round_trip").query("step == 200").set_index("episode")["return"]
    import eecl_lite.video as video

    seen_threads = []
    real_load = video.load_policy

    def recording_load(*args, **kwargs):  # the actor reports the thread count it runs under
        actor, cfg, used = real_load(*args, **kwargs)
        actor.register_forward_hook(lambda *_: seen_threads.append(torch.get_num_threads()) and None)
        return actor, cfg, used

    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    video.load_policy = recording_load
    try:
        for episode in (0, 1):
            _, ret = rollout_frames(folder, episode=episode, size=32, every=20, step=200)
            assert ret == logged[episode]
        assert torch.get_num_threads() == 2  # the caller's count is given back
    finally:
        video.load_policy = real_load
        torch.set_num_threads(threads)
    assert seen_threads and set(seen_threads) == {config.torch_threads}  # the run's, not the caller's 2


def test_missing_checkpoint_policy_is_named(tmp_path):
    import pytest

    from eecl_lite.video import save_checkpoint_policy

    config = RunConfig(env="Pendulum-v1", method="td3", total_steps=300, eval_every=300, eval_episodes=1).replace(start_steps=100, hidden_sizes=(8,), batch_size=8)  # fmt: skip
    folder = train(config, tmp_path / "runs", checkpoint_root=tmp_path / "ckpt")
    with pytest.raises(FileNotFoundError, match="no checkpoint at step 123"):
        save_checkpoint_policy(folder, 123, tmp_path / "ckpt")
    with pytest.raises(FileNotFoundError, match="policy-123.npz"):
        load_policy(folder, 123)


def test_the_median_episode_replayed_is_the_lower_median_of_the_logged_ones_and_matches_it(tmp_path):
    """The pages' replays (chapters 6 and 7): which evaluation episode they show, and that its
    return is the logged one; a step with no evaluation is refused by name."""
    import pandas as pd
    import pytest

    from eecl_lite.report import replay_median_episode

    config = RunConfig(env="Lift", method="td3", total_steps=200, eval_every=200, eval_episodes=4, horizon=40,
                       observation_set="robosuite-1.4.0").replace(start_steps=100, hidden_sizes=(32, 32), batch_size=16)  # fmt: skip
    folder = train(config, tmp_path)
    logged = pd.read_csv(folder / "eval_episodes.csv", float_precision="round_trip").query("step == 200").sort_values("return", kind="stable")
    frames, ret, row, used = replay_median_episode(config, tmp_path, 200, size=32, every=20)
    assert int(row["episode"]) == int(logged.iloc[1]["episode"])  # the lower of the two middle ones of four
    assert ret == row["return"] and used == "policy.pt" and len(frames) == 1 + 40 // 20
    with pytest.raises(ValueError, match="no evaluation episodes at step 100"):
        replay_median_episode(config, tmp_path, 100)


def test_the_stills_are_evenly_spaced_from_the_first_frame_to_the_last():
    from eecl_lite.video import strip_picks

    assert strip_picks(11, 6) == [0, 2, 4, 6, 8, 10]
    assert strip_picks(101, 6)[0] == 0 and strip_picks(101, 6)[-1] == 100


def test_gif_keeps_every_frame_and_every_colour_of_a_clip_with_few_colours():
    """The clip's one shared palette loses nothing when the clip has at most 256 colours, even
    a colour that a single pixel of a single frame shows."""
    import io

    from PIL import Image, ImageSequence

    rng = np.random.default_rng(0)
    colours = rng.integers(0, 256, (40, 3), dtype=np.uint8)
    frames = [colours[rng.integers(0, 39, (16, 16))] for _ in range(30)]
    frames[13][5, 5] = colours[39]  # a colour no other frame has
    decoded = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(Image.open(io.BytesIO(gif_bytes(frames))))]
    assert len(decoded) == len(frames)
    assert all(np.array_equal(a, b) for a, b in zip(decoded, frames))


def test_gif_of_a_clip_with_many_colours_uses_one_palette_for_every_frame():
    """A rendered scene has thousands of colours. One palette for the whole clip keeps a pixel
    that does not change the same in every frame, so the GIF stores only what moves."""
    import io

    from PIL import Image, ImageSequence

    y, x = np.mgrid[0:64, 0:64]
    frames = [np.stack([x * 4, y * 4, np.full_like(x, 8 * t)], axis=-1).astype(np.uint8) for t in range(30)]  # 4096 colours each
    decoded = np.stack([np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(Image.open(io.BytesIO(gif_bytes(frames))))])
    assert len(decoded) == len(frames)
    assert len(np.unique(decoded.reshape(-1, 3), axis=0)) <= 256  # per-frame palettes would give each frame its own 256
    assert np.abs(decoded.astype(int) - np.stack(frames)).max() <= 64  # no dither: the nearest palette colour, not noise
