"""Rigid-frame helpers. Quaternions are (4,) wxyz (MuJoCo's convention) everywhere in hoi_gym;
scipy's Rotation (xyzw) does the math, MuJoCo's quaternion functions or plain floats where it runs
every env step. Poses: position (3,) + quaternion (4,) of a frame in its parent (usually the world)."""

from __future__ import annotations

from math import atan2, pi, sqrt

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation


def rotation(quat: np.ndarray) -> Rotation:
    """scipy Rotation from wxyz quaternion(s) (..., 4)."""
    q = np.asarray(quat, dtype=np.float64)
    return Rotation.from_quat(q[..., [1, 2, 3, 0]])


def quat_of(rot: Rotation) -> np.ndarray:
    """wxyz quaternion(s) (..., 4) of a scipy Rotation, canonical sign (w >= 0)."""
    q = rot.as_quat()[..., [3, 0, 1, 2]]
    return np.where(q[..., :1] < 0, -q, q)


def quat_from_matrix(mat: np.ndarray) -> np.ndarray:
    """wxyz quaternion (4,) of a (3, 3) rotation matrix, canonical sign (w >= 0)."""
    return quat_of(Rotation.from_matrix(mat))


def quat_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """wxyz quaternion of URDF roll-pitch-yaw (fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    return quat_of(Rotation.from_euler("xyz", rpy))


def quat_from_euler_xyz(euler: np.ndarray) -> np.ndarray:
    """wxyz quaternion of intrinsic XYZ Euler angles (three nested hinges x, y, z, as the wrist)."""
    return quat_of(Rotation.from_euler("XYZ", euler))


def nearest_euler_xyz(rot: Rotation, near: np.ndarray) -> np.ndarray:
    """Intrinsic XYZ Euler angles (3,) of ``rot`` closest to ``near`` (3,): of the two branches
    (a, b, c) and (a + pi, pi - b, c + pi), each angle shifted by whole turns to lie within pi of
    ``near``'s, the one nearer in the max norm. Three nested hinges driven from ``near`` to it then
    turn the short way (``as_euler``'s canonical triple can be a different branch, or a turn off)."""
    near = np.asarray(near, dtype=np.float64)
    a, b, c = rot.as_euler("XYZ")
    branches = np.array([[a, b, c], [a + pi, pi - b, c + pi]])
    branches += 2 * pi * np.round((near - branches) / (2 * pi))
    return branches[np.argmin(np.abs(branches - near).max(axis=1))]


def euler_xyz_from_quat(quat: np.ndarray) -> np.ndarray:
    """Intrinsic XYZ Euler angles (3,) of one wxyz quaternion (4,), each in [-pi, pi].

    scipy's ``Rotation.as_euler("XYZ")`` to the bit, without its per-call overhead (this runs every
    env step). At gimbal lock (middle angle within 1e-7 rad of +-pi/2) the third angle is 0, as in
    scipy, but without its warning.
    """
    return np.array(_euler_xyz(*np.asarray(quat, dtype=np.float64).tolist()))


def _euler_xyz(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """:func:`euler_xyz_from_quat` on plain floats: scipy's quaternion method (Bernardes & Viollet,
    2022) step for step, so the same values (to the bit, wherever neither side fuses multiply-adds),
    hypot included: libm's, which ``abs(complex)`` calls and ``math.hypot`` does not."""
    norm = sqrt(x * x + y * y + z * z + w * w)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    a, b, c, d = w - y, z - x, y + w, -x - z  # the permuted quaternion for the axes z, y, x
    middle = 2.0 * atan2(abs(complex(c, d)), abs(complex(a, b)))
    half_sum, half_diff = atan2(b, a), atan2(d, c)
    if abs(middle) <= 1e-7:
        first, third = -2.0 * half_sum, 0.0
    elif abs(middle - pi) <= 1e-7:
        first, third = -2.0 * half_diff, 0.0
    else:
        first, third = -(half_sum + half_diff), half_sum - half_diff
    # first and third lie in [-2 pi, 2 pi]: one turn at most brings them into [-pi, pi]
    first += 2 * pi if first < -pi else -2 * pi if first > pi else 0.0
    third += 2 * pi if third < -pi else -2 * pi if third > pi else 0.0
    return first, middle - pi / 2, third


def matrix(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of one wxyz quaternion (MuJoCo's mju_quat2Mat: no scipy overhead on
    the per-step paths)."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64))
    return mat.reshape(3, 3)


def relative_quat(quat_a: np.ndarray, quat_b: np.ndarray) -> np.ndarray:
    """wxyz quaternion of frame b in frame a: conj(a) * b."""
    return np.array(_relative(_floats(quat_a), _floats(quat_b)))


def relative_euler_xyz(quat_a: np.ndarray, quat_b: np.ndarray) -> tuple[float, float, float]:
    """Intrinsic XYZ Euler angles of frame b in frame a, as 3 floats:
    ``euler_xyz_from_quat(relative_quat(quat_a, quat_b))``, computed on plain floats."""
    return relative_euler_xyz_of(_floats(quat_a), _floats(quat_b))


def relative_euler_xyz_of(quat_a: list[float], quat_b: list[float]) -> tuple[float, float, float]:
    """:func:`relative_euler_xyz` of two wxyz quaternions given as 4 floats each (e.g. the rows of
    an array's ``tolist()``: no conversion per quaternion)."""
    return _euler_xyz(*_relative(quat_a, quat_b))


def _floats(quat: np.ndarray) -> list[float]:
    return np.asarray(quat, dtype=np.float64).tolist()


def _relative(quat_a: list[float], quat_b: list[float]) -> tuple[float, float, float, float]:
    """conj(a) * b as floats (each quaternion 4 floats), in the term order of MuJoCo's mju_mulQuat
    (the same values)."""
    a0, a1, a2, a3 = quat_a
    b0, b1, b2, b3 = quat_b
    a1, a2, a3 = -a1, -a2, -a3
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


def to_local(points: np.ndarray, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Express world points (..., 3) in the frame (pos, rot); rot: its (4,) wxyz quaternion or
    (3, 3) rotation matrix."""
    return (np.asarray(points, dtype=np.float64) - pos).dot(as_matrix(rot))  # .dot: @, less overhead


def to_world(points: np.ndarray, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Express points (..., 3) given in the frame (pos, rot) in the world; rot: its (4,) wxyz
    quaternion or (3, 3) rotation matrix."""
    return to_world_unchecked(np.asarray(points, dtype=np.float64), np.asarray(pos), as_matrix(rot))


def to_world_unchecked(points: np.ndarray, pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    """:func:`to_world` on float64 arrays, ``mat`` the (3, 3) rotation matrix."""
    return points.dot(mat.T) + pos  # .dot: @, less overhead


def as_matrix(rot: np.ndarray) -> np.ndarray:
    """The (3, 3) rotation matrix of ``rot``: a (4,) wxyz quaternion, or that matrix already."""
    rot = np.asarray(rot, dtype=np.float64)
    return matrix(rot) if rot.shape == (4,) else rot


def geodesic_angle(quat_a: np.ndarray, quat_b: np.ndarray) -> float:
    """Rotation angle [rad] between two orientations, in [0, pi]."""
    return float((rotation(quat_a).inv() * rotation(quat_b)).magnitude())
