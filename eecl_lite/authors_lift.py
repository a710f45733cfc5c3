"""The authors' environment: robosuite 1.4.0's Panda Lift as their ``main.py`` builds it.

Their code (commit ``1020b15``) runs ``suite.make("Lift", robots=["Panda"],
controller_configs=suite.load_controller_config(default_controller="JOINT_VELOCITY"),
has_renderer=False, use_camera_obs=False, horizon=300, reward_shaping=True, control_freq=20)`` on
robosuite 1.4.0, so robosuite's default ``hard_reset=True`` rebuilds the MuJoCo model at every
reset. robosuite 1.4.0 and 1.5.2 cannot share a process; this module runs only under the
interpreter ``make setup-authors`` makes (``authors_python()``), and the sweep starts this
setting's runs with it.

robosuite 1.4.0 has no seeded reset: the cube's size (redrawn with each rebuilt model), its
placement and the robot's joint noise all come from numpy's global generator. So each seeded
reset runs with that generator seeded by the episode's seed, and the caller's global stream is
put back afterwards: two resets with one seed give the same state, and nothing else in the
process sees its numbers move. The observation is the 42-D set already named in
``envs.OBSERVATION_PARTS["robosuite-1.4.0"]``, concatenated in robosuite's own order (its
``object-state`` then ``robot0_proprio-state``, as its GymWrapper does); the wrapper itself needs
``gym==0.23`` and is not used.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from eecl_lite.config import ConfigError

__all__ = ["ROBOSUITE_VERSION", "AuthorsLiftEnv", "make_authors_lift", "authors_python", "PARTS", "seeded_global_numpy"]

#: The controllers robosuite 1.4.0's ``load_controller_config`` knows (the authors used JOINT_VELOCITY).
CONTROLLERS = ("JOINT_VELOCITY", "JOINT_POSITION", "JOINT_TORQUE", "OSC_POSE", "OSC_POSITION", "IK_POSE")
#: The robosuite the authors' requirements.txt pins.
ROBOSUITE_VERSION = "1.4.0"
#: The observation parts, in the order of robosuite 1.4.0's object-state then robot0_proprio-state.
PARTS = (
    "cube_pos", "cube_quat", "gripper_to_cube_pos",
    "robot0_joint_pos_cos", "robot0_joint_pos_sin", "robot0_joint_vel",
    "robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "robot0_gripper_qvel",
)  # fmt: skip
_ROOT = Path(__file__).resolve().parent.parent
#: Overrides where the authors' interpreter is (default: ``.venv-authors/bin/python`` of this checkout).
PYTHON_VARIABLE = "EECL_LITE_AUTHORS_PYTHON"


def authors_python() -> str:
    """The interpreter with robosuite 1.4.0 (made by ``make setup-authors``).

    :raises ConfigError: it does not exist yet.
    """
    path = os.environ.get(PYTHON_VARIABLE) or str(_ROOT / ".venv-authors" / "bin" / "python")
    if not Path(path).is_file():
        raise ConfigError(f"setting: the authors' setting runs under robosuite {ROBOSUITE_VERSION}'s own interpreter, and {path} does not exist; "
                          f"run `make setup-authors` (or set {PYTHON_VARIABLE})")  # fmt: skip
    return path


@contextlib.contextmanager
def seeded_global_numpy(seed: int | None) -> Iterator[None]:
    """numpy's global generator seeded with ``seed`` inside the block (robosuite 1.4.0 draws from
    it), and the caller's state restored on exit. ``seed=None`` leaves it alone."""
    if seed is None:
        yield
        return
    saved = np.random.get_state()
    np.random.seed(int(seed) % 2**32)
    try:
        yield
    finally:
        np.random.set_state(saved)


def _import_robosuite_140() -> Any:
    try:
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            import robosuite
    except ImportError as err:
        raise ImportError(f"the authors' setting needs robosuite {ROBOSUITE_VERSION}: run `make setup-authors` ({err})") from err
    if robosuite.__version__ != ROBOSUITE_VERSION:
        raise ConfigError(f"setting: the authors' setting needs robosuite {ROBOSUITE_VERSION}, this interpreter ({sys.executable}) has "
                          f"{robosuite.__version__}; run it with {_ROOT / '.venv-authors' / 'bin' / 'python'} (`make setup-authors` makes it)")  # fmt: skip
    import logging

    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    return robosuite


class AuthorsLiftEnv(gym.Env):
    """robosuite 1.4.0's Lift as a ``gymnasium.Env``: seeded resets, ``info['is_success']``, the
    42-D observation in float32. The horizon is the ``TimeLimit`` around it (a truncation)."""

    metadata = {"render_modes": []}

    def __init__(self, raw: Any) -> None:
        self.robosuite_env = raw
        self.observation_set = "robosuite-1.4.0"
        self.accelerated: list[str] = []  # no fast backend here (envs.LiftEnv's attribute, for the same callers)
        obs = raw._get_observations(force_update=True)
        self.layout = [(name, int(np.asarray(obs[name]).size)) for name in PARTS]
        dim = sum(n for _, n in self.layout)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        low, high = raw.action_spec
        self.action_space = gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        with seeded_global_numpy(seed):
            obs = self.robosuite_env.reset()  # hard_reset=True: the model is rebuilt, cube size included
        return self._observe(obs), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, _, info = self.robosuite_env.step(np.asarray(action, dtype=np.float64))
        info = dict(info)
        info["is_success"] = bool(self.robosuite_env._check_success())
        return self._observe(obs), float(reward), False, False, info

    def close(self) -> None:
        self.robosuite_env.close()

    @staticmethod
    def _observe(obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([np.asarray(obs[name], dtype=np.float64).ravel() for name in PARTS]).astype(np.float32)


def make_authors_lift(*, horizon: int = 300, reward_shaping: bool = True, control_freq: int = 20, controller: str = "JOINT_VELOCITY",
                      seed: int = 0) -> gym.Env:  # fmt: skip
    """The authors' Lift (robosuite 1.4.0, Panda, ``hard_reset=True``), truncated at ``horizon``.

    :param seed: seeds what robosuite draws while building the env (the first model's cube).
    :raises ConfigError: another robosuite is installed, or ``controller`` is not one of 1.4.0's.
    """
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller: robosuite {ROBOSUITE_VERSION} has no controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    suite = _import_robosuite_140()
    with seeded_global_numpy(seed):
        raw = suite.make(
            "Lift",
            robots=["Panda"],
            controller_configs=suite.load_controller_config(default_controller=controller),
            has_renderer=False,
            has_offscreen_renderer=False,
            use_camera_obs=False,
            horizon=horizon,
            reward_shaping=reward_shaping,
            control_freq=control_freq,
            ignore_done=True,  # the TimeLimit below truncates at the horizon instead
            hard_reset=True,  # robosuite's default, which the authors' suite.make kept
        )
    return gym.wrappers.TimeLimit(AuthorsLiftEnv(raw), max_episode_steps=horizon)
