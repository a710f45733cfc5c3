"""Any registered Gymnasium id with a continuous (Box) action space, e.g. ``Pendulum-v1``: the
robosuite fields mean nothing for it and leave its runs' ids."""

from __future__ import annotations

import gymnasium as gym

from eecl_lite.config import ConfigError, RunConfig
from eecl_lite.task import Task, register


def make(config: RunConfig, render_size: int | None = None) -> gym.Env:
    if render_size is not None:
        raise ConfigError(f"render_size: only Lift runs render frames, not {config.env}")
    env = gym.make(config.env)
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ConfigError(f"env: {config.env} has a {type(env.action_space).__name__} action space; TD3 needs a continuous (Box) one")
    return env


TASK = register(Task(name="gymnasium", env=None, setting="benchmark", make=make, label="a Gymnasium task", robosuite_fields=False,
                     doc=__doc__ or ""))  # fmt: skip
