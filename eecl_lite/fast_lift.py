"""A faster Lift step that is the same environment: robosuite's per-substep work, minus repeats.

robosuite runs its controller in Python at each of the 25 physics substeps of a control step,
and repeats work there whose result cannot change: the robot's action dimension is rebuilt
from the controller's limits three times per substep, sites are looked up by name, and the
site Jacobian is computed twice (once for the velocity, once for the Jacobian itself).
``accelerate`` replaces those pieces on one robosuite env by versions that compute the same
numbers with the same MuJoCo and numpy operations, once, from cached ids. Everything else,
the physics included, is robosuite's own code.

``tests/test_fast_lift.py`` holds the promise: observations, rewards, ``terminated``,
``truncated`` and ``is_success`` are bit for bit those of robosuite's own step, over seeded
episodes of random and of scripted reach-grasp-lift actions, for every observation set.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

__all__ = ["accelerate"]


def accelerate(raw: Any) -> list[str]:
    """Apply the exact shortcuts to robosuite env ``raw`` in place; returns what was applied.

    robosuite builds new controllers at every reset, so this is called again after each one
    (``LiftEnv.reset`` does); the robot's cached action dimension survives resets.
    """
    applied = []
    for robot in raw.robots:
        if not getattr(type(robot), "_eecl_fast", False):
            dim = robot.action_dim  # a constant of the controller configuration
            robot.__class__ = type(f"Fast{type(robot).__name__}", (type(robot),), {"action_dim": dim, "_eecl_fast": True})
        applied.append("robot.action_dim cached")
        composite = robot.composite_controller
        composite.get_controller_base_pose = _base_pose(composite)
        applied.append("composite controller base-pose site ids cached")
        for arm in composite.arms:
            controller = composite.part_controllers[arm]
            if getattr(controller, "num_ref_sites", None) == 1 and isinstance(controller.ref_name, str):
                controller._update_single_reference = _single_reference(controller)
                applied.append(f"{arm} reference site: one Jacobian per substep")
    return applied


def _base_pose(composite: Any) -> Any:
    """``get_controller_base_pose`` with the part-centre site ids looked up once."""
    sim = composite.sim
    parts = {arm: composite.part_controllers[arm] for arm in composite.arms}  # robosuite asks only for arms' poses
    ids = {name: sim.model.site_name2id(f"{c.naming_prefix}{c.part_name}_center") for name, c in parts.items()}

    def get_controller_base_pose(controller_name: str) -> tuple[np.ndarray, np.ndarray]:
        sid = ids[controller_name]
        return np.array(sim.data.site_xpos[sid]), np.array(sim.data.site_xmat[sid].reshape([3, 3]))

    return get_controller_base_pose


def _single_reference(controller: Any) -> Any:
    """The controller's reference-site update (position, orientation, their velocities and
    Jacobians) with the site id cached and its Jacobian computed once instead of twice."""
    sim = controller.sim
    sid = sim.model.site_name2id(controller.ref_name)
    model, data = sim.model._model, sim.data._data
    nv = sim.model.nv
    cols = controller.qvel_index

    def update(name: str, index: int) -> None:
        jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        qvel = sim.data.qvel
        controller.ref_pos[:] = np.array(sim.data.site_xpos[sid])
        controller.ref_ori_mat[:, :] = np.array(sim.data.site_xmat[sid].reshape([3, 3]))
        controller.ref_pos_vel[:] = np.dot(jacp, qvel)
        controller.ref_ori_vel[:] = np.dot(jacr, qvel)
        controller.J_pos[:, :] = jacp[:, cols]
        controller.J_ori[:, :] = jacr[:, cols]
        controller.J_full[:, :] = np.vstack([controller.J_pos, controller.J_ori])

    return update
