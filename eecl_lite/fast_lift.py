"""A faster Lift step that is the same environment: robosuite's per-substep work, minus repeats.

robosuite runs its controller in Python at each of the 25 physics substeps of a control step,
and repeats work there whose result cannot change: the robot's action dimension is rebuilt
from the controller's limits three times per substep, sites are looked up by name, and the
site Jacobian is computed twice (once for the velocity, once for the Jacobian itself).
``accelerate`` replaces those pieces on one robosuite env by versions that compute the same
numbers with the same MuJoCo, numpy and numba operations, once, from cached ids. Two larger
shortcuts follow from the same rule. The 24 substeps of a control step that take no new
action run as one flat function (``_lean_substeps``), and the 13 observables, which share one
clock, sample only at the substeps where robosuite samples them; in between only their timers
advance (``_lean_observables``). The action substep, rewards, resets and the physics are
robosuite's own code.

``tests/test_fast_lift.py`` holds the promise: observations (robosuite's float64 values and
LiftEnv's), rewards, ``terminated``, ``truncated``, ``is_success`` and the physics state
(``qpos``, ``qvel``, ``ctrl``, time) are bit for bit those of robosuite's own step, over seeded
episodes of random and of scripted reach-grasp-lift actions, for every observation set.
"""

from __future__ import annotations

import functools
from typing import Any

import mujoco
import numpy as np
from numpy.core.umath import clip as _clip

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
    pre_action = _lean_substeps(raw)
    if pre_action is not None:
        raw._pre_action = pre_action
        applied.append("substeps without a new action flattened")
    update_observables = _lean_observables(raw)
    if update_observables is not None:
        raw._update_observables = update_observables
        applied.append("observable timers advanced without sampling")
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


