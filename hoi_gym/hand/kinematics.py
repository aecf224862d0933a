"""Hand kinematics without a scene: joint vector <-> wrist pose, and keypoint forward kinematics.

Joint vector (51,): wrist position (3, world), wrist intrinsic XYZ Euler (3), finger angles (45).
"""

from __future__ import annotations

from functools import cache

import mujoco
import numpy as np

from hoi_gym.frames import euler_xyz_from_quat, quat_from_euler_xyz
from hoi_gym.hand.builder import add_hand
from hoi_gym.hand.skeleton import HAND_DOF, keypoint_names, prefix


def qpos_from_pose(wrist_pos: np.ndarray, wrist_quat: np.ndarray, finger_pose: np.ndarray) -> np.ndarray:
    """(51,) joint vector from wrist position (3,), wrist quaternion (4, wxyz) and fingers (45,)."""
    return np.concatenate([wrist_pos, euler_xyz_from_quat(wrist_quat), finger_pose]).astype(np.float64)


def pose_from_qpos(qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`qpos_from_pose`: (wrist_pos (3,), wrist_quat (4, wxyz), finger_pose (45,))."""
    q = _check_qpos(qpos)
    return q[:3].copy(), quat_from_euler_xyz(q[3:6]), q[6:].copy()


@cache
def _hand_model(side: str) -> tuple[mujoco.MjModel, np.ndarray]:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    add_hand(spec, side, collision=(0, 0))  # kinematics only: no contacts
    model = spec.compile()
    p = prefix(side)
    sites = np.array([model.site(p + "kp_" + k).id for k in keypoint_names()])
    return model, sites


def keypoints_fk(side: str, qpos: np.ndarray) -> np.ndarray:
    """(21, 3) world keypoints (wrist, 15 joints, 5 tips; SPEC order) of a hand at joint vector qpos."""
    model, sites = _hand_model(side)
    data = mujoco.MjData(model)
    data.qpos[:] = _check_qpos(qpos)
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[sites].copy()


def _check_qpos(qpos: np.ndarray) -> np.ndarray:
    q = np.asarray(qpos, dtype=np.float64)
    if q.shape != (HAND_DOF,):
        raise ValueError(f"hand joint vector: expected shape ({HAND_DOF},), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("hand joint vector: contains NaN or inf")
    return q
