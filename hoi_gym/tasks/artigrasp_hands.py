"""ArtiGrasp's per-step math for n hands at once (the two hands of ``artigrasp_v0``, or one): the
goal errors, Φ, the reward and the PD targets of :mod:`hoi_gym.tasks.artigrasp` on arrays with a
leading hand axis, in one set of array operations per step instead of one per hand.

The same floating-point operations in the same order as the per-hand functions, so the same values
to the bit (tested against them): the per-hand matrix products as numpy's stacked ``matmul`` and the
dot products as ``vecdot``, which call the BLAS kernels the per-hand ``.dot`` calls; the sums in
their order (a row's ``cumsum`` is Python's left-to-right ``sum``; each hand's impulse sum is its
own ``add.reduce``). Frames as :mod:`hoi_gym.tasks.artigrasp`: WORLD unless said otherwise, each
hand's object is the part it works on.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from hoi_gym.hand import N_FINGER_DOF, N_KEYPOINTS, THUMB_LINKS
from hoi_gym.tasks import dgrasp
from hoi_gym.tasks.artigrasp import REWARD_CLIP, REWARD_TERMS, ROLE_TERMS, ArticulationState, ArtiGraspGoal, Role
from hoi_gym.tasks.dgrasp import GoalErrors
from hoi_gym.tasks.imitation import TERM_CLIP, keypoint_weights

_KEYPOINT_WEIGHTS = keypoint_weights()


class HandsState(NamedTuple):
    """n hands' :class:`~hoi_gym.tasks.dgrasp.DGraspState` field by field, each with a leading
    hand axis: qpos (n, 51), wrist_vel (n, 6), finger_vel (n, 45), wrist_pos (n, 3), wrist_quat
    (n, 4), object_pos (n, 3), object_quat (n, 4), object_vel (n, 6), link_forces (n, 16),
    keypoints (n, 21, 3), wrist_rot, object_rot (n, 3, 3): the rotation matrices of the quaternions.
    Rows may be views of one reading (e.g. wrist and object of an (n, 2, ...) array)."""

    qpos: np.ndarray
    wrist_vel: np.ndarray
    finger_vel: np.ndarray
    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_vel: np.ndarray
    link_forces: np.ndarray
    keypoints: np.ndarray
    wrist_rot: np.ndarray
    object_rot: np.ndarray


class HandsGoal(NamedTuple):
    """n hands' :class:`~hoi_gym.tasks.artigrasp.ArtiGraspGoal` (:meth:`of`): keypoints (n, 21, 3),
    finger_pose (n, 45), wrist_euler (n lists of 3 floats), target_contacts (n, 16) bool, targets
    (n, 16) the same as float64, target_links (n index arrays: each hand's target links),
    target_count (n,) float64 (each hand's number of target links, at least 1), angle (n,) ω̄ [rad]."""

    keypoints: np.ndarray
    finger_pose: np.ndarray
    wrist_euler: list[list[float]]
    target_contacts: np.ndarray
    targets: np.ndarray
    target_links: tuple[np.ndarray, ...]
    target_count: np.ndarray
    angle: np.ndarray

    @classmethod
    def of(cls, goals: Sequence[ArtiGraspGoal]) -> HandsGoal:
        """The goals of n hands, stacked (each in the frame of its own part)."""
        target = np.array([g.grasp.target_contacts for g in goals])
        return cls(np.array([g.grasp.keypoints for g in goals]), np.array([g.grasp.finger_pose for g in goals]),
                   [g.grasp.wrist_euler.tolist() for g in goals], target, target.astype(np.float64),
                   tuple(t.nonzero()[0] for t in target), np.maximum(np.count_nonzero(target, axis=1), 1).astype(float),
                   np.array([g.angle for g in goals]))


def role_masks(roles: Sequence[Role]) -> np.ndarray:
    """(n, 12) bool: the reward terms each hand's role gets (:data:`~hoi_gym.tasks.artigrasp.ROLE_TERMS`),
    in :data:`~hoi_gym.tasks.artigrasp.REWARD_TERMS` order."""
    return np.array([[name in ROLE_TERMS[role] for name in REWARD_TERMS] for role in roles], dtype=bool).reshape(
        len(roles), len(REWARD_TERMS))


def goal_errors(state: HandsState, goal: HandsGoal) -> GoalErrors:
    """Each hand's :func:`~hoi_gym.tasks.dgrasp.goal_errors`, stacked: offsets (n, 21, 3), pose
    (n, 48), touching and matched (n, 16) bool."""
    n = len(state.qpos)
    offsets = np.matmul(goal.keypoints, state.object_rot.transpose(0, 2, 1)) + state.object_pos[:, None] - state.keypoints
    pose = np.empty((n, 3 + N_FINGER_DOF))
    pose[:, :3] = [dgrasp.wrist_euler_error(euler, object_quat, wrist_quat) for euler, object_quat, wrist_quat
                   in zip(goal.wrist_euler, state.object_quat, state.wrist_quat)]
    np.subtract(goal.finger_pose, state.qpos[:, 6:], out=pose[:, 3:])
    touching = state.link_forces > 0.0
    return GoalErrors(offsets, pose, touching, goal.target_contacts & touching)


def features(state: HandsState, goal: HandsGoal, obj: ArticulationState, errors: GoalErrors) -> np.ndarray:
    """Each hand's Φ (:func:`~hoi_gym.tasks.artigrasp.artigrasp_features`), float32 (n, 276);
    ``errors``: this step's :func:`goal_errors`."""
    n, point, axis = len(state.qpos), obj.hinge_point, obj.hinge_axis
    to_axis = point + np.vecdot(state.wrist_pos - point, axis)[:, None] * axis - state.wrist_pos
    world = np.concatenate([state.wrist_pos - state.object_pos, state.object_vel - state.wrist_vel,
                            errors.offsets.reshape(n, 3 * N_KEYPOINTS), np.broadcast_to(axis, (n, 3)), to_axis], axis=1)
    wrist = np.matmul(world.reshape(n, -1, 3), state.wrist_rot).reshape(n, -1)  # world rows -> wrist frame: v @ R
    part = np.matmul(state.wrist_vel.reshape(n, 2, 3), state.object_rot).reshape(n, 6)
    scalars = np.empty((n, 6))
    scalars[:, _OBJECT_SCALARS] = (obj.angle, obj.angle_velocity, obj.top_mass, obj.base_mass)
    scalars[:, 2] = np.sqrt(np.vecdot(to_axis, to_axis))
    scalars[:, 5] = goal.angle - obj.angle
    return np.concatenate([
        state.qpos[:, 6:], state.finger_vel, state.link_forces, part, wrist[:, :3], scalars[:, :1], wrist[:, 3:9],
        scalars[:, 1:2], wrist[:, 72:78], scalars[:, 2:5], errors.pose, wrist[:, 9:72], goal.targets,
        goal.targets - errors.touching, scalars[:, 5:]], axis=1, dtype=np.float32)


_OBJECT_SCALARS = [0, 1, 3, 4]  # Φ's scalars from the object: ω, ω̇, m_top, m_base


def reward_terms(applies: np.ndarray, state: HandsState, goal: HandsGoal, obj: ArticulationState,
                 base_start_pos: np.ndarray, impulse_cap_per_kg: float, errors: GoalErrors,
                 ratio: np.ndarray) -> np.ndarray:
    """Each hand's :func:`~hoi_gym.tasks.artigrasp.reward_terms_unchecked`, (n, 12) float64 in
    :data:`~hoi_gym.tasks.artigrasp.REWARD_TERMS` order; ``applies`` (n, 12) bool: :func:`role_masks`
    (a term a hand's role does not get is 0); base_start_pos (n, 3): the base's WORLD position at
    each hand's start; ``errors``, ``ratio``: this step's :func:`goal_errors`, :func:`contact_ratio`."""
    n = len(state.qpos)
    terms = np.empty((n, len(REWARD_TERMS)))
    terms[:, 0] = -np.vecdot(np.square(errors.offsets.reshape(n, 3 * N_KEYPOINTS)), _KEYPOINT_WEIGHTS)
    terms[:, 1] = -np.sqrt(np.vecdot(errors.pose, errors.pose))
    terms[:, 2] = ratio
    forces = [np.add.reduce(f[links]) for f, links in zip(state.link_forces, goal.target_links)]
    terms[:, 3] = np.minimum(forces, impulse_cap_per_kg * obj.mass)
    wrist = state.wrist_vel
    velocities = np.concatenate([state.object_vel[:, :3] - wrist[:, :3], wrist,
                                 obj.base_pos - base_start_pos, np.broadcast_to(obj.base_vel, (n, 6))], axis=1)
    squares = np.square(velocities).reshape(n, 6, 3)
    penalties = squares[:, :, 0] + squares[:, :, 1] + squares[:, :, 2]  # (x² + y²) + z², as the floats' sum
    np.negative(penalties[:, :3], out=terms[:, 4:7])
    terms[:, 7] = -np.abs(goal.angle - obj.angle)
    terms[:, 8] = -obj.angle_velocity ** 2
    np.negative(penalties[:, 3:], out=terms[:, 9:])
    np.maximum(terms, TERM_CLIP, out=terms)  # every term clipped at >= -10 (the contact ratio is in [0, 1])
    return np.where(applies, terms, 0.0)


def reward(terms: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each hand's :func:`~hoi_gym.tasks.artigrasp.reward_unchecked` of its (n, 12) ``terms`` and
    the (12,) ``weights``: the totals (n,) clipped to ±10, the weighted terms (n, 12)."""
    weighted = terms * weights
    # Python's sum starts from 0: + 0.0 makes a total of zeros +0.0 as it does, and changes nothing else
    total = np.cumsum(weighted, axis=1)[:, -1] + 0.0
    return np.minimum(np.maximum(total, -REWARD_CLIP), REWARD_CLIP), weighted


def contact_ratio(goal: HandsGoal, errors: GoalErrors) -> np.ndarray:
    """(n,) each hand's matched / target contacts (0 without target contacts): the contact term."""
    return np.count_nonzero(errors.matched, axis=1) / goal.target_count


def grasp_success(errors: GoalErrors, ratio: np.ndarray) -> np.ndarray:
    """(n,) bool :func:`~hoi_gym.tasks.dgrasp.grasp_success` of each hand: its thumb and at least
    half of its target links (``ratio``: :func:`contact_ratio`) touch the part."""
    return errors.touching[:, THUMB_LINKS].any(axis=1) & (ratio >= 0.5)


def guided_wrists(wrist_pos: np.ndarray, part_pos: np.ndarray, part_rot: np.ndarray) -> np.ndarray:
    """(n, 3) each hand's :func:`~hoi_gym.tasks.dgrasp.wrist_guidance_target_unchecked`: its goal's
    wrist position in its part's frame ``wrist_pos`` (n, 3) carried by the part's WORLD pose
    (``part_pos`` (n, 3), ``part_rot`` (n, 3, 3))."""
    return np.matmul(wrist_pos[:, None], part_rot.transpose(0, 2, 1))[:, 0] + part_pos