def _lean_substeps(raw: Any) -> Any | None:
    """robosuite's ``_pre_action`` with the 24 substeps of a control step that take no new
    action flattened into one function, or None where the controller set-up is not the one
    it reproduces (one robot, OSC in the base frame with uncoupled position and orientation,
    no interpolators, a simple gripper).

    The substep that takes the action runs robosuite's own code. The others compute what
    robosuite's ``robot.control(action, policy_step=False)`` computes, with the same numpy,
    MuJoCo and numba calls in the same order on arrays of the same layout, and skip only
    work whose result cannot change within a control step: the controller's origin pose is
    read once instead of twice, the base site's Jacobian once instead of twice, and the
    gripper's command, a function of its goal alone, is written as the action substep wrote it.
    """
    from robosuite.controllers.composite.composite_controller import CompositeController
    from robosuite.controllers.parts.arm.osc import OperationalSpaceController
    from robosuite.robots.fixed_base_robot import FixedBaseRobot
    from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController
    from robosuite.utils.control_utils import nullspace_torques, opspace_matrices, orientation_error

    if len(raw.robots) != 1 or not raw.lite_physics:
        return None
    robot = raw.robots[0]
    composite = robot.composite_controller
    parts = composite.part_controllers
    arm_name, grip_name = robot.arms[0], f"{robot.arms[0]}_gripper"
    if len(robot.arms) != 1 or list(parts) != [arm_name, grip_name] or not all(robot._enabled_parts.get(p, False) for p in parts):
        return None
    arm, grip = parts[arm_name], parts[grip_name]
    if not (type(arm) is OperationalSpaceController and type(grip) is SimpleGripController and type(composite) is CompositeController):
        return None
    if type(robot).control is not FixedBaseRobot.control:
        return None
    if (arm.interpolator_pos, arm.interpolator_ori, grip.interpolator) != (None, None, None) or arm.input_ref_frame != "base":
        return None
    if not (arm.impedance_mode == "fixed" and arm.uncoupling and arm.lite_physics and arm.num_ref_sites == 1 and isinstance(arm.ref_name, str)):
        return None

    sim = raw.sim
    model, data = sim.model._model, sim.data._data
    nv = sim.model.nv
    site_xpos, site_xmat, qpos, qvel, qfrc_bias, ctrl = data.site_xpos, data.site_xmat, data.qpos, data.qvel, data.qfrc_bias, data.ctrl
    ref_sid = sim.model.site_name2id(arm.ref_name)
    base_sid = sim.model.site_name2id(f"{arm.naming_prefix}{arm.part_name}_center")
    # robosuite indexes with lists; a slice selects the same entries without converting the list
    index = [_as_slice(i) for i in (arm.qpos_index, arm.qvel_index, grip.qpos_index, grip.qvel_index,
                                   robot._ref_actuators_indexes_dict[arm_name], robot._ref_actuators_indexes_dict[grip_name])]  # fmt: skip
    if any(i is None for i in index):
        return None
    arm_q, arm_v, grip_q, grip_v, arm_act, grip_act = index
    arm_low = sim.model.actuator_ctrlrange[arm_act, 0].copy()
    arm_high = sim.model.actuator_ctrlrange[arm_act, 1].copy()
    kp_pos, kp_ori, kd_pos, kd_ori = arm.kp[0:3], arm.kp[3:6], arm.kd[0:3], arm.kd[3:6]
    # MuJoCo zeroes and fills these whole at every call, so they are reused
    jacp, jacr, base_jacp, base_jacr = (np.zeros((3, nv)) for _ in range(4))
    full = np.zeros((nv, nv))
    sample = full[arm.qvel_index, :][:, arm.qvel_index]
    if not sample.flags.f_contiguous:  # the numba kernels see robosuite's mass-matrix layout
        return None
    original = functools.partial(type(raw)._pre_action, raw)  # the class's, not a previous acceleration's
    grip_ctrl: list[np.ndarray] = []  # the action substep's gripper command, reused by the rest

    applied = composite._applied_action_dict

    def pre_action(action: np.ndarray, policy_step: bool = False) -> None:
        # robosuite's own code for the action substep, and whenever the objects this function
        # holds are no longer the env's (a reset that did not re-accelerate, a rebuilt model)
        if policy_step or not grip_ctrl or raw.sim is not sim or robot.composite_controller is not composite or parts.get(arm_name) is not arm:
            original(action, policy_step)
            grip_ctrl[:] = [ctrl[grip_act].copy()]
            return
        # composite.update_state(), twice in robosuite with nothing moving in between
        arm.origin_pos = site_xpos[base_sid].copy()
        arm.origin_ori = site_xmat[base_sid].reshape(3, 3).copy()
        # arm.update(): reference site, joints, mass matrix (lite physics: no forward)
        mujoco.mj_jacSite(model, data, jacp, jacr, ref_sid)
        arm.ref_pos[:] = site_xpos[ref_sid]
        arm.ref_ori_mat[:, :] = site_xmat[ref_sid].reshape(3, 3)
        arm.ref_pos_vel[:] = np.dot(jacp, qvel)
        arm.ref_ori_vel[:] = np.dot(jacr, qvel)
        J_pos, J_ori, J_full = arm.J_pos, arm.J_ori, arm.J_full
        J_pos[:, :] = jacp[:, arm_v]
        J_ori[:, :] = jacr[:, arm_v]
        J_full[:3] = J_pos
        J_full[3:] = J_ori
        joint_pos = arm.joint_pos = qpos[arm_q].copy()
        joint_vel = arm.joint_vel = qvel[arm_v].copy()
        mujoco.mj_fullM(model, full, data.qM)
        mass_matrix = arm.mass_matrix = np.asfortranarray(full[arm_v, arm_v])
        # OSC's run_controller
        origin_ori = arm.origin_ori
        desired_world_pos = arm.origin_pos + np.dot(origin_ori, arm.goal_pos)
        ori_error = orientation_error(np.dot(origin_ori, arm.goal_ori), arm.ref_ori_mat)
        position_error = desired_world_pos - arm.ref_pos
        mujoco.mj_jacSite(model, data, base_jacp, base_jacr, base_sid)
        vel_pos_error = -(arm.ref_pos_vel - np.dot(base_jacp, qvel))
        desired_force = np.multiply(position_error, kp_pos) + np.multiply(vel_pos_error, kd_pos)
        vel_ori_error = -(arm.ref_ori_vel - np.dot(base_jacr, qvel))
        desired_torque = np.multiply(ori_error, kp_ori) + np.multiply(vel_ori_error, kd_ori)
        _, lambda_pos, lambda_ori, nullspace_matrix = opspace_matrices(mass_matrix, J_full, J_pos, J_ori)
        decoupled_wrench = np.concatenate((np.dot(lambda_pos, desired_force), np.dot(lambda_ori, desired_torque)))
        torques = np.dot(J_full.T, decoupled_wrench) + qfrc_bias[arm_v]
        torques += nullspace_torques(mass_matrix, nullspace_matrix, arm.initial_joint, joint_pos, joint_vel)
        arm.torques = torques
        # the gripper's update(); its command does not change within a control step
        grip.joint_pos = qpos[grip_q].copy()
        grip.joint_vel = qvel[grip_v].copy()
        applied.clear()  # what the composite controller's run_controller returns, as robosuite leaves it
        applied[arm_name], applied[grip_name] = torques, grip.vels
        ctrl[arm_act] = _clip(torques, arm_low, arm_high)  # np.clip's own kernel, without its wrappers
        ctrl[grip_act] = grip_ctrl[0]

    pre_action.__wrapped__ = original  # type: ignore[attr-defined]
    return pre_action


def _as_slice(index: Any) -> slice | None:
    """A list of consecutive indices as the slice that selects them, else None."""
    index = [int(i) for i in index]
    return slice(index[0], index[-1] + 1) if index and index == list(range(index[0], index[-1] + 1)) else None


def _lean_observables(raw: Any) -> Any | None:
    """robosuite's ``_update_observables`` that, at substeps where no observable samples or
    resets its timer, only advances the timers. None unless every enabled observable runs on
    the same clock with no delay (then they all sample at the same substeps)."""
    from robosuite.utils.observables import NO_DELAY

    observables = [o for o in raw._observables.values() if o._enabled]
    if not observables:
        return None
    first = observables[0]
    clock = (first._sampling_timestep, first._time_since_last_sample, first._sampled)
    if any((o._sampling_timestep, o._time_since_last_sample, o._sampled) != clock or o._delayer is not NO_DELAY or o._current_delay != 0.0 for o in observables):
        return None
    original = functools.partial(type(raw)._update_observables, raw)
    dt, period = raw.model_timestep, first._sampling_timestep
    sim, table, count = raw.sim, raw._observables, len(raw._observables)

    def update_observables(force: bool = False) -> None:
        elapsed = first._time_since_last_sample + dt  # what each observable's update adds
        stale = raw.sim is not sim or raw._observables is not table or len(table) != count or first._sampling_timestep != period
        if force or stale or (not first._sampled and period - 0.0 >= elapsed) or elapsed >= period:
            original(force=force)
            return
        for o in observables:
            o._time_since_last_sample = elapsed

    update_observables.__wrapped__ = original  # type: ignore[attr-defined]
    return update_observables
