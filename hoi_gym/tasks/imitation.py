"""Imitation terms shared by D-Grasp and ArtiGrasp (SPEC §1, §2): keypoint position, pose,
contact and impulse rewards and the velocity regularisers, as pure functions over arrays.

Each term is clipped at ``TERM_CLIP``. The public functions check their arguments and call a
``*_unchecked`` twin with the same math, which a task's per-step composite calls on arrays checked
when its state and goal were built. Keypoints follow ``hoi_gym.hand.keypoint_names()`` (21: wrist,
15 joints, 5 tips), contact links ``contact_link_names()`` (16).
"""

from __future__ import annotations

import math

import numpy as np

from hoi_gym.checks import as_array
from hoi_gym.hand import N_CONTACT_LINKS, N_FINGER_DOF, N_KEYPOINTS, TIP_KEYPOINTS

TIP_WEIGHT = 4.0  # fingertips weigh 4x the other keypoints in r_x
TERM_CLIP = -10.0  # every reward term is clipped at >= -10
IMPULSE_CAP_PER_KG = 5.0  # lambda: the impulse term saturates at lambda * m_o


def keypoint_weights() -> np.ndarray:
    """(63,) per-coordinate weights of r_x, keypoint-major (x, y, z each): tips 4x the rest, sum 63."""
    w = np.ones((N_KEYPOINTS, 3))
    w[TIP_KEYPOINTS] = TIP_WEIGHT
    return (w * (w.size / w.sum())).ravel()


KEYPOINT_WEIGHTS = keypoint_weights()  # r_x's (63,), read-only
KEYPOINT_WEIGHTS.setflags(write=False)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Angles (an array, or one float: then plain float math) wrapped to [-pi, pi)."""
    return _wrap(angle if isinstance(angle, float) else np.asarray(angle))


def _wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """:func:`wrap_angle` of a float or an array."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def matched_contacts(target_contacts: np.ndarray, link_forces: np.ndarray) -> np.ndarray:
    """(16,) bool 1[f > 0 ∧ ḡ_c]: target links that touch the object."""
    return (as_array("target_contacts", target_contacts, (N_CONTACT_LINKS,), bool)
            & touching(as_array("link_forces", link_forces, (N_CONTACT_LINKS,))))


_NO_FORCE = np.zeros(N_CONTACT_LINKS)


def touching(link_forces: np.ndarray) -> np.ndarray:
    """(16,) bool 1[f > 0]: the links that touch the object (``link_forces`` (16,) float64, unchecked)."""
    return link_forces > _NO_FORCE


def position_reward(offsets: np.ndarray) -> float:
    """r_x = −Σ_i w_i d_i² over the 63 keypoint coordinates, clipped at >= -10.

    offsets: (21, 3) or (63,) x̄ − x, all in one frame (r_x does not depend on which: each keypoint's
    three coordinates share a weight).
    """
    d = np.asarray(offsets, dtype=np.float64)
    if d.shape not in ((N_KEYPOINTS, 3), (3 * N_KEYPOINTS,)):
        raise ValueError(f"offsets: expected shape ({N_KEYPOINTS}, 3) or ({3 * N_KEYPOINTS},), got {d.shape}")
    return position_reward_unchecked(d)


def position_reward_unchecked(offsets: np.ndarray) -> float:
    return max(TERM_CLIP, -float(KEYPOINT_WEIGHTS.dot(offsets.ravel() ** 2)))  # .dot: @, less overhead


def pose_reward(pose_err: np.ndarray) -> float:
    """r_q = −‖g̃_q‖ (not squared) of the (48,) pose error, clipped at >= -10."""
    return pose_reward_unchecked(as_array("pose_err", pose_err, (3 + N_FINGER_DOF,)))


def pose_reward_unchecked(pose_err: np.ndarray) -> float:
    return max(TERM_CLIP, -math.sqrt(pose_err.dot(pose_err)))  # np.linalg.norm's formula


def contact_reward(target_contacts: np.ndarray, link_forces: np.ndarray) -> float:
    """Matched target contacts / target contacts, in [0, 1]; 0 for a label with no target contact."""
    target = as_array("target_contacts", target_contacts, (N_CONTACT_LINKS,), bool)
    return contact_reward_unchecked(target, matched_contacts(target, link_forces))


def contact_reward_unchecked(target: np.ndarray, matched: np.ndarray) -> float:
    """From the target and the :func:`matched_contacts`."""
    n_target = int(np.count_nonzero(target))
    return int(np.count_nonzero(matched)) / n_target if n_target else 0.0


def impulse_reward(target_contacts: np.ndarray, link_forces: np.ndarray, object_mass: float,
                   cap_per_kg: float = IMPULSE_CAP_PER_KG) -> float:
    """min(ḡ_cᵀ f, λ m_o): force (or impulse) on the target links, capped at λ = ``cap_per_kg``
    times the object mass [kg]."""
    return impulse_reward_unchecked(as_array("target_contacts", target_contacts, (N_CONTACT_LINKS,), bool),
                           as_array("link_forces", link_forces, (N_CONTACT_LINKS,)), object_mass, cap_per_kg)


def impulse_reward_unchecked(target: np.ndarray, link_forces: np.ndarray, object_mass: float,
                    cap_per_kg: float) -> float:
    return max(TERM_CLIP, float(min(np.add.reduce(link_forces[target]), cap_per_kg * object_mass)))


def velocity_penalty(velocity: np.ndarray) -> float:
    """−‖v‖² of a (3,) velocity, clipped at >= -10 (rotations do not change it, so any frame)."""
    return velocity_penalty_unchecked(*as_array("velocity", velocity, (3,)).tolist())


def velocity_penalty_unchecked(x: float, y: float, z: float) -> float:
    """From the velocity's components (floats)."""
    return max(TERM_CLIP, -(x * x + y * y + z * z))  # np.sum's order for three terms
