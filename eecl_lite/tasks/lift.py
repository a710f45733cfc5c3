"""The study's task: robosuite 1.5.2's Panda Lift in its benchmark setting (``hard_reset=False``).

Both backends give the same numbers bit for bit (``eecl_lite.fast_lift``; tests/test_fast_lift.py
replays one action sequence in both), so the backend is not part of a run's id. The fixed state
standardisation was measured here (``eecl_lite.standardize``).
"""

from __future__ import annotations

import gymnasium as gym

from eecl_lite.config import OBSERVATION_SETS, RunConfig
from eecl_lite.envs import make_env
from eecl_lite.task import Task, register


def make(config: RunConfig, render_size: int | None = None) -> gym.Env:
    return make_env("Lift", horizon=config.horizon, reward_shaping=config.reward_shaping, control_freq=config.control_freq,
                    controller=config.controller, render_size=render_size, seed=config.seed, observation_set=config.observation_set,
                    env_backend=config.env_backend)  # fmt: skip


TASK = register(Task(name="lift", env="Lift", setting="benchmark", make=make, label="Lift (robosuite 1.5.2, OSC_POSE, horizon 500)",
                     observation_sets=OBSERVATION_SETS, standardized=True, doc=__doc__ or ""))  # fmt: skip
