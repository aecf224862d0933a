"""Kinematic handover motions: a :class:`HandoverPlan` (where the object starts, the grasp, where it
is handed over, the timing) expanded into a :class:`~hoi_gym.human.scene.HandoverScene`.

The hand rests beside the table, reaches the pre-grasp (a curve through a point above it, so it comes
down onto the object instead of sweeping through it), closes to the grasp, then carries the object
rigidly: a straight lift, a curve to the handover pose, optionally a pause on the way, then holds
still. Every segment follows a minimum-jerk time profile (zero velocity and acceleration at both
ends); orientations are interpolated on the sphere and written as wrist Euler angles continuous
from frame to frame. All frames are world (HandoverSim's, :mod:`hoi_gym.human.subjects`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hoi_gym import frames
from hoi_gym.hand import HAND_DOF, pose_from_qpos
from hoi_gym.human.scene import HandoverScene

RATE_HZ = 30.0
VIA_HEIGHT = 0.08  # the reach passes this far above the pre-grasp, the carry lifts this far first [m]


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile 10 s³ − 15 s⁴ + 6 s⁵ of normalized time ``s`` in [0, 1]."""
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


def bezier(p0: np.ndarray, via: np.ndarray, p1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(len(s), 3) points of the quadratic Bézier curve from ``p0`` to ``p1`` pulled towards ``via``."""
    s = np.asarray(s, dtype=np.float64)[:, None]
    return (1 - s) ** 2 * p0 + 2 * s * (1 - s) * via + s ** 2 * p1


@dataclass(frozen=True)
class HandoverPlan:
    """What a handover scene is made from. Poses are world: ``object_pos`` (3,) / ``object_quat``
    (4, wxyz) where the object rests on the table; ``grasp_qpos`` (51,) the hand grasping it there;
    ``pregrasp_qpos`` (51,) the pre-grasp start; ``rest_qpos`` (51,) the hand at rest;
    ``handover_pos`` / ``handover_quat`` the object's pose at the handover. Durations [s]:
    ``rest``, ``reach``, ``close``, ``carry``, a ``pause`` at fraction ``pause_at`` of the carry (0:
    none), then ``hold`` (the scene goes on this long after the human stops)."""

    side: str
    object_name: str
    subject: str
    object_pos: np.ndarray
    object_quat: np.ndarray
    grasp_qpos: np.ndarray
    pregrasp_qpos: np.ndarray
    rest_qpos: np.ndarray
    handover_pos: np.ndarray
    handover_quat: np.ndarray
    rest: float = 0.3
    reach: float = 1.1
    close: float = 0.5
    carry: float = 1.3
    pause: float = 0.0
    pause_at: float = 0.5
    hold: float = 0.5
    meta: dict = field(default_factory=dict)

    ARRAYS = {"object_pos": 3, "object_quat": 4, "grasp_qpos": HAND_DOF, "pregrasp_qpos": HAND_DOF,
              "rest_qpos": HAND_DOF, "handover_pos": 3, "handover_quat": 4}
    DURATIONS = ("rest", "reach", "close", "carry", "pause", "pause_at", "hold")


def expand(plan: HandoverPlan, rate_hz: float = RATE_HZ) -> HandoverScene:
    """The scene of ``plan`` sampled at ``rate_hz``; ``stop_time`` is the end of the carry."""
    dt = 1.0 / rate_hz
    hand_q, obj_p, obj_r = [], [], []  # per segment: (n, 51) joints, (n, 3) object positions, object rotations
    start_obj = frames.rotation(plan.object_quat)

    def steps(duration: float) -> np.ndarray:
        """Normalized times of a segment's frames after its first (its start is the last one's end)."""
        n = max(int(round(duration * rate_hz)), 1)
        return np.arange(1, n + 1) / n

    def still(q: np.ndarray, pos: np.ndarray, rot: Rotation, duration: float) -> None:
        n = int(round(duration * rate_hz))
        if n:
            hand_q.append(np.repeat(q[None], n, 0)), obj_p.append(np.repeat(pos[None], n, 0))
            obj_r.append(Rotation.concatenate([rot] * n))

    def move_hand(q0: np.ndarray, q1: np.ndarray, duration: float, via: np.ndarray | None = None) -> None:
        s = minimum_jerk(steps(duration))
        (p0, quat0, _), (p1, quat1, _) = pose_from_qpos(q0), pose_from_qpos(q1)
        q = np.empty((len(s), HAND_DOF))
        q[:, :3] = bezier(p0, p1 if via is None else via, p1, s) if via is not None else p0 + s[:, None] * (p1 - p0)
        q[:, 3:6] = _euler(Slerp([0, 1], Rotation.concatenate([frames.rotation(quat0), frames.rotation(quat1)]))(s))
        q[:, 6:] = q0[6:] + s[:, None] * (q1[6:] - q0[6:])
        hand_q.append(q), obj_p.append(np.repeat(plan.object_pos[None], len(s), 0))
        obj_r.append(Rotation.concatenate([start_obj] * len(s)))

    def carry(s: np.ndarray, pos: np.ndarray, rot: Rotation) -> None:
        """The object at positions ``pos`` (n, 3) and rotations ``rot`` (n), the hand rigidly with it."""
        wrist_pos, wrist_quat, fingers = pose_from_qpos(plan.grasp_qpos)
        move = rot * start_obj.inv()
        q = np.empty((len(s), HAND_DOF))
        q[:, :3] = pos + move.apply(wrist_pos - plan.object_pos)
        q[:, 3:6] = _euler(move * frames.rotation(wrist_quat))
        q[:, 6:] = fingers
        hand_q.append(q), obj_p.append(pos), obj_r.append(rot)

    rest_q = plan.rest_qpos.copy()
    hand_q.append(rest_q[None]), obj_p.append(plan.object_pos[None]), obj_r.append(Rotation.concatenate([start_obj]))
    still(rest_q, plan.object_pos, start_obj, plan.rest)
    move_hand(rest_q, plan.pregrasp_qpos, plan.reach, via=plan.pregrasp_qpos[:3] + (0.0, 0.0, VIA_HEIGHT))
    move_hand(plan.pregrasp_qpos, plan.grasp_qpos, plan.close)
    # the carry path: lift, then a curve to the handover pose; a pause splits it in two
    lifted = plan.object_pos + (0.0, 0.0, VIA_HEIGHT)
    path = lambda u: bezier(plan.object_pos, lifted, plan.handover_pos, u)  # noqa: E731
    turn = Slerp([0, 1], Rotation.concatenate([start_obj, frames.rotation(plan.handover_quat)]))
    stops = [0.0, plan.pause_at, 1.0] if plan.pause > 0 else [0.0, 1.0]
    for k, (a, b) in enumerate(zip(stops[:-1], stops[1:])):
        u = a + (b - a) * minimum_jerk(steps(plan.carry * (b - a)))
        carry(u, path(u), turn(u))
        if k == 0 and plan.pause > 0:
            carry(np.full(1, b), path(np.full(1, b)), turn([b]))  # the first pause frame, then still
            still(hand_q[-1][-1], obj_p[-1][-1], obj_r[-1][-1:], plan.pause - 1.0 / rate_hz)
    stop = (sum(len(q) for q in hand_q) - 1) * dt
    still(hand_q[-1][-1], obj_p[-1][-1], obj_r[-1][-1:], plan.hold)
    qpos = np.concatenate(hand_q)
    _continuous_euler(qpos)
    return HandoverScene(plan.side, plan.object_name, plan.subject, dt, qpos, np.concatenate(obj_p),
                         frames.quat_of(Rotation.concatenate(obj_r)).reshape(-1, 4), stop,
                         {**plan.meta, "rate_hz": rate_hz})


def _euler(rot: Rotation) -> np.ndarray:
    """(n, 3) intrinsic XYZ Euler angles of ``rot`` (made continuous over the whole scene later)."""
    return np.atleast_2d(rot.as_euler("XYZ"))


def _continuous_euler(qpos: np.ndarray) -> None:
    """Make the wrist Euler angles of ``qpos`` (T, 51) continuous in place: each frame on the branch
    nearest the one before, so a PD target never swings the wrist the long way round."""
    for t in range(1, len(qpos)):
        qpos[t, 3:6] = frames.nearest_euler_xyz(Rotation.from_euler("XYZ", qpos[t, 3:6]), qpos[t - 1, 3:6])
