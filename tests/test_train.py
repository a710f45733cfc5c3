"""Training: determinism, the run store, resuming after kill -9, and the bonus kept apart."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from eecl_lite import RunConfig
from eecl_lite.cli import config_to_argv
from tests.conftest import WallEnv, checkpoint_files
from eecl_lite.train import EPISODE_COLUMNS, EVAL_COLUMNS, train


def pendulum(method="td3", **changes):
    """A Pendulum run small enough to train in seconds (episodes are 200 steps)."""
    base = RunConfig(env="Pendulum-v1", method=method, seed=0, total_steps=800, eval_every=400, eval_episodes=2, checkpoint_every=200)
    return base.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000, **changes)


def test_run_folder_has_config_logs_and_result(tmp_path):
    config = pendulum("eecl")
    folder = train(config, tmp_path)
    assert folder.name == config.run_id()
    meta = json.loads((folder / "config.json").read_text())
    assert RunConfig.from_dict(meta["config"]) == config
    assert meta["provenance"]["versions"]["torch"] and "git_commit" in meta["provenance"]
    assert meta["command"].startswith("python -m eecl_lite train")
    evals = pd.read_csv(folder / "evals.csv")
    assert list(evals.columns) == EVAL_COLUMNS and evals["step"].tolist() == [0, 400, 800]
    episodes = pd.read_csv(folder / "episodes.csv")
    assert list(episodes.columns) == EPISODE_COLUMNS and episodes["step"].tolist() == [200, 400, 600, 800]
    assert (folder / "result.json").exists() and (folder / "policy.pt").exists()
    assert not (folder / "checkpoint.pt").exists() and not checkpoint_files(tmp_path, config.run_id())


def test_same_seed_twice_gives_identical_logs(tmp_path):
    config = pendulum("eecl")
    a, b = train(config, tmp_path / "a"), train(config, tmp_path / "b")
    for name in ("evals.csv", "episodes.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
    assert (a / "evals.csv").read_bytes() != (train(config.replace(seed=1), tmp_path / "c") / "evals.csv").read_bytes()


def test_finished_run_is_not_trained_again(tmp_path):
    folder = train(pendulum(), tmp_path)
    stamp = (folder / "result.json").stat().st_mtime_ns
    assert train(pendulum(), tmp_path) == folder
    assert (folder / "result.json").stat().st_mtime_ns == stamp


def test_paper_variant_adds_one_decaying_bonus_of_next_state(tmp_path):
    # threshold 0: every state is novel, so episode 0's bonus is sum_k 0.75 * 0.997**k over its 200 steps.
    episodes = pd.read_csv(train(pendulum("eecl", threshold=0.0), tmp_path) / "episodes.csv")
    k = np.arange(200)
    assert episodes["bonus_sum"][0] == pytest.approx(np.sum(0.75 * 0.997**k), rel=1e-12)
    assert episodes["novel_states"].tolist() == [200] * 4 and episodes["n_novel"].tolist() == [200, 400, 600, 800]


def test_authors_code_variant_adds_two_modules_bonuses(tmp_path):
    episodes = pd.read_csv(train(pendulum("eecl-authors-code", threshold=0.0), tmp_path) / "episodes.csv")
    k = np.arange(200)
    assert episodes["bonus_sum"][0] == pytest.approx(np.sum(0.75 * 0.997**k + 0.5 * 0.999**k), rel=1e-12)


def test_env_return_is_logged_without_the_bonus(tmp_path):
    td3 = pd.read_csv(train(pendulum("td3"), tmp_path) / "episodes.csv")
    eecl = pd.read_csv(train(pendulum("eecl", max_exploration_reward=1000.0), tmp_path) / "episodes.csv")
    assert (td3["bonus_sum"] == 0).all()
    # During the random warm-up both runs act identically, so their environment returns match.
    assert eecl["env_return"][0] == td3["env_return"][0]
    assert eecl["bonus_sum"][0] > 1000


@pytest.mark.parametrize("method", ["eecl", "rnd"])  # rnd: a bonus that learns, its networks and optimiser in the checkpoint
def test_kill_9_then_resume_gives_the_uninterrupted_logs(tmp_path, method):
    config = pendulum(method, total_steps=2000, eval_every=200, checkpoint_every=200)
    reference = train(config, tmp_path / "reference")
    store = tmp_path / "killed"
    cmd = [sys.executable, "-m", "eecl_lite", "train", *config_to_argv(config), "--out", str(store), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = store / config.run_id()
    deadline = time.time() + 120
    while not checkpoint_files(store, config.run_id()) or len(pd.read_csv(folder / "evals.csv")) < 5:
        assert proc.poll() is None, "training ended before it could be killed"
        assert time.time() < deadline
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (folder / "result.json").exists()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)
    for name in ("evals.csv", "episodes.csv"):
        assert (folder / name).read_bytes() == (reference / name).read_bytes()


def test_budget_not_multiple_of_eval_every_still_ends_with_an_evaluation(tmp_path):
    evals = pd.read_csv(train(pendulum(total_steps=500), tmp_path) / "evals.csv")
    assert evals["step"].tolist() == [0, 400, 500]


def test_training_does_not_depend_on_the_budget(tmp_path):
    """The ablations reuse the first steps of longer runs; that is only valid if this holds."""
    short = pd.read_csv(train(pendulum("eecl", total_steps=400), tmp_path) / "evals.csv")
    long = pd.read_csv(train(pendulum("eecl", total_steps=800), tmp_path) / "evals.csv")
    pd.testing.assert_frame_equal(short, long[long["step"] <= 400])


def test_ensure_trains_only_what_the_store_lacks(tmp_path):
    from eecl_lite.store import ensure, is_done, load_evals

    configs = [pendulum(seed=0), pendulum(seed=1)]
    train(configs[0], tmp_path)
    stamp = (tmp_path / configs[0].run_id() / "result.json").stat().st_mtime_ns
    ensure(configs, tmp_path, workers=2)
    assert all(is_done(c, tmp_path) for c in configs)
    assert (tmp_path / configs[0].run_id() / "result.json").stat().st_mtime_ns == stamp
    assert set(load_evals(configs, tmp_path)["seed"]) == {0, 1}


@pytest.mark.slow
def test_lift_run_killed_halfway_resumes_to_the_uninterrupted_logs(tmp_path):
    """The issue's acceptance check on real robosuite: 3000 steps, kill -9 after 1500, rerun;
    the logs end byte-identical to an uninterrupted run's (timers aside, they are in result.json)."""
    config = RunConfig(env="Lift", method="eecl", seed=0, total_steps=3000, eval_every=1000, eval_episodes=1,
                       horizon=250, checkpoint_every=500)  # fmt: skip
    store = tmp_path / "killed"
    cmd = [sys.executable, "-m", "eecl_lite", "train", *config_to_argv(config), "--out", str(store), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = store / config.run_id()
    deadline = time.time() + 1800
    while not checkpoint_files(store, config.run_id()) or len(pd.read_csv(folder / "episodes.csv")) < 6:  # 1500 steps
        assert proc.poll() is None and time.time() < deadline
        time.sleep(0.5)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (folder / "result.json").exists()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=1800)
    episodes, evals = pd.read_csv(folder / "episodes.csv"), pd.read_csv(folder / "evals.csv")
    assert episodes["episode"].tolist() == list(range(12)) and episodes["step"].tolist() == list(range(250, 3001, 250))
    assert evals["step"].tolist() == [0, 1000, 2000, 3000]
    assert episodes["n_novel"].is_monotonic_increasing and (folder / "result.json").exists()
    reference = train(config, tmp_path / "uninterrupted")
    for name in ("evals.csv", "episodes.csv"):
        assert (folder / name).read_bytes() == (reference / name).read_bytes()


