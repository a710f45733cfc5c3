"""Portable checkpoints: a paused run moves to a machine without its cache and continues bit for bit,
and a record that cannot continue it bit for bit is refused before anything is written."""

import io
import json
import lzma
import shutil

import gymnasium as gym
import numpy as np
import pytest
import torch

from eecl_lite import RunConfig, portable
from eecl_lite import run_folder as rf
from eecl_lite import train as train_module
from eecl_lite.checkpoints import checkpoint_dir
from eecl_lite.sweep import orphaned_at, pause, status
from eecl_lite.train import NoCheckpoint, train
from tests.conftest import WallEnv, checkpoint_files

LOGS = ("evals.csv", "episodes.csv", "eval_episodes.csv", "states.npy")


def pendulum(method="eecl", **changes):
    base = RunConfig(env="Pendulum-v1", method=method, seed=0, total_steps=1000, eval_every=200, eval_episodes=1, checkpoint_every=200)
    return base.replace(**{"hidden_sizes": (32, 32), "start_steps": 200, "batch_size": 32, "buffer_size": 10_000, "state_sample_every": 10, **changes})


def logs(folder):
    return {n: (folder / n).read_bytes() for n in LOGS}


def move_to_a_new_machine(store, config):
    """What a replaced machine keeps: the committed run folder, and no checkpoint cache."""
    shutil.rmtree(checkpoint_dir(store, config.run_id()))


def paused_and_moved(store, config, step=600):
    folder = train(config, store, stop_at=step)
    assert [s for _, s, _ in portable.pack_store(store)[0]] == [step]
    move_to_a_new_machine(store, config)
    return folder


@pytest.fixture
def reference(tmp_path):
    return logs(train(pendulum(), tmp_path / "reference"))


