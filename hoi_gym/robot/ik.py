"""Panda control (SPEC §3): delta end-effector pose actions -> joint targets by differential IK,
held by the arm's joint PD (its position actuators); gripper open / close.

Action: 6 floats in [-1, 1]: translation (3) and Euler angles (3) of the new end-effector pose in
the current one (the ``hand`` frame), scaled to at most ``MAX_TRANSLATION`` per axis and
``MAX_ROTATION`` per angle; the angles turn about the hand's fixed x, y, z axes in that order
(R = Rz Ry Rx, GA-DDPG's ``euler2mat``, which HandoverSim's policies use).

IK: mink (a QP per iteration, solved by daqp) on a robot-only copy of the Panda with its base at
the origin, so other bodies of the scene never enter the problem. Its constraints: Franka's joint
limits, its joint velocity limits over one action period, and a distance of at least
``min_self_distance`` between the hand / fingers and the links they can fold onto. Its
Levenberg-Marquardt damping makes an unreachable target give the nearest reachable pose (in the
weighted pose error) instead of a diverging solve.
"""

from __future__ import annotations

from typing import Sequence

import mink
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym.robot.layout import ACTION_PERIOD, FINGER_OPEN
from hoi_gym.robot.panda import (ARM_JOINTS, FINGER_CLOSED, JOINT_LIMITS, JOINT_VELOCITY_LIMITS, PandaIndex,
                                 add_panda)

MAX_TRANSLATION = 0.06  # [m] per axis and action
MAX_ROTATION = np.pi / 6  # [rad] per Euler angle and action
ACTION_DIM = 6


def action_to_delta(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scale an action (6,) in [-1, 1] (clipped) to the pose change in the end-effector frame:
    (translation (3,) [m], quaternion (4,) wxyz). ValueError on a wrong shape or a non-finite value."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action: expected shape ({ACTION_DIM},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action: non-finite values {a}")
    a = np.clip(a, -1.0, 1.0)
    quat = np.empty(4)
    # frames.quat_from_rpy (fixed axes x, y, z) bit for bit within +-MAX_ROTATION, in 0.6 us instead of scipy's 72
    mujoco.mju_euler2Quat(quat, a[3:] * MAX_ROTATION, "XYZ")
    return a[:3] * MAX_TRANSLATION, quat