class Recorder:
    """Wraps run_env and ReplayBuffer.add to see exactly what the loop observes and stores."""

    def __init__(self, monkeypatch):
        import eecl_lite.train as train_module
        from eecl_lite.envs import run_env
        from eecl_lite.replay_buffer import ReplayBuffer

        self.observed, self.stored, self.envs = [], [], 0
        recorder = self

        def recording_env(*args, **kwargs):
            env = run_env(*args, **kwargs)
            recorder.envs += 1
            if recorder.envs % 2 == 0:
                return env  # the evaluation environment is not recorded

            class Recording(type(env)):
                pass

            reset, step = env.reset, env.step

            def rec_reset(**kw):
                obs, info = reset(**kw)
                recorder.observed.append(("reset", obs.copy(), 0.0))
                return obs, info

            def rec_step(action):
                out = step(action)
                recorder.observed.append(("step", out[0].copy(), float(out[1])))
                return out

            env.reset, env.step = rec_reset, rec_step
            return env

        add = ReplayBuffer.add

        def rec_add(buffer, state, action, reward, next_state, terminated):
            recorder.stored.append((np.array(state), float(reward), np.array(next_state), bool(terminated)))
            return add(buffer, state, action, reward, next_state, terminated)

        monkeypatch.setattr(train_module, "run_env", recording_env)
        monkeypatch.setattr(ReplayBuffer, "add", rec_add)