@pytest.mark.parametrize(
    "config",
    [pendulum("td3"), pendulum("eecl", probe_thresholds=(0.1, 0.5)), pendulum("eecl-authors-code"), pendulum("decay-only")],
    ids=["td3", "eecl-with-probes", "eecl-authors-code", "decay-only"],
)
def test_a_paused_run_resumes_from_its_portable_checkpoint_to_the_uninterrupted_logs(tmp_path, config):
    reference = logs(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    folder = paused_and_moved(store, config)
    assert orphaned_at(config, store) == 0  # the sweep resumes it, no --restart needed
    assert logs(train(config, store)) == reference
    assert (folder / "result.json").exists() and not portable.exists(folder)  # a finished run drops its record


def test_the_record_holds_actions_not_the_buffer_and_the_sitting_says_it_was_rebuilt(tmp_path, reference):
    config = pendulum()
    folder = paused_and_moved(tmp_path, config)
    record = portable.read(folder)
    assert not {"buffer", "novelty", "probes"} & set(record)
    assert record["portable"]["actions"].shape == (600, 1) and sum(record["portable"]["lengths"]) == 600
    train(config, tmp_path, stop_at=800)
    assert json.loads((folder / "progress.json").read_text())["sittings"][-1]["rebuilt_from_portable_at"] == 600


def test_pause_packs_every_paused_run_once(tmp_path, capsys):
    a, b = pendulum(seed=0), pendulum(seed=1)
    train(a, tmp_path, stop_at=400)
    train(b, tmp_path, stop_at=600)
    assert pause(tmp_path) == 0
    out = capsys.readouterr().out
    assert f"{a.run_id()}: portable checkpoint at step 400" in out and f"{b.run_id()}: portable checkpoint at step 600" in out
    assert portable.pack_store(tmp_path) == ([], [])  # already at those steps: nothing new to commit


def test_a_run_whose_episodes_end_at_a_wall_resumes_from_its_portable_checkpoint_to_the_uninterrupted_logs(tmp_path):
    """Episodes of every length, some ended by termination: the replay stores them as terminal too."""
    config = pendulum(env=WallEnv.register(), total_steps=1600, eval_every=400)
    reference = logs(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    train(config, store, stop_at=800)
    written = portable.pack_store(store)[0]
    assert len(written) == 1 and written[0][1] % 200 != 0  # at an episode end off the 200-step grid
    move_to_a_new_machine(store, config)
    assert logs(train(config, store)) == reference


def test_the_store_lists_each_rebuild_with_its_step_and_time_and_none_for_a_run_resumed_here(tmp_path):
    from eecl_lite.store import rebuilds

    moved, stayed = pendulum(), pendulum("td3")
    store = tmp_path / "store"
    assert rebuilds(store).empty and rebuilds(tmp_path / "no store").empty
    paused_and_moved(store, moved)
    train(stayed, store, stop_at=600)
    portable.pack_store(store)  # a record at the step of the checkpoint here: that checkpoint is used
    train(moved, store)
    train(stayed, store)  # resumed from the checkpoint here: nothing rebuilt
    rebuilt = rebuilds(store)
    assert rebuilt["run_id"].tolist() == [moved.run_id()] and rebuilt["step"].tolist() == [600]
    assert rebuilt["rebuild_s"].iloc[0] > 0 and rebuilt["cpu_type"].iloc[0] == rf.cpu_type()


def test_an_episode_the_environment_replays_differently_is_refused_and_nothing_is_written(tmp_path, monkeypatch):
    """Another machine's rounding: one reward a ulp off, with the actions unchanged."""

    class OneRewardOff(gym.Wrapper):
        def __init__(self, env):
            super().__init__(env)
            self.steps = 0

        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            self.steps += 1
            return obs, reward + 1e-6 if self.steps == 300 else reward, terminated, truncated, info

    config = pendulum()
    folder = paused_and_moved(tmp_path, config)
    before = logs(folder)
    run_env = train_module.run_env
    monkeypatch.setattr(train_module, "run_env", lambda *a, **k: OneRewardOff(run_env(*a, **k)))
    with pytest.raises(NoCheckpoint, match=r"episode 1 \(steps 200 to 400\) replayed differently from its log: env_return .*--restart"):
        train(config, tmp_path)
    assert not checkpoint_files(tmp_path, config.run_id()) and logs(folder) == before and portable.exists(folder)


def test_a_buffer_the_episodes_do_not_reveal_is_caught_by_the_digest(tmp_path, monkeypatch):
    """One observation a float32 ulp off: the same rewards and novelty counts, another buffer."""

    class OneObservationOff(gym.ObservationWrapper):
        def __init__(self, env):
            super().__init__(env)
            self.steps = 0

        def observation(self, obs):
            self.steps += 1
            return np.nextafter(obs, np.float32(np.inf)).astype(obs.dtype) if self.steps == 300 else obs

    config = pendulum("td3")
    paused_and_moved(tmp_path, config)
    run_env = train_module.run_env
    monkeypatch.setattr(train_module, "run_env", lambda *a, **k: OneObservationOff(run_env(*a, **k)))
    with pytest.raises(NoCheckpoint, match="matched every episode's log but not the packed buffer"):
        train(config, tmp_path)
    assert not checkpoint_files(tmp_path, config.run_id())


def test_another_machine_is_refused_before_any_step(tmp_path, monkeypatch):
    config = pendulum()
    paused_and_moved(tmp_path, config)
    monkeypatch.setattr(portable, "_machine", lambda: {"cpu_type": "x86_64, Other CPU", "cpu_capability": "AVX512", "versions": {}})
    monkeypatch.setattr(portable, "rebuild", lambda *a, **k: pytest.fail("stepped before checking the machine"))
    with pytest.raises(NoCheckpoint, match="cpu_type 'x86_64, AMD EPYC'|cpu_type '.*' there, 'x86_64, Other CPU' here"):
        train(config, tmp_path)


def test_restart_after_a_failed_rebuild_trains_from_zero_with_fresh_modules(tmp_path, reference):
    config = pendulum()
    folder = paused_and_moved(tmp_path, config)
    record = portable.read(folder)
    record["portable"]["digest"] = "0" * 64  # the whole replay runs, then fails
    portable.write(folder, record)
    assert logs(train(config, tmp_path, restart=True)) == reference
    assert portable.exists(folder / "before-restart")


@pytest.mark.parametrize("local", ["damaged", "older"])
def test_a_newer_record_wins_over_a_damaged_or_older_checkpoint_here(tmp_path, reference, local, capfd):
    config = pendulum()
    store = tmp_path / "store"
    train(config, store, stop_at=400)
    older = tmp_path / "older-cache"
    shutil.copytree(checkpoint_dir(store, config.run_id()), older)
    paused_and_moved(store, config, step=600)
    shutil.copytree(older, checkpoint_dir(store, config.run_id()))  # the machine comes back with its old cache
    if local == "damaged":
        for path in checkpoint_files(store, config.run_id()):
            path.write_bytes(b"garbage")
    capfd.readouterr()
    folder = train(config, store)
    assert logs(folder) == reference
    err = capfd.readouterr().err
    assert ("damaged" in err) == (local == "damaged")
    assert "restarts from step 0" not in err  # the record saved the run; no note may say otherwise
    # the run went on from the record at 600, not from the older checkpoint at 400 (which gives the same logs)
    last = json.loads((folder / "result.json").read_text())["sittings"][-1]
    assert last["from_step"] == 600 and last["rebuilt_from_portable_at"] == 600


def test_the_status_shows_a_rebuild_as_it_goes_and_then_the_training(tmp_path, monkeypatch):
    config = pendulum()
    paused_and_moved(tmp_path, config)
    seen, real = [], portable.rebuild

    def watched(*args, on_episode, **kwargs):
        def look(n):
            on_episode(n)
            seen.append(status([config], tmp_path)[0])

        return real(*args, on_episode=look, **kwargs)

    monkeypatch.setattr(portable, "rebuild", watched)
    train(config, tmp_path, stop_at=800)
    assert [r["state"] for r in seen] == ["rebuilding"] * len(seen) and len(seen) >= 2
    assert [r["step"] for r in seen] == sorted(r["step"] for r in seen) and seen[-1]["step"] == 600
    assert all(r["goal"] == 600 and r["eta_s"] is not None for r in seen)
    row = status([config], tmp_path)[0]
    assert row["state"] == "paused" and row["step"] == 800  # trained on past the rebuild, then stopped


class _Code:
    def __reduce__(self):
        return (print, ("this ran",))


def test_a_record_holding_code_is_refused_unrun(tmp_path, capfd):
    config = pendulum()
    folder = paused_and_moved(tmp_path, config)
    raw = io.BytesIO()
    torch.save({"portable": _Code()}, raw)
    (folder / portable.RECORD).write_bytes(lzma.compress(raw.getvalue()))
    with pytest.raises(NoCheckpoint, match="damaged or not a portable checkpoint"):
        train(config, tmp_path)
    assert "this ran" not in capfd.readouterr().out


def test_a_garbled_record_is_refused_and_restart_keeps_it_aside(tmp_path, reference):
    config = pendulum()
    folder = paused_and_moved(tmp_path, config)
    (folder / portable.RECORD).write_bytes(b"garbage")
    with pytest.raises(NoCheckpoint, match="resume.pt is damaged"):
        train(config, tmp_path)
    assert logs(train(config, tmp_path, restart=True)) == reference
    assert (folder / "before-restart" / portable.RECORD).read_bytes() == b"garbage"


def test_a_record_of_another_run_is_refused_by_name(tmp_path):
    a, b = pendulum(seed=0), pendulum(seed=1)
    paused_and_moved(tmp_path, a, step=400)
    paused_and_moved(tmp_path, b, step=400)
    shutil.copy(tmp_path / a.run_id() / portable.RECORD, tmp_path / b.run_id() / portable.RECORD)
    with pytest.raises(NoCheckpoint, match=f"belongs to run {a.run_id()}, not {b.run_id()}"):
        train(b, tmp_path)


def test_a_run_that_cannot_be_packed_is_reported_and_the_others_are_packed(tmp_path):
    wrapped, fine = pendulum(buffer_size=500), pendulum(seed=1)
    train(wrapped, tmp_path, stop_at=600)
    train(fine, tmp_path, stop_at=600)
    written, problems = portable.pack_store(tmp_path)
    assert [w[0] for w in written] == [fine.run_id()]
    assert len(problems) == 1 and problems[0].startswith(wrapped.run_id()) and "it wrapped" in problems[0]
    assert not portable.exists(tmp_path / wrapped.run_id())


def test_lift_rebuilds_bit_for_bit_from_its_actions(tmp_path):
    """Real robosuite: the fast backend, float32 observations, standardised EECL and both probes."""
    config = RunConfig(env="Lift", method="eecl", seed=0, total_steps=300, eval_every=100, eval_episodes=1, horizon=50, checkpoint_every=100)
    config = config.replace(hidden_sizes=(32, 32), start_steps=50, batch_size=32, state_sample_every=10, standardize=True, threshold=2.4,
                            probe_thresholds=(0.1,), probe_thresholds_std=(2.4,))  # fmt: skip
    reference = logs(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    paused_and_moved(store, config, step=150)
    assert logs(train(config, store)) == reference


def test_an_unusable_record_beside_an_older_checkpoint_here_says_so_and_restart_resumes_from_that(tmp_path, reference):
    config = pendulum()
    train(config, tmp_path, stop_at=400)
    older = tmp_path / "older-cache"
    shutil.copytree(checkpoint_dir(tmp_path, config.run_id()), older)
    folder = paused_and_moved(tmp_path, config, step=600)
    shutil.copytree(older, checkpoint_dir(tmp_path, config.run_id()))
    (folder / portable.RECORD).write_bytes(b"garbage")
    with pytest.raises(NoCheckpoint, match="--restart to drop it and resume from the checkpoint here at step 400"):
        train(config, tmp_path)
    done = train(config, tmp_path, restart=True)
    assert logs(done) == reference
    assert not portable.exists(folder)
    # --restart dropped the record and resumed from the checkpoint here, not from step 0
    assert json.loads((done / "result.json").read_text())["sittings"][-1]["from_step"] == 400 and not (done / "before-restart").exists()


def test_a_run_training_now_is_packed_only_when_asked(tmp_path):
    config = pendulum()
    folder = train(config, tmp_path, stop_at=400)
    with rf.exclusive(folder):  # as a training process holds it
        assert portable.pack_store(tmp_path) == ([], [])
        assert [s for _, s, _ in portable.pack_store(tmp_path, running=True)[0]] == [400]
