"""The paper's own setting: robosuite 1.4.0's Panda Lift as the authors' ``main.py`` builds it
(``eecl_lite.authors_lift``), with joint-velocity control, 300-step episodes and robosuite's hard
resets, in the interpreter ``make setup-authors`` makes (1.4.0 and 1.5.2 cannot share a process).

Only the unmodified backend exists for it, and its standardisation was never measured (the fixed
one is the benchmark setting's), so neither is offered.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from eecl_lite.authors_lift import CONTROLLERS, authors_python, make_authors_lift
from eecl_lite.config import RunConfig
from eecl_lite.task import Task, register

#: The fields a run in this setting sets, as the authors' main.py builds Lift.
FIELDS: dict[str, Any] = {"setting": "authors", "controller": "JOINT_VELOCITY", "horizon": 300, "reward_shaping": True,
                          "control_freq": 20, "observation_set": "robosuite-1.4.0", "env_backend": "robosuite"}  # fmt: skip


def make(config: RunConfig, render_size: int | None = None) -> gym.Env:
    if render_size is not None:
        raise ValueError("render_size: the authors' setting has no renderer")
    return make_authors_lift(horizon=config.horizon, reward_shaping=config.reward_shaping, control_freq=config.control_freq,
                             controller=config.controller, seed=config.seed)  # fmt: skip


TASK = register(Task(name="lift-authors", env="Lift", setting="authors", make=make, label="Lift (robosuite 1.4.0, JOINT_VELOCITY, horizon 300)",
                     observation_sets=("robosuite-1.4.0",), controllers=CONTROLLERS, backends=("robosuite",),
                     identical_backends=("robosuite",), python=authors_python, doc=__doc__ or ""))  # fmt: skip
