"""The paper's own setting as configuration: its run ids, the authors' TD3 deviations one by one,
and the mechanism logs that change no number (robosuite 1.4.0 itself: tests/test_authors_setting.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from eecl_lite import RunConfig
from eecl_lite.checkpoints import checkpoint_dir, load_latest
from eecl_lite.config import AUTHORS_TD3, ConfigError, TD3Config
from eecl_lite.tasks.lift_authors import FIELDS as AUTHORS_SETTING
from eecl_lite.paper_setting import arm, late_window_steps, runs
from eecl_lite.replay_buffer import Batch
from eecl_lite.td3 import TD3
from eecl_lite.train import train

#: The plan's run ids (book/08_plan_paper_setting.md), pinned before the first of them started.
PLAN_IDS = [
    "Lift-td3-s3-fd29d64cb0", "Lift-eecl-authors-code-s3-2ec704cb5b", "Lift-td3-s4-e4c920b3bd", "Lift-eecl-authors-code-s4-919edf8ec9",
    "Lift-td3-s0-9b805fb061", "Lift-eecl-s0-7a602bdcc7", "Lift-td3-s1-af7e6683fd", "Lift-eecl-s1-72f531de04",
    "Lift-td3-s2-a3f718d80a", "Lift-eecl-s2-c4349eea94", "Lift-td3-s3-2f96bf3508", "Lift-eecl-s3-a7886645ce",
    "Lift-td3-s4-814c2130d9", "Lift-eecl-s4-e93c36d897",
    "Lift-td3-s0-ed04a5c179", "Lift-eecl-authors-code-s0-2c59bc17a3", "Lift-td3-s1-defac03693", "Lift-eecl-authors-code-s1-10c3dda48f",
    "Lift-td3-s2-76ab796eee", "Lift-eecl-authors-code-s2-56d0bacb09",
]  # fmt: skip


def test_the_paper_setting_run_ids_are_pinned():
    assert [c.run_id() for _, c in runs("paper")] == PLAN_IDS


def test_the_plan_runs_are_the_authors_environment_with_the_paper_or_the_authors_td3():
    for group, c in runs("paper"):
        assert (c.setting, c.controller, c.horizon, c.observation_set, c.reward_shaping, c.control_freq) == (
            "authors", "JOINT_VELOCITY", 300, "robosuite-1.4.0", True, 20)
        authors = c.method == "eecl-authors-code" or group in ("authors-code", "literal")
        assert (c.td3.hidden_sizes == (256, 128)) == authors and c.td3.terminal_at_horizon == authors
        if group != "literal":  # 5,000 steps have no late window
            assert all(c.evaluates_at(s) for s in late_window_steps(c.total_steps, c.eval_every))
        assert c.mechanism_at[-1] == c.total_steps and all(c.evaluates_at(s) for s in c.mechanism_at)


def test_the_setting_enters_the_id_and_the_benchmark_ids_stay():
    bench = RunConfig(method="eecl", observation_set="robosuite-1.4.0")
    assert bench.replace(setting="benchmark").run_id() == bench.run_id()
    assert RunConfig(method="eecl", **AUTHORS_SETTING).run_id() != bench.replace(controller="JOINT_VELOCITY", horizon=300, env_backend="robosuite").run_id()
    assert bench.replace(mechanism_at=(0,)).run_id() == bench.run_id()  # a log that changes no number


@pytest.mark.parametrize("change, field", [({"setting": "authors"}, "controller"), ({**AUTHORS_SETTING, "env_backend": "fast"}, "env_backend"),
                                           ({**AUTHORS_SETTING, "observation_set": "robosuite-1.5.2"}, "observation_set"),
                                           ({"setting": "1.4"}, "setting"), ({"mechanism_at": (7,)}, "mechanism_at")])  # fmt: skip
def test_an_inconsistent_setting_is_refused_naming_the_field(change, field):
    with pytest.raises(ConfigError, match=field):
        RunConfig(**change)


def test_the_authors_variant_sets_every_deviation_and_each_is_off_by_default():
    default, authors = TD3Config(), TD3Config(**AUTHORS_TD3)
    assert set(AUTHORS_TD3) == {"hidden_sizes", "start_action_std", "learning_starts", "expl_noise_shared", "policy_noise_shared", "terminal_at_horizon"}
    for name, value in AUTHORS_TD3.items():
        assert getattr(authors, name) == value != getattr(default, name)
    assert arm("authors' TD3", 0, 300_000).td3 == authors


def _agent(**changes) -> TD3:
    torch.manual_seed(0)
    return TD3(3, -10 * np.ones(4, np.float32), 10 * np.ones(4, np.float32), TD3Config(hidden_sizes=(16, 16), **changes))


def test_shared_exploration_noise_is_one_value_added_to_every_dimension():
    state = np.zeros(3, np.float32)
    for shared in (True, False):
        agent = _agent(expl_noise_shared=shared)
        noise = agent.explore(state, np.random.default_rng(0)) - agent.select_action(state)
        assert np.allclose(noise, noise[0]) == shared


def test_shared_smoothing_noise_is_one_value_per_batch():
    # Every sample has the same s': with one noise value per batch their targets coincide.
    batch = Batch(*(torch.zeros(64, n) for n in (3, 4, 1, 3)), torch.ones(64, 1))
    for shared in (True, False):
        agent = _agent(policy_noise_shared=shared, policy_noise=2.0, noise_clip=5.0)
        target = agent.target_q(batch)
        assert bool(torch.all(target == target[0])) == shared


def _pendulum(**td3) -> RunConfig:
    base = RunConfig(env="Pendulum-v1", method="td3", total_steps=600, eval_every=200, eval_episodes=1, checkpoint_every=200)
    return base.replace(hidden_sizes=(16, 16), batch_size=16, start_steps=100, **td3)


def _checkpoint(tmp_path, config: RunConfig) -> dict:
    train(config, tmp_path, stop_at=400)  # stops at step 400, an episode end, with a checkpoint
    state, _, _ = load_latest(checkpoint_dir(tmp_path, config.run_id()))
    return state


def test_gaussian_warm_up_actions_centre_on_zero_with_their_std(tmp_path):
    actions = _checkpoint(tmp_path, _pendulum(start_action_std=0.1))["buffer"]["action"][:100]  # Pendulum's half-range is 2
    assert abs(actions.mean()) < 0.05 and 0.15 < actions.std() < 0.25
    uniform = _checkpoint(tmp_path / "u", _pendulum())["buffer"]["action"][:100]
    assert uniform.std() > 0.9


def test_learning_waits_for_learning_starts_transitions(tmp_path):
    for starts, first in ((0, 101), (300, 300)):
        state = _checkpoint(tmp_path / str(starts), _pendulum(learning_starts=starts))
        assert state["agent"]["total_it"] == state["t"] - first + 1


def test_the_horizons_end_is_stored_as_terminal_only_when_asked(tmp_path):
    for flag in (True, False):
        not_done = _checkpoint(tmp_path / str(flag), _pendulum(terminal_at_horizon=flag))["buffer"]["not_done"][:400, 0]
        assert (not_done[199] == 0) == flag and not_done[:199].all()  # Pendulum truncates at 200 and never terminates


def test_mechanism_logs_change_no_number_and_log_the_probes(tmp_path):
    import pandas as pd

    plain = train(_pendulum(), tmp_path / "plain")
    logged = train(_pendulum().replace(mechanism_at=(0, 200, 600)), tmp_path / "logged")
    for name in ("evals.csv", "episodes.csv", "eval_episodes.csv"):
        assert (plain / name).read_bytes() == (logged / name).read_bytes()
    q = pd.read_csv(logged / "q_probe.csv")
    assert sorted(set(q["step"])) == [0, 200, 600] and q["mc_return"].lt(0).all()  # Pendulum's rewards are negative
    dead = pd.read_csv(logged / "dead_units.csv")
    assert sorted(set(dead["step"])) == [200, 600] and set(dead["network"]) == {"actor", "q1", "q2"}
    assert (dead["dead"] <= dead["units"]).all()
