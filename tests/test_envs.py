"""Environments: robosuite Lift behind the Gymnasium API, seeded resets, clear errors."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from eecl_lite import ConfigError, RunConfig
from eecl_lite.envs import make_env, run_env
from eecl_lite.train import train


@pytest.fixture(scope="module")
def lift():
    env = make_env("Lift", horizon=20)
    yield env
    env.close()


def test_lift_has_gymnasium_api_and_paper_shapes(lift):
    obs, info = lift.reset(seed=0)
    assert obs.shape == (60,) and obs.dtype == np.float32 and isinstance(info, dict)
    assert lift.action_space.shape == (7,)  # OSC_POSE arm + gripper
    out = lift.step(np.zeros(7, dtype=np.float32))
    assert len(out) == 5 and isinstance(out[1], float) and "is_success" in out[4]


def test_lift_horizon_is_a_truncation_not_a_termination(lift):
    lift.reset(seed=0)
    for t in range(20):
        _, _, terminated, truncated, _ = lift.step(np.zeros(7, dtype=np.float32))
        assert not terminated
        assert truncated == (t == 19)


def test_lift_reset_is_a_function_of_its_seed(lift):
    a, _ = lift.reset(seed=5)
    lift.reset(seed=6)
    b, _ = lift.reset(seed=5)
    c, _ = lift.reset(seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_gymnasium_id_works_and_discrete_one_is_refused():
    env = make_env("Pendulum-v1")
    assert env.action_space.shape == (1,)
    with pytest.raises(ConfigError, match="continuous"):
        make_env("CartPole-v1")


def test_unknown_environment_is_named_in_the_error():
    with pytest.raises(ConfigError, match="Lfit"):
        make_env("Lfit")


def test_missing_robosuite_error_says_how_to_install():
    code = "import sys; sys.modules['robosuite'] = None\nfrom eecl_lite.envs import make_env\nmake_env('Lift')"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "make setup" in proc.stderr and "pip install robosuite" in proc.stderr


def test_smoke_training_on_lift_writes_a_complete_run(tmp_path):
    config = RunConfig(env="Lift", method="eecl", total_steps=300, eval_every=150, eval_episodes=1, horizon=100).replace(start_steps=100)
    folder = train(config, tmp_path)
    evals = pd.read_csv(folder / "evals.csv")
    episodes = pd.read_csv(folder / "episodes.csv")
    assert evals["step"].tolist() == [0, 150, 300] and evals["length_mean"].eq(100).all()
    assert len(episodes) == 3 and (episodes["bonus_sum"] > 0).all() and episodes["n_novel"].is_monotonic_increasing


def test_lift_episode_start_does_not_depend_on_earlier_episodes(lift):
    """What makes a resumed Lift run match an uninterrupted one: a fresh env built with the same
    seed starts episode k exactly where a long-used one does, despite hard_reset=False."""
    fresh = make_env("Lift", horizon=20)
    a, _ = fresh.reset(seed=5)
    lift.reset(seed=1)
    for _ in range(20):
        lift.step(np.ones(7, dtype=np.float32))
    b, _ = lift.reset(seed=5)
    np.testing.assert_array_equal(a, b)


def test_lift_construction_seed_fixes_the_cube_size():
    """robosuite draws the cube's edge once, at construction; unseeded it would differ per process."""

    def cube_half_size(seed):
        env = make_env("Lift", horizon=20, seed=seed)
        size = env.get_wrapper_attr("robosuite_env").cube.size.copy()
        env.close()
        return size

    np.testing.assert_array_equal(cube_half_size(3), cube_half_size(3))
    assert not np.array_equal(cube_half_size(3), cube_half_size(4))


def test_robosuite_1_4_0_observation_set_is_the_exact_subset_of_the_full_observation():
    """42 entries, the parts robosuite 1.4.0 had, bit for bit those of the 1.5.2 observation."""
    from eecl_lite.envs import OBSERVATION_PARTS, observation_layout

    full, small = make_env("Lift", horizon=20, seed=3), make_env("Lift", horizon=20, seed=3, observation_set="robosuite-1.4.0")
    assert small.observation_space.shape == (42,)
    assert [name for name, _ in observation_layout(small)] == list(OBSERVATION_PARTS["robosuite-1.4.0"])
    keep = small.get_wrapper_attr("_keep")
    a, _ = full.reset(seed=5)
    b, _ = small.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert np.array_equal(a[keep], b)
        action = rng.uniform(-1, 1, 7).astype(np.float32)
        a, *_ = full.step(action)
        b, *_ = small.step(action)


def test_a_run_env_asked_for_frames_of_a_gymnasium_run_says_only_lift_renders():
    with pytest.raises(ConfigError, match="render_size: only Lift runs render frames, not Pendulum-v1"):
        run_env(RunConfig(env="Pendulum-v1"), render_size=32)
    assert run_env(RunConfig(env="Pendulum-v1")).spec.id == "Pendulum-v1"


def test_the_authors_joint_velocity_arm_controller_fails_at_construction_in_robosuite_1_5_2():
    """Chapter 4 (difference 10) says the authors' controller cannot be built on this robosuite;
    should a release fix that, this fails and the row must say so."""
    import robosuite as suite
    from robosuite.controllers import load_composite_controller_config

    config = load_composite_controller_config(controller="BASIC", robot="Panda")
    config["body_parts"]["right"] = {**config["body_parts"]["right"], "type": "JOINT_VELOCITY"}
    with pytest.raises(AttributeError, match="torque_compensation"):
        suite.make("Lift", robots="Panda", controller_configs=config, has_renderer=False, has_offscreen_renderer=False,
                   use_camera_obs=False, hard_reset=False)
