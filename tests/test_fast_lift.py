"""The fast Lift step is robosuite's own, bit for bit: observations, rewards, terminated,
truncated and is_success, over seeded episodes of random and of scripted reach-grasp-lift
actions (contacts and a lifted cube included), for every observation set."""

import numpy as np
import pytest

from eecl_lite import RunConfig
from eecl_lite.config import OBSERVATION_SETS
from eecl_lite.envs import episode_seed, make_env, observation_layout
from eecl_lite.train import train


def scripted(layout):
    """Reach above the cube, descend, close the gripper, lift: a P-controller on the observation."""
    offsets = dict(zip([n for n, _ in layout], np.cumsum([0] + [k for _, k in layout])))
    g2c = slice(offsets["gripper_to_cube_pos"], offsets["gripper_to_cube_pos"] + 3)  # cube minus eef

    def act(obs, t):
        to_cube = obs[g2c].astype(np.float64)
        a = np.zeros(7, dtype=np.float32)
        if t < 50:
            a[:3], a[6] = np.clip(10 * (to_cube + [0, 0, 0.06]), -1, 1), -1
        elif t < 90:
            a[:3], a[6] = np.clip(10 * (to_cube + [0, 0, -0.005]), -1, 1), -1
        elif t < 110:
            a[6] = 1
        else:
            a[2], a[6] = 0.6, 1
        return a

    return act


def exact_state(env):
    """robosuite's own float64 observation (before LiftEnv's float32 cast) and the physics state."""
    raw = env.unwrapped.robosuite_env
    observed = raw._get_observations()  # the observables' current values; samples nothing
    data = raw.sim.data._data
    return [np.asarray(v, dtype=np.float64).ravel() for v in observed.values()] + [data.qpos.copy(), data.qvel.copy(), data.ctrl.copy(), np.array([data.time])]


def rollouts(backend, observation_set, policy, episodes, horizon, seed=0):
    env = make_env("Lift", horizon=horizon, seed=seed, observation_set=observation_set, env_backend=backend)
    if backend == "fast":  # the flattened substeps must really be in use, or the comparison is vacuous
        assert {"substeps without a new action flattened", "observable timers advanced without sampling"} <= set(env.unwrapped.accelerated)
    act = scripted(observation_layout(env)) if policy == "scripted" else None
    rng = np.random.default_rng(seed)
    out = []
    for j in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed, j))
        steps, done, t = [obs], False, 0
        while not done:
            a = act(obs, t) if act else rng.uniform(-1, 1, 7).astype(np.float32)
            obs, r, term, trunc, info = env.step(a)
            steps.append((obs, r, term, trunc, info["is_success"], exact_state(env)))
            done, t = term or trunc, t + 1
        out.append(steps)
    env.close()
    return out


def assert_identical(a, b):
    for ep_a, ep_b in zip(a, b, strict=True):
        assert np.array_equal(ep_a[0], ep_b[0])
        for (oa, ra, ta, ua, sa, xa), (ob, rb, tb, ub, sb, xb) in zip(ep_a[1:], ep_b[1:], strict=True):
            assert np.array_equal(oa, ob) and ra == rb and ta == tb and ua == ub and sa == sb
            assert len(xa) == len(xb) and all(np.array_equal(u, v) for u, v in zip(xa, xb))


@pytest.mark.parametrize("observation_set", OBSERVATION_SETS)
@pytest.mark.parametrize("policy", ["random", "scripted"])
def test_fast_lift_step_is_robosuites_bit_for_bit(observation_set, policy):
    fast = rollouts("fast", observation_set, policy, episodes=2, horizon=150)
    assert_identical(fast, rollouts("robosuite", observation_set, policy, episodes=2, horizon=150))


def test_acceleration_survives_resets_without_stacking():
    """Each reset builds new controllers; the shortcuts are rebuilt on robosuite's own methods,
    never wrapped around the previous reset's."""
    env = make_env("Lift", horizon=20, seed=0, observation_set="robosuite-1.4.0")
    first = list(env.unwrapped.accelerated)
    for k in range(3):
        env.reset(seed=k)
    assert env.unwrapped.accelerated == first
    raw = env.unwrapped.robosuite_env
    assert raw._pre_action.__wrapped__.func is type(raw)._pre_action
    assert raw._update_observables.__wrapped__.func is type(raw)._update_observables


def test_after_every_reset_only_the_action_substep_runs_robosuites_own_code(monkeypatch):
    """Each reset rebuilds the controllers; if the flat substeps were not rebuilt with them, the
    fallback would quietly run robosuite's code at all 25 substeps (same numbers, lost speed)."""
    env = make_env("Lift", horizon=20, seed=0, observation_set="robosuite-1.4.0")
    cls = type(env.unwrapped.robosuite_env)
    calls, real = [], cls._pre_action
    monkeypatch.setattr(cls, "_pre_action", lambda self, action, policy_step=False: (calls.append(policy_step), real(self, action, policy_step))[1])
    for k in range(3):
        env.reset(seed=k)  # re-accelerates, on the counting method
        calls.clear()
        for _ in range(2):
            env.step(np.zeros(7, dtype=np.float32))
        assert calls == [True, True], f"after reset {k}: robosuite's substep code ran {len(calls)} times in 2 steps"


def test_a_controller_set_up_it_does_not_reproduce_keeps_robosuites_substeps():
    """The flat substeps reproduce one set-up (OSC in the base frame, uncoupled, no interpolator);
    anything else is left to robosuite's own code rather than approximated."""
    from eecl_lite.fast_lift import _lean_substeps

    env = make_env("Lift", horizon=20, seed=0, observation_set="robosuite-1.4.0")
    raw = env.unwrapped.robosuite_env
    arm = raw.robots[0].composite_controller.part_controllers["right"]
    assert _lean_substeps(raw) is not None
    arm.uncoupling = False
    assert _lean_substeps(raw) is None
    arm.uncoupling, arm.input_ref_frame = True, "world"
    assert _lean_substeps(raw) is None


def test_scripted_policy_makes_contact_and_lifts_the_cube():
    """The scripted episodes cover what random actions rarely reach: a grasp and a lifted cube."""
    episodes = rollouts("robosuite", "robosuite-1.5.2", "scripted", episodes=2, horizon=150)
    assert any(step[4] for ep in episodes for step in ep[1:])


@pytest.mark.slow
@pytest.mark.parametrize("observation_set", OBSERVATION_SETS)
@pytest.mark.parametrize("policy", ["random", "scripted"])
def test_fast_lift_step_is_robosuites_over_ten_full_episodes(observation_set, policy):
    fast = rollouts("fast", observation_set, policy, episodes=10, horizon=200, seed=3)
    assert_identical(fast, rollouts("robosuite", observation_set, policy, episodes=10, horizon=200, seed=3))


def test_a_short_lift_run_writes_the_same_logs_on_either_backend(tmp_path):
    config = RunConfig(env="Lift", method="eecl", total_steps=300, eval_every=150, eval_episodes=1, horizon=75,
                       observation_set="robosuite-1.4.0", state_sample_every=50).replace(start_steps=100)  # fmt: skip
    a = train(config.replace(env_backend="fast"), tmp_path / "fast")
    b = train(config.replace(env_backend="robosuite"), tmp_path / "robosuite")
    assert a.name == b.name  # the backend is not part of the run's id
    for name in ("evals.csv", "episodes.csv", "eval_episodes.csv", "states.npy"):
        assert (a / name).read_bytes() == (b / name).read_bytes()