@pytest.mark.parametrize("method", ["eecl", "eecl-authors-code"])
def test_stored_reward_is_env_reward_plus_the_bonus_of_the_right_state(tmp_path, monkeypatch, method):
    from eecl_lite import EECL

    rec = Recorder(monkeypatch)
    config = pendulum(method, total_steps=400, threshold=0.5)  # selective: some states are not novel
    train(config, tmp_path)
    modules = [EECL(3, 0.5, 0.75, 0.997, 1000)] + ([EECL(3, 0.5, 0.5, 0.999, 1000)] if method != "eecl" else [])
    steps = [(obs, r) for kind, obs, r in rec.observed if kind == "step"]
    states = [obs for kind, obs, _ in rec.observed]  # s_0, s_1, ... with resets in between
    current = [states[i - 1] for i, (kind, _, _) in enumerate(rec.observed) if kind == "step"]  # the s of each step
    assert len(rec.stored) == len(steps) == 400
    for (s, stored_r, s2, terminated), (obs, r), s_before in zip(rec.stored, steps, current):
        probe = obs if method == "eecl" else s_before  # the paper scores s', the authors' code s
        np.testing.assert_array_equal(s2, obs)
        np.testing.assert_array_equal(s, s_before)
        assert stored_r == pytest.approx(r + sum(m.bonus(probe) for m in modules), abs=1e-5)
        assert not terminated  # Pendulum only truncates: the target must keep bootstrapping
    assert 0 < sum(m.n_novel for m in modules[:1]) < 400


def test_a_wall_is_stored_as_a_terminal_state_and_a_time_limit_is_not(tmp_path):
    """not_done is 0 exactly where the environment terminated (the target must not bootstrap past
    a wall) and 1 at every time limit (running out of time is not a terminal state)."""
    from eecl_lite.checkpoints import checkpoint_dir, load_latest

    config = pendulum("eecl", env=WallEnv.register(), total_steps=1600, eval_every=800)
    train(config, tmp_path, stop_at=1200)
    state, _, _ = load_latest(checkpoint_dir(tmp_path, config.run_id()))
    buffer = state["buffer"]
    ends = np.cumsum([row["length"] for row in state["episodes"]]) - 1  # each episode's last transition
    walls = np.abs(buffer["next_state"][ends, 0]) >= 0.5
    assert walls.any() and not walls.all()  # both endings happened
    assert all(row["length"] == WallEnv.HORIZON for row, wall in zip(state["episodes"], walls) if not wall)
    not_done = buffer["not_done"][:, 0]
    assert (not_done[ends[walls]] == 0).all() and (not_done[ends[~walls]] == 1).all()
    assert int((not_done == 0).sum()) == int(walls.sum())  # and nowhere else