def action_to_target(action: np.ndarray, ee_pos: np.ndarray, ee_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World target (pos (3,), quat (4,) wxyz) of an action (6,) applied in the end-effector
    frame (ee_pos, ee_quat, in the world): T_target = T_ee T_delta."""
    dpos, dquat = action_to_delta(action)
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, np.asarray(ee_quat, dtype=np.float64))
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, np.asarray(ee_quat, dtype=np.float64), dquat)
    return np.asarray(ee_pos, dtype=np.float64) + rot.reshape(3, 3) @ dpos, quat


def gripper_targets(closed: bool) -> np.ndarray:
    """Finger joint targets (2,) [m]: ``FINGER_CLOSED`` (past closed: the PD squeezes what is between
    the fingers) or ``FINGER_OPEN`` each."""
    return np.full(2, FINGER_CLOSED if closed else FINGER_OPEN)


class PandaController:
    """Joint targets for one Panda of a compiled scene (built with :func:`add_panda`).

    iterations: IK iterations per solve, each integrating ``period / iterations`` seconds of joint
    velocity (so one solve moves each joint at most its velocity limit times ``period``); it stops
    early once the pose error is below 1e-4. orientation_cost: weight of 1 rad against 1 m of
    position error. posture_cost: a pull towards the start configuration that picks among the arm's
    redundant solutions (7 joints, 6-D task).
    """

    def __init__(self, model: mujoco.MjModel, index: PandaIndex, iterations: int = 20,
                 period: float = ACTION_PERIOD, orientation_cost: float = 1.0, posture_cost: float = 1e-3,
                 lm_damping: float = 1.0, min_self_distance: float = 0.005):
        self.index, self.iterations, self.dt = index, iterations, period / iterations
        p = index.prefix
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        add_panda(spec, base_pos=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0), prefix=p, collision=(0, 0),
                  finger_collision=(0, 0))
        self.ik_model = spec.compile()
        self._ik = PandaIndex.of(self.ik_model, p)
        for g in range(self.ik_model.ngeom):  # the scene's collision bits, which the self-collision limit reads
            scene_geom = model.geom(self.ik_model.geom(g).name).id
            self.ik_model.geom_contype[g] = model.geom_contype[scene_geom]
            self.ik_model.geom_conaffinity[g] = model.geom_conaffinity[scene_geom]
        self.configuration = mink.Configuration(self.ik_model)
        self.task = mink.FrameTask(p + "hand", "body", position_cost=1.0, orientation_cost=orientation_cost,
                                   lm_damping=lm_damping)
        self.posture = mink.PostureTask(self.ik_model, cost=posture_cost)
        ee = [p + n for n in ("hand_col", "leftfinger_col", "rightfinger_col", "leftfinger_pad", "rightfinger_pad")]
        link = [f"{p}link{i}_col" for i in range(8)]
        # every pair that can touch; mink leaves out the adjacent ones, and link 5 - link 7 is
        # excluded as in the physics (add_panda)
        pairs = [(link[:4], link[5:] + ee), ([link[4]], link[6:] + ee), ([link[5]], ee)]
        self.limits = [
            mink.ConfigurationLimit(self.ik_model),
            mink.VelocityLimit(self.ik_model, {p + n: v for n, v in zip(ARM_JOINTS, JOINT_VELOCITY_LIMITS)}),
            mink.CollisionAvoidanceLimit(self.ik_model, pairs, minimum_distance_from_collisions=min_self_distance,
                                         collision_detection_distance=0.05),
        ]
        self._lo, self._hi = np.array(JOINT_LIMITS).T

    def ee_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """World pose (pos (3,), quat (4,) wxyz) of the end-effector (``hand``) frame."""
        return data.xpos[self.index.hand_body].copy(), data.xquat[self.index.hand_body].copy()

    def joint_targets(self, data: mujoco.MjData, target_pos: Sequence[float], target_quat: Sequence[float],
                      start: np.ndarray | None = None) -> np.ndarray:
        """Arm joint targets (7,) within Franka's limits that bring the hand frame to the world pose
        (target_pos (3,), target_quat (4,) wxyz), or as near as the limits allow, starting from
        the scene's current arm and finger joints (or the arm joints ``start`` (7,)); the pose
        error left is :meth:`residual`."""
        pos, quat = data.xpos[self.index.bodies[0]], data.xquat[self.index.bodies[0]]  # the base, link0
        inv_pos, inv_quat = np.empty(3), np.empty(4)
        mujoco.mju_negPose(inv_pos, inv_quat, pos, quat)
        local_pos, local_quat = np.empty(3), np.empty(4)  # the target in the base frame
        mujoco.mju_mulPose(local_pos, local_quat, inv_pos, inv_quat, np.asarray(target_pos, dtype=np.float64),
                           np.asarray(target_quat, dtype=np.float64))
        q = np.zeros(self.ik_model.nq)
        q[self._ik.arm_qpos] = np.clip(data.qpos[self.index.arm_qpos] if start is None else start, self._lo, self._hi)
        q[self._ik.finger_qpos] = np.clip(data.qpos[self.index.finger_qpos], 0.0, FINGER_OPEN)
        self.configuration.update(q)
        self.posture.set_target(q)
        self.task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(local_quat), local_pos))
        for _ in range(self.iterations):
            try:
                v = mink.solve_ik(self.configuration, [self.task, self.posture], self.dt, "daqp",
                                  damping=1e-3, limits=self.limits)
            except mink.NoSolutionFound:  # conflicting constraints: keep the last feasible step
                break
            v[self._ik.finger_dof] = 0.0
            self.configuration.integrate_inplace(v, self.dt)
            if np.linalg.norm(self.task.compute_error(self.configuration)) < 1e-4:
                break
        return np.clip(self.configuration.q[self._ik.arm_qpos], self._lo, self._hi)

    def residual(self) -> tuple[float, float]:
        """Position [m] and rotation [rad] error of the last :meth:`joint_targets` solve."""
        error = self.task.compute_error(self.configuration)
        return float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))

    def apply(self, data: mujoco.MjData, action: np.ndarray) -> np.ndarray:
        """Set the arm's PD targets (``data.ctrl``) for an action (6,) in [-1, 1]; returns them (7,)."""
        targets = self.joint_targets(data, *action_to_target(action, *self.ee_pose(data)))
        data.ctrl[self.index.arm_actuators] = targets
        return targets

    def set_gripper(self, data: mujoco.MjData, closed: bool) -> None:
        """Command both fingers closed or open (``data.ctrl``)."""
        data.ctrl[self.index.finger_actuators] = gripper_targets(closed)


def target_to_action(ee_pos: np.ndarray, ee_quat: np.ndarray, target_pos: np.ndarray,
                     target_quat: np.ndarray) -> np.ndarray:
    """The action (6,) in [-1, 1] that moves the end-effector (ee_pos (3,), ee_quat (4,) wxyz, world)
    towards the world target pose: :func:`action_to_target`'s inverse where the target lies within
    one action; farther, the translation scaled down to fit ``MAX_TRANSLATION`` per axis (same
    direction) and the rotation shortened about the same axis to fit ``MAX_ROTATION`` per angle."""
    ee_rot = Rotation.from_quat(np.asarray(ee_quat, dtype=np.float64), scalar_first=True)
    local = ee_rot.inv().apply(np.asarray(target_pos, dtype=np.float64) - ee_pos)
    translation = local / max(1.0, np.abs(local).max() / MAX_TRANSLATION)
    turn = (ee_rot.inv() * Rotation.from_quat(np.asarray(target_quat, dtype=np.float64), scalar_first=True)).as_rotvec()
    rpy = Rotation.from_rotvec(turn).as_euler("xyz")
    if np.abs(rpy).max() > MAX_ROTATION:  # the longest fraction of the turn that fits, by bisection
        lo, hi = 0.0, 1.0
        for _ in range(16):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if np.abs(Rotation.from_rotvec(mid * turn).as_euler("xyz")).max() <= MAX_ROTATION \
                else (lo, mid)
        rpy = Rotation.from_rotvec(lo * turn).as_euler("xyz")
    return np.concatenate([translation / MAX_TRANSLATION, rpy / MAX_ROTATION])
