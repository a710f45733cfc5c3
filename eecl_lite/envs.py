"""Environments behind one Gymnasium API: robosuite Panda Lift, or any Gymnasium id.

``make_env`` returns a ``gymnasium.Env`` (``run_env(config)`` the one a run trains in, from every
setting of its config) whose ``step`` gives the 5-tuple
``(obs, reward, terminated, truncated, info)``. For Lift the horizon is a ``TimeLimit``
truncation (robosuite's own ``done`` at the horizon is switched off), so the learner never mistakes
running out of time for a terminal state.

Two seeds make a Lift run reproducible. ``make_env(seed=...)`` fixes what robosuite draws once,
when the model is built: the cube's edge (uniform in 4.0–4.4 cm), which stays for the env's life
because ``hard_reset=False`` never rebuilds the model. ``reset(seed=k)`` then makes the episode's
start (cube placement, robot joint noise) a function of ``k`` alone: robosuite's generator is
reseeded in place.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import sys
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

from eecl_lite.config import ENV_BACKENDS, OBSERVATION_SETS, ConfigError, RunConfig, check_env_id

__all__ = ["make_env", "run_env", "episode_seed", "check_env_id", "LiftEnv", "import_robosuite", "render_frame", "observation_layout",
           "OBSERVATION_PARTS"]  # fmt: skip

#: The parts each observation set keeps, in robosuite's flat order (None: every enabled part).
#: robosuite 1.4.0 (the authors' version; its robots/robot.py and single_arm.py) made
#: joint_pos inactive ("we don't want to include the direct joint pos sensor outputs") and had
#: neither joint_acc nor eef_quat_site; every part it had is computed the same way in 1.5.2.
OBSERVATION_PARTS: dict[str, tuple[str, ...] | None] = {
    "robosuite-1.5.2": None,
    "robosuite-1.4.0": (
        "cube_pos", "cube_quat", "gripper_to_cube_pos",
        "robot0_joint_pos_cos", "robot0_joint_pos_sin", "robot0_joint_vel",
        "robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "robot0_gripper_qvel",
    ),
}  # fmt: skip
assert set(OBSERVATION_PARTS) == set(OBSERVATION_SETS)

INSTALL_HINT = "robosuite is not installed; run `make setup` (or `pip install robosuite==1.5.2 'mujoco>=3.3,<3.4' h5py`)"


def import_robosuite() -> Any:
    """Import robosuite quietly: its import-time warnings (macros file, optional robot models,
    whole-body IK) do not concern Lift and would clutter every notebook."""
    if sys.modules.get("robosuite") is not None:
        return sys.modules["robosuite"]
    try:
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            import robosuite
    except ImportError as err:
        raise ImportError(f"{INSTALL_HINT} ({err})") from err
    logger = logging.getLogger("robosuite_logs")
    for handler in logger.handlers:
        if isinstance(handler, logging.StreamHandler) and not isinstance(handler, logging.FileHandler):
            handler.setStream(sys.stderr)  # the handler captured the redirected stream
    logger.setLevel(logging.ERROR)  # per-construction notes about absent robot parts are noise too
    return robosuite


def episode_seed(base: int, episode: int) -> int:
    """The reset seed of an episode: a function of (base seed, episode index) only."""
    return int(np.random.SeedSequence([base, episode]).generate_state(1)[0])


class LiftEnv(gym.Env):
    """robosuite's Panda Lift as a ``gymnasium.Env``: seeded resets, ``info['is_success']``, an
    observation set, and the metadata and spaces Gymnasium's and SB3's checkers expect.

    It drives robosuite's own GymWrapper (kept as ``gym_wrapper``), so every number it returns is
    robosuite's; ``unwrapped`` is this env, not robosuite's object.
    """

    def __init__(self, gym_wrapper: Any, observation_set: str = "robosuite-1.5.2", render_size: int | None = None) -> None:
        self.gym_wrapper = gym_wrapper
        self.robosuite_env = gym_wrapper.env  # GymWrapper keeps the robosuite environment here
        self.observation_set = observation_set
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": int(self.robosuite_env.control_freq)}
        self.render_mode = "rgb_array" if render_size is not None else None
        self._render_size = render_size
        self.accelerated: list[str] = []  # the fast backend's shortcuts (eecl_lite.fast_lift), if any
        full = _full_layout(self.robosuite_env, gym_wrapper.keys)
        parts = OBSERVATION_PARTS[observation_set]
        self.layout = full if parts is None else [p for p in full if p[0] in parts]
        if parts is not None and [name for name, _ in self.layout] != list(parts):
            raise RuntimeError(f"robosuite's observation lacks parts of {observation_set}: {sorted(set(parts) - {n for n, _ in full})}")
        # Selecting entries copies them exactly, so a subset is bit for bit the same numbers.
        self._keep = None if parts is None else np.concatenate([np.arange(o, o + n) for (name, n), o in zip(full, _offsets(full)) if name in parts])
        dim = sum(n for _, n in self.layout)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self.action_space = gym.spaces.Box(*(b.astype(np.float32) for b in self.robosuite_env.action_spec), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)  # Gymnasium's own generator (unused by robosuite, seeded as checkers expect)
        if seed is not None:
            # The cube placement and robot init noise draw from robosuite_env.rng; the placement
            # sampler holds a reference to that generator, so it is reseeded in place.
            self.robosuite_env.rng.bit_generator.state = np.random.default_rng(int(seed)).bit_generator.state
        obs, info = self.gym_wrapper.reset()
        if self.accelerated:  # robosuite has just built new controllers: shortcut them again
            self.accelerated = _accelerate(self.robosuite_env)
        return self._observe(obs), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.gym_wrapper.step(action)
        info["is_success"] = bool(self.robosuite_env._check_success())
        return self._observe(obs), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        """An RGB frame from the front camera (needs ``make_env(render_size=...)``)."""
        if self.render_mode is None:
            return None
        return render_frame(self, size=self._render_size)

    def close(self) -> None:
        self.gym_wrapper.close()

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        return (obs if self._keep is None else obs[self._keep]).astype(np.float32)


def _accelerate(raw: Any) -> list[str]:
    from eecl_lite.fast_lift import accelerate

    return accelerate(raw)


def _full_layout(raw: Any, keys: list[str]) -> list[tuple[str, int]]:
    """Every enabled part of robosuite's flat observation, in GymWrapper's order."""
    values = raw._get_observations()
    groups: dict[str, list[tuple[str, int]]] = {}
    for name, observable in raw._observables.items():
        if observable.is_enabled() and observable.is_active():
            groups.setdefault(observable.modality, []).append((name, int(np.asarray(values[name]).size)))
    return [part for key in keys for part in groups[key.removesuffix("-state")]]


def _offsets(layout: list[tuple[str, int]]) -> list[int]:
    return [int(o) for o in np.cumsum([0] + [n for _, n in layout])[:-1]]


def make_env(
    env_id: str = "Lift",
    *,
    horizon: int = 500,
    reward_shaping: bool = True,
    control_freq: int = 20,
    controller: str = "BASIC",
    render_size: int | None = None,
    seed: int = 0,
    observation_set: str = "robosuite-1.5.2",
    env_backend: str = "fast",
) -> gym.Env:
    """Build an environment.

    :param env_id: 'Lift' (robosuite Panda Lift) or a registered Gymnasium id.
    :param horizon: Lift: steps before truncation.
    :param reward_shaping: Lift: dense shaped reward instead of the sparse success reward.
    :param control_freq: Lift: control frequency in Hz.
    :param controller: Lift: robosuite composite controller name (BASIC = OSC_POSE + gripper).
    :param render_size: Lift: if set, an offscreen renderer of this many pixels square, for
        ``env.render()`` frames from the front camera (needs ``MUJOCO_GL=egl`` or ``osmesa``).
    :param seed: Lift: seeds robosuite's generator at construction, which draws the cube's size.
        Without it robosuite draws from fresh OS entropy, and a resumed run would get another cube.
    :param observation_set: Lift: which parts of robosuite's observation to keep (``OBSERVATION_PARTS``).
    :param env_backend: Lift: "fast" (robosuite with its repeated per-substep work cut,
        ``eecl_lite.fast_lift``; the same numbers bit for bit) or "robosuite" (unmodified).

    The paper's own setting (robosuite 1.4.0) is another task with its own interpreter: build it
    from a run's config with ``run_env(RunConfig(setting="authors", ...))`` (``eecl_lite/tasks``).
    """
    check_env_id(env_id)
    if env_backend not in ENV_BACKENDS:
        raise ConfigError(f"env_backend: unknown {env_backend!r}; choose one of {', '.join(ENV_BACKENDS)}")
    if observation_set not in OBSERVATION_PARTS:
        raise ConfigError(f"observation_set: unknown {observation_set!r}; choose one of {', '.join(OBSERVATION_PARTS)}")
    if env_id != "Lift":
        env = gym.make(env_id)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ConfigError(f"env: {env_id} has a {type(env.action_space).__name__} action space; TD3 needs a continuous (Box) one")
        return env
    suite = import_robosuite()
    from robosuite.controllers import load_composite_controller_config
    from robosuite.wrappers import GymWrapper

    if render_size is not None:
        os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        controller_config = load_composite_controller_config(controller=controller, robot="Panda")
    except Exception as err:  # robosuite raises several types for an unknown name
        raise ConfigError(f"controller: unknown robosuite controller {controller!r}: {err}") from None
    raw = suite.make(
        "Lift",
        robots="Panda",
        controller_configs=controller_config,
        has_renderer=False,
        has_offscreen_renderer=render_size is not None,
        use_camera_obs=False,
        reward_shaping=reward_shaping,
        control_freq=control_freq,
        horizon=horizon,
        ignore_done=True,  # the TimeLimit below truncates instead
        hard_reset=False,  # a reset keeps the model instead of rebuilding it, and offscreen frames stay correct
        camera_names="frontview",
        camera_heights=render_size or 256,
        camera_widths=render_size or 256,
        seed=int(seed),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # GymWrapper builds float64 boxes; LiftEnv has its own
        env = LiftEnv(GymWrapper(raw), observation_set, render_size)
    if env_backend == "fast":
        env.accelerated = _accelerate(raw)
    return gym.wrappers.TimeLimit(env, max_episode_steps=horizon)


def run_env(config: RunConfig, render_size: int | None = None) -> gym.Env:
    """The environment run ``config`` trains and evaluates in: every setting of its own, so a
    replay of its policy (a video, a rebuilt checkpoint) steps the dynamics it was trained on.
    Its task builds it (``RunConfig.task``, ``eecl_lite/tasks``)."""
    return config.task().make(config, render_size)


def render_frame(env: gym.Env, camera: str = "frontview", size: int = 256) -> np.ndarray:
    """An RGB frame (H, W, 3) of a Lift env made with ``render_size``, upright."""
    raw = env.get_wrapper_attr("robosuite_env")
    frame = raw.sim.render(camera_name=camera, width=size, height=size)
    return np.ascontiguousarray(frame[::-1])


def observation_layout(env: gym.Env) -> list[tuple[str, int]]:
    """The named parts of a Lift observation in flat order, as ``(name, size)`` pairs.

    GymWrapper concatenates the ``object-state`` group, then ``robot0_proprio-state``; each group
    is its enabled observables in robosuite's order (``robot0_joint_acc`` included in the
    1.5.2 set); the observation set then keeps its parts.
    """
    layout = env.get_wrapper_attr("layout")
    if sum(n for _, n in layout) != env.observation_space.shape[0]:
        raise RuntimeError("observation layout does not add up to the observation size")
    return list(layout)
