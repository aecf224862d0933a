"""Rigid-frame helpers. Quaternions are (4,) wxyz (MuJoCo's convention) everywhere in hoi_gym;
scipy's Rotation (xyzw) does the math. Poses: position (3,) + quaternion (4,) of a frame in its
parent (usually the world)."""

from __future__ import annotations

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


def quat_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """wxyz quaternion of URDF roll-pitch-yaw (fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    return quat_of(Rotation.from_euler("xyz", rpy))


def quat_from_euler_xyz(euler: np.ndarray) -> np.ndarray:
    """wxyz quaternion of intrinsic XYZ Euler angles (three nested hinges x, y, z, as the wrist)."""
    return quat_of(Rotation.from_euler("XYZ", euler))


def euler_xyz_from_quat(quat: np.ndarray) -> np.ndarray:
    """Intrinsic XYZ Euler angles (3,) of a wxyz quaternion, each in [-pi, pi]."""
    return rotation(quat).as_euler("XYZ")


def matrix(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of one wxyz quaternion (MuJoCo's mju_quat2Mat: no scipy overhead on
    the per-step paths)."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64))
    return mat.reshape(3, 3)


def relative_quat(quat_a: np.ndarray, quat_b: np.ndarray) -> np.ndarray:
    """wxyz quaternion of frame b in frame a: conj(a) * b (MuJoCo's quaternion functions)."""
    conj, out = np.empty(4), np.empty(4)
    mujoco.mju_negQuat(conj, np.asarray(quat_a, dtype=np.float64))
    mujoco.mju_mulQuat(out, conj, np.asarray(quat_b, dtype=np.float64))
    return out


def to_local(points: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Express world points (..., 3) in the frame (pos, quat)."""
    return (np.asarray(points, dtype=np.float64) - pos) @ matrix(quat)


def to_world(points: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Express points (..., 3) given in the frame (pos, quat) in the world."""
    return np.asarray(points, dtype=np.float64) @ matrix(quat).T + np.asarray(pos)


def geodesic_angle(quat_a: np.ndarray, quat_b: np.ndarray) -> float:
    """Rotation angle [rad] between two orientations, in [0, pi]."""
    return float((rotation(quat_a).inv() * rotation(quat_b)).magnitude())
