"""Parallel-jaw grasps sampled on an object mesh (SPEC §3's expert; the thesis uses ACRONYM's, which
were sampled the same way and then checked in simulation).

Antipodal sampling: a surface point p with outward normal n, a ray from p into the object along −n,
its exit q with outward normal n_q; (p, q) is a grasp when the jaw width |q − p| fits the gripper and
the closing line q − p lies within the friction cone at both contacts (angle to −n and to n_q at
most atan(friction)). Each pair gives ``n_approach`` grasps turned about the closing line.

Grasp frame = the Panda ``hand`` frame (:mod:`hoi_gym.robot.panda`): y the closing axis (the fingers
move along ±y), z the approach axis (from the hand towards the object), x = y × z; its origin lies
``TCP_OFFSET`` behind the grasp centre (the midpoint of p and q, between the pads), so a grasp
pose is the end-effector pose that puts the pads on the contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from hoi_gym.robot.layout import FINGER_OPEN
from hoi_gym.robot.panda import TCP_OFFSET

MAX_WIDTH = 2 * FINGER_OPEN - 0.01  # [m] widest jaw gap grasped: 1 cm under the open gripper's 8 cm
MIN_WIDTH = 0.004  # [m]


@dataclass(frozen=True)
class JawGrasps:
    """n parallel-jaw grasps in one frame (module docstring): end-effector positions ``pos`` (n, 3),
    rotations ``rot`` (n, 3, 3) (columns: x, closing y, approach z), grasp centres ``center``
    (n, 3) and jaw widths ``width`` (n,) [m]."""

    pos: np.ndarray
    rot: np.ndarray
    center: np.ndarray
    width: np.ndarray

    def __len__(self) -> int:
        return len(self.pos)

    def transformed(self, pos: np.ndarray, rot: np.ndarray) -> "JawGrasps":
        """The grasps in the frame where this one sits at ``pos`` (3,) with rotation ``rot`` (3, 3)
        (e.g. object frame → world by the object's pose)."""
        rot = np.asarray(rot, dtype=np.float64)
        return JawGrasps(self.pos @ rot.T + pos, rot @ self.rot, self.center @ rot.T + pos, self.width)

    def subset(self, index) -> "JawGrasps":
        """The grasps at ``index`` (a mask or indices)."""
        return JawGrasps(self.pos[index], self.rot[index], self.center[index], self.width[index])


def antipodal_pairs(mesh: trimesh.Trimesh, rng: np.random.Generator, n_points: int = 512, friction: float = 0.5,
                    max_width: float = MAX_WIDTH, min_width: float = MIN_WIDTH) -> tuple[np.ndarray, np.ndarray]:
    """Contact pairs (p (k, 3), q (k, 3)) of ``mesh`` (its frame) passing the width and friction-cone
    tests, from ``n_points`` surface points drawn by area with ``rng``."""
    points, faces = trimesh.sample.sample_surface(mesh, n_points, seed=int(rng.integers(2**31)))
    normals = mesh.face_normals[faces]
    origins = points - 1e-5 * normals
    hits, rays, tri = mesh.ray.intersects_location(origins, -normals, multiple_hits=False)
    if len(hits) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    p, n_p, n_q = points[rays], normals[rays], mesh.face_normals[tri]
    axis = hits - p
    width = np.linalg.norm(axis, axis=1)
    ok = (width >= min_width) & (width <= max_width)
    axis = axis / np.maximum(width, 1e-12)[:, None]
    cos_cone = 1.0 / np.sqrt(1.0 + friction**2)  # cos(atan(friction))
    ok &= (np.einsum("ij,ij->i", axis, -n_p) >= cos_cone) & (np.einsum("ij,ij->i", axis, n_q) >= cos_cone)
    return p[ok], hits[ok]


def jaw_grasps(p: np.ndarray, q: np.ndarray, n_approach: int = 8, offset: float = 0.0) -> JawGrasps:
    """``n_approach`` grasps per contact pair (p (k, 3), q (k, 3)): approach axes evenly turned
    about the closing line, starting at ``offset`` [rad] (k · n_approach grasps, pair-major)."""
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    y = (q - p) / np.linalg.norm(q - p, axis=1, keepdims=True)
    helper = np.where(np.abs(y[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(y, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(y, e1)
    angles = offset + 2 * np.pi * np.arange(n_approach) / n_approach
    z = (np.cos(angles)[None, :, None] * e1[:, None] + np.sin(angles)[None, :, None] * e2[:, None]).reshape(-1, 3)
    y = np.repeat(y, n_approach, axis=0)
    rot = np.stack([np.cross(y, z), y, z], axis=2)
    center = np.repeat((p + q) / 2, n_approach, axis=0)
    width = np.repeat(np.linalg.norm(q - p, axis=1), n_approach)
    return JawGrasps(center - TCP_OFFSET * z, rot, center, width)


def sample_grasps(mesh: trimesh.Trimesh, rng: np.random.Generator, n_points: int = 512, n_approach: int = 8,
                  friction: float = 0.5, max_width: float = MAX_WIDTH) -> JawGrasps:
    """Antipodal parallel-jaw grasps of ``mesh`` in its frame (module docstring): the pairs of
    :func:`antipodal_pairs`, each turned to ``n_approach`` approach axes from a random start angle."""
    p, q = antipodal_pairs(mesh, rng, n_points, friction, max_width)
    return jaw_grasps(p, q, n_approach, offset=float(rng.uniform(0.0, 2 * np.pi / n_approach)))
