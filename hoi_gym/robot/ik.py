"""Panda control (SPEC §3): delta end-effector pose actions -> joint targets by differential IK,
held by the arm's joint PD (its position actuators); gripper open / close.

Action: 6 floats in [-1, 1]: translation (3) and Euler angles (3) of the new end-effector pose in
the current one (the ``hand`` frame), scaled to at most ``MAX_TRANSLATION`` per axis and
``MAX_ROTATION`` per angle; the angles turn about the hand's fixed x, y, z axes in that order
(R = Rz Ry Rx, GA-DDPG's ``euler2mat``, which HandoverSim's policies use).

IK, on a robot-only copy of the Panda with its base at the origin, so other bodies of the scene
never enter the problem; its constraints: Franka's joint limits, its joint velocity limits over one
action period, and a distance of at least ``min_self_distance`` between the hand / fingers and the
links they can fold onto. Two solvers of the same weighted least-squares step:
- ``mink``: a QP per iteration (solved by daqp) with those three as constraints;
- ``dls``: the same damped least-squares step assembled from MuJoCo's world-frame Jacobians (the
  pose error as the translation and rotation vector in the base frame, mink's as the SE(3) log in
  the hand frame: the same step for small errors), with the joint position and velocity limits as
  bounds (:func:`bounded_step`: a Cholesky solve, daqp only where a bound binds) and the
  self-collision limit applied to the step's result instead of its linearization
  (:func:`keeps_clear`; distances from ``mj_collision`` of the IK copy, which collides only
  ``SELF_PAIRS``, its collision geoms carrying a margin). Where the step breaks it, mink's step is
  taken instead, cut to the first of ``SHORTENINGS`` that leaves no self-overlap.
The Levenberg-Marquardt damping makes an unreachable target give the nearest reachable pose (in the
weighted pose error) instead of a diverging solve.
"""

from __future__ import annotations

import itertools
from typing import Sequence

import daqp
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
SOLVERS = ("dls", "mink")
# the default: as accurate as mink on the env's actions (benchmarks/handover_ik.py) at 0.4x its time a solve
DEFAULT_SOLVER = "dls"
CONVERGED = 1e-4  # pose error norm (m and rad together) at which a solve stops
MINK_DAMPING = 1e-3  # the global Levenberg-Marquardt damping of both solvers' step
CONFIGURATION_GAIN = 0.95  # of the distance to a joint limit one IK iteration may cover (mink's default)
SELF_DETECTION = 0.05  # [m] self-distance below which the self-collision limit acts
SELF_GAIN = 0.85  # of the self-distance above the minimum one IK iteration may close (mink's default)
# dls' fallback, mink's step, is cut to the first of these fractions that leaves no self-overlap (its
# linearized limit lets a long step through a link: 6 mm in a test, 2 cm in an expert's rollout)
SHORTENINGS = np.array([1.0, 2.0, 4.0, 8.0])
_LINKS, _EE = tuple(f"link{i}" for i in range(8)), ("hand", "leftfinger", "rightfinger")
# the body pairs that can touch: the hand and fingers and the links they can fold onto (the adjacent
# ones cannot, and link 5 - link 7 is excluded as in the physics: add_panda)
SELF_PAIRS = ((_LINKS[:4], _LINKS[5:] + _EE), (_LINKS[4:5], _LINKS[6:] + _EE), (_LINKS[5:6], _EE))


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


def pose_error(pos: np.ndarray, quat: np.ndarray, target_pos: np.ndarray, target_quat: np.ndarray) -> np.ndarray:
    """World-frame error (6,) from a pose (pos (3,), quat (4,) wxyz) to a target pose: the translation
    (3,) [m] and the rotation vector (3,) [rad] that carry the pose onto the target."""
    local, error = np.empty(3), np.empty(6)
    mujoco.mju_subQuat(local, target_quat, quat)  # quat * exp(local) = target_quat, in the pose's frame
    mujoco.mju_rotVecQuat(error[3:], local, quat)
    error[:3] = target_pos - pos
    return error


def log_jacobian(rotvec: np.ndarray) -> np.ndarray:
    """(3, 3) J with log(exp(rotvec) exp(delta)) = rotvec + J delta to first order in delta (3,): the
    inverse of SO(3)'s right Jacobian at ``rotvec`` (3,) [rad]."""
    x, y, z = rotvec
    skew, angle = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]), np.sqrt(rotvec @ rotvec)
    # the coefficient of skew^2: 1 / angle^2 - (1 + cos) / (2 angle sin), its series (1 / 12 + ...) near 0
    second = 1.0 / 12.0 if angle < 1e-6 else 1.0 / angle ** 2 - (1.0 + np.cos(angle)) / (2.0 * angle * np.sin(angle))
    out = 0.5 * skew + second * skew @ skew
    out.flat[::4] += 1.0
    return out


def bounded_step(hessian: np.ndarray, gradient: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The step dq (n,) minimising 0.5 dq^T H dq - g^T dq (hessian H (n, n) positive definite,
    gradient g (n,)) within lower <= dq <= upper (n,) each: the free minimum (a Cholesky solve)
    where it lies within the bounds, else daqp's solution of the bounded problem."""
    factor, dq = hessian.copy(), np.empty(len(gradient))
    mujoco.mju_cholFactor(factor, 0.0)
    mujoco.mju_cholSolve(dq, factor, gradient)
    if np.all((lower <= dq) & (dq <= upper)):
        return dq
    n = len(gradient)  # daqp: bounds only (no rows of general constraints)
    dq, _, status, _ = daqp.solve(hessian, -gradient, np.zeros((0, n)), upper, lower, np.zeros(n, dtype=np.intc))
    return dq if status > 0 else np.zeros(n)  # (infeasible only if a bound excluded 0: then no step)


def keeps_clear(before: np.ndarray, after: np.ndarray, minimum: float, gain: float) -> np.ndarray:
    """Whether a step that takes pair distances from ``before`` to ``after`` [m] (same shapes) keeps
    mink's collision-avoidance limit, applied to the step's result rather than to its
    linearization: no pair closes by more than ``gain`` of its distance above ``minimum``, nor at
    all below it (bool, the shape of the distances)."""
    return after >= np.minimum(before, minimum + (1.0 - gain) * (before - minimum))


def gripper_targets(closed: bool) -> np.ndarray:
    """Finger joint targets (2,) [m]: ``FINGER_CLOSED`` (past closed: the PD squeezes what is between
    the fingers) or ``FINGER_OPEN`` each."""
    return np.full(2, FINGER_CLOSED if closed else FINGER_OPEN)


class PandaController:
    """Joint targets for one Panda of a compiled scene (built with :func:`add_panda`).

    iterations: IK iterations per solve, each integrating ``period / iterations`` seconds of joint
    velocity (so one solve moves each joint at most its velocity limit times ``period``); it stops
    early once the pose error is below ``CONVERGED``. orientation_cost: weight of 1 rad against 1 m
    of position error. posture_cost: a pull towards the start configuration that picks among the
    arm's redundant solutions (7 joints, 6-D task). solver: 'dls' or 'mink' (module docstring).
    """

    def __init__(self, model: mujoco.MjModel, index: PandaIndex, iterations: int = 20,
                 period: float = ACTION_PERIOD, orientation_cost: float = 1.0, posture_cost: float = 1e-3,
                 lm_damping: float = 1.0, min_self_distance: float = 0.005, solver: str = DEFAULT_SOLVER):
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
        self.index, self.iterations, self.dt, self.solver = index, iterations, period / iterations, solver
        p = index.prefix
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        bits = [(int(model.geom_contype[g]), int(model.geom_conaffinity[g]))  # the scene's, which mink's pairs read
                for g in (model.geom(p + "link0_col").id, model.geom(p + "leftfinger_col").id)]
        add_panda(spec, base_pos=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0), prefix=p, collision=bits[0],
                  finger_collision=bits[1])
        checked = {frozenset((a, b)) for group in SELF_PAIRS for a, b in itertools.product(*group)}
        for a, b in itertools.combinations(_LINKS + _EE, 2):  # mj_collision of the IK copy: SELF_PAIRS only
            if frozenset((a, b)) not in checked and {a, b} != {"link5", "link7"}:
                spec.add_exclude(bodyname1=p + a, bodyname2=p + b)
        self.ik_model = m = spec.compile()
        self._ik = PandaIndex.of(m, p)
        self._arm = slice(self._ik.arm_dof[0], self._ik.arm_dof[-1] + 1)  # the arm's qpos and dofs, the first 7
        # a step keeps the self-collision limit wherever every pair stays this far apart (keeps_clear
        # from the detection distance), so mj_collision needs to report only the pairs nearer
        self._clear = min_self_distance + (1.0 - SELF_GAIN) * (SELF_DETECTION - min_self_distance)
        m.geom_margin[m.geom_contype > 0] = self._clear
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_MULTICCD  # one contact (the distance) a pair
        self.configuration = mink.Configuration(m)
        self._scratch = mujoco.MjData(m)  # dls' candidate configurations
        self.task = mink.FrameTask(p + "hand", "body", position_cost=1.0, orientation_cost=orientation_cost,
                                   lm_damping=lm_damping)
        self.posture = mink.PostureTask(m, cost=posture_cost)
        geoms = {b: np.flatnonzero((m.geom_bodyid == m.body(p + b).id) & (m.geom_contype > 0)).tolist()
                 for b in _LINKS + _EE}
        pairs = [([g for b in group for g in geoms[b]], [g for b in other for g in geoms[b]])
                 for group, other in SELF_PAIRS]
        self.limits = [
            mink.ConfigurationLimit(m, gain=CONFIGURATION_GAIN),
            mink.VelocityLimit(m, {p + n: v for n, v in zip(ARM_JOINTS, JOINT_VELOCITY_LIMITS)}),
            mink.CollisionAvoidanceLimit(m, pairs, gain=SELF_GAIN, minimum_distance_from_collisions=min_self_distance,
                                         collision_detection_distance=SELF_DETECTION),
        ]
        self._min_self_distance = min_self_distance
        self._lo, self._hi = np.array(JOINT_LIMITS).T
        self._max_step = np.array(JOINT_VELOCITY_LIMITS) * self.dt  # [rad] per iteration
        self._cost = np.repeat([1.0, orientation_cost], 3)  # (6,) weights of the pose error
        self._posture_cost, self._lm_damping = posture_cost, lm_damping
        self._jac, self._fromto = np.zeros((6, m.nv)), np.empty(6)
        d = self.configuration.data  # views fetched once (each MjData attribute access makes a new array)
        self._qpos, self._hand_pos, self._hand_quat = d.qpos, d.xpos[self._ik.hand_body], d.xquat[self._ik.hand_body]
        self._target = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))  # of the last solve, in the base frame
        self._posture = self._qpos.copy()  # the start of the last solve (nq,)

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
        scene_qpos, q = data.qpos, np.zeros(self.ik_model.nq)
        q[self._arm] = np.minimum(np.maximum(scene_qpos[self.index.arm_qpos] if start is None else start, self._lo),
                                  self._hi)
        q[self._ik.finger_qpos] = np.minimum(np.maximum(scene_qpos[self.index.finger_qpos], 0.0), FINGER_OPEN)
        self.configuration.update(q)
        self._target, self._posture = (local_pos, local_quat), q
        for _ in range(self.iterations):
            error = pose_error(self._hand_pos, self._hand_quat, *self._target)
            if error @ error < CONVERGED ** 2:
                break
            step = self._dls_step(error) if self.solver == "dls" else None
            if step is None or not self._keeps_clear(step):
                step = self._mink_step()  # mink's, where dls' would come too near the arm itself ...
                if step is not None and self.solver == "dls":  # ... as far as it keeps off the arm itself
                    step = next((s for s in step / SHORTENINGS[:, None] if self._keeps_clear(s, floor=True)), None)
                if step is None:
                    break
            self._qpos[self._arm] += step
            self.configuration.update()
        return np.minimum(np.maximum(self._qpos[self._arm], self._lo), self._hi)

    def _dls_step(self, error: np.ndarray) -> np.ndarray:
        """The arm's dls step (7,) [rad] from the configuration, whose pose error (6,) is ``error``."""
        q = self._qpos[self._arm]
        mujoco.mj_jacBody(self.ik_model, self.configuration.data, self._jac[:3], self._jac[3:], self._ik.hand_body)
        jac = self._jac[:, self._arm]
        jac[3:] = log_jacobian(error[3:]) @ jac[3:]  # the rotation error's own rate (the pose error is a log)
        weighted_jac, weighted = self._cost[:, None] * jac, self._cost * error
        hessian = weighted_jac.T @ weighted_jac
        hessian.flat[::len(q) + 1] += MINK_DAMPING + self._lm_damping * (weighted @ weighted) + self._posture_cost ** 2
        gradient = weighted_jac.T @ weighted - self._posture_cost ** 2 * (q - self._posture[self._arm])
        return bounded_step(hessian, gradient, np.maximum(-self._max_step, CONFIGURATION_GAIN * (self._lo - q)),
                            np.minimum(self._max_step, CONFIGURATION_GAIN * (self._hi - q)))

    def _mink_step(self) -> np.ndarray | None:
        """The arm's mink step (7,) [rad] from the configuration; None where its constraints conflict."""
        self.posture.set_target(self._posture)
        self.task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(self._target[1]), self._target[0]))
        try:
            v = mink.solve_ik(self.configuration, [self.task, self.posture], self.dt, "daqp", damping=MINK_DAMPING,
                              limits=self.limits)
        except mink.NoSolutionFound:  # conflicting constraints: keep the last feasible step
            return None
        return v[self._arm] * self.dt

    def _keeps_clear(self, step: np.ndarray, floor: bool = False) -> bool:
        """Whether the arm's ``step`` (7,) from the configuration keeps mink's self-collision limit
        (:func:`keeps_clear` on the ``SELF_PAIRS`` geoms nearer than ``self._clear`` after it), or
        with ``floor`` only no overlap of them."""
        m, d, after = self.ik_model, self.configuration.data, self._scratch
        after.qpos = self._qpos
        after.qpos[self._arm] += step
        mujoco.mj_kinematics(m, after)
        mujoco.mj_collision(m, after)
        if not after.ncon:
            return True
        near = [(a, b, dist) for (a, b), dist in zip(after.contact.geom[:after.ncon].tolist(),
                                                     after.contact.dist[:after.ncon].tolist()) if dist < self._clear]
        if floor:
            return all(dist >= 0.0 for *_, dist in near)
        before = [mujoco.mj_geomDistance(m, d, a, b, SELF_DETECTION, self._fromto) for a, b, _ in near]
        return bool(keeps_clear(np.array(before), np.array([dist for *_, dist in near]), self._min_self_distance,
                                SELF_GAIN).all())

    def residual(self) -> tuple[float, float]:
        """Position [m] and rotation [rad] error of the last :meth:`joint_targets` solve."""
        error = pose_error(self._hand_pos, self._hand_quat, *self._target)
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
