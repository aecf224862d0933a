"""ArtiGrasp's per-step math for n hands at once (the two hands of ``artigrasp_v0``, or one): the
goal errors, Φ and the reward terms of :mod:`hoi_gym.tasks.artigrasp` on arrays with a leading
hand axis, in one set of array operations per step instead of one per hand.

The same floating-point operations in the same order as the per-hand functions, so the same values
to the bit (tested against them): the per-hand matrix products as numpy's stacked ``matmul`` and the
dot products as ``vecdot``, which call the BLAS kernels the per-hand ``.dot`` calls; each hand's
impulse sum its own ``add.reduce``; each hand's scalar terms from those sums by the per-hand
:func:`~hoi_gym.tasks.artigrasp.terms_unchecked`. Frames as :mod:`hoi_gym.tasks.artigrasp`: WORLD
unless said otherwise, each hand's object is the part it works on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from hoi_gym.hand import N_KEYPOINTS
from hoi_gym.tasks import dgrasp
from hoi_gym.tasks.artigrasp import (FEATURE_LAYOUT, NO_TERMS, ROLE_MASKS, ArticulationState, ArtiGraspGoal,
                                     Role, terms_unchecked)
from hoi_gym.tasks.dgrasp import GoalErrors
from hoi_gym.tasks.imitation import KEYPOINT_WEIGHTS


# n hands' DGraspState field by field, each with a leading hand axis (the same names, in its order)
HandsState = NamedTuple("HandsState", [(f.name, np.ndarray) for f in dataclasses.fields(dgrasp.DGraspState)])
HandsState.__doc__ = """n hands' :class:`~hoi_gym.tasks.dgrasp.DGraspState` field by field, each with a leading
    hand axis: qpos (n, 51), wrist_vel (n, 6), finger_vel (n, 45), wrist_pos (n, 3), wrist_quat
    (n, 4), object_pos (n, 3), object_quat (n, 4), object_vel (n, 6), link_forces (n, 16),
    keypoints (n, 21, 3), wrist_rot, object_rot (n, 3, 3): the rotation matrices of the quaternions.
    The fields may be views of one array (each (3, 3) matrix and each row C-contiguous)."""


class HandsGoal(NamedTuple):
    """n hands' :class:`~hoi_gym.tasks.artigrasp.ArtiGraspGoal` and roles (:meth:`of`): keypoints
    (n, 21, 3), finger_pose (n, 45), wrist_euler (n lists of 3 floats), target_contacts (n, 16)
    bool, targets (n, 16) the same as float64, target_links (n index arrays: each hand's target
    links), target_count (n ints), angle (n floats, ω̄ [rad]), applies (n tuples: each role's terms,
    :data:`~hoi_gym.tasks.artigrasp.ROLE_MASKS`)."""

    keypoints: np.ndarray
    finger_pose: np.ndarray
    wrist_euler: list[list[float]]
    target_contacts: np.ndarray
    targets: np.ndarray
    target_links: tuple[np.ndarray, ...]
    target_count: list[int]
    angle: list[float]
    applies: list[tuple[bool, ...]]

    @classmethod
    def of(cls, goals: Sequence[ArtiGraspGoal], roles: Sequence[Role]) -> HandsGoal:
        """The goals (each in the frame of its own part) and roles of n hands, stacked."""
        target = np.array([g.grasp.target_contacts for g in goals]).reshape(len(goals), -1)
        return cls(np.array([g.grasp.keypoints for g in goals]), np.array([g.grasp.finger_pose for g in goals]),
                   [g.grasp.wrist_euler.tolist() for g in goals], target, target.astype(np.float64),
                   tuple(t.nonzero()[0] for t in target), np.count_nonzero(target, axis=1).tolist(),
                   [g.angle for g in goals], [ROLE_MASKS[role] for role in roles])


def goal_errors(state: HandsState, goal: HandsGoal) -> GoalErrors:
    """Each hand's :func:`~hoi_gym.tasks.dgrasp.goal_errors`, stacked: offsets (n, 21, 3), pose
    (n, 48), touching and matched (n, 16) bool."""
    offsets = np.matmul(goal.keypoints, state.object_rot.transpose(0, 2, 1)) + state.object_pos[:, None] - state.keypoints
    wrists = [dgrasp.wrist_euler_error(euler, object_quat, wrist_quat) for euler, object_quat, wrist_quat
              in zip(goal.wrist_euler, state.object_quat.tolist(), state.wrist_quat.tolist())]
    pose = np.concatenate([wrists, goal.finger_pose - state.qpos[:, 6:]], axis=1)
    touching = state.link_forces > 0.0
    return GoalErrors(offsets, pose, touching, goal.target_contacts & touching)


# Φ's blocks as features() computes them: the hand's, the world rows it turns into the wrist frame
# (wrist - part position, part - wrist velocity, the keypoint goals, I_art's axis and wrist-to-axis),
# the scalars, then the goals; and Φ = computed[:, _FROM_COMPUTED]
_COMPUTED = ("finger_qpos", "finger_velocity", "link_forces", "wrist_velocity", "wrist_part_position", "part_velocity",
             "keypoint_goal", "axis_direction", "wrist_to_axis", "angle", "angle_velocity", "axis_distance", "top_mass",
             "base_mass", "angle_goal", "pose_goal", "target_contacts", "contact_goal")
_COMPUTED_AT = dgrasp.layout(tuple((name, FEATURE_LAYOUT[name].stop - FEATURE_LAYOUT[name].start) for name in _COMPUTED))
_FROM_COMPUTED = np.concatenate([np.arange(_COMPUTED_AT[name].start, _COMPUTED_AT[name].stop) for name in FEATURE_LAYOUT])


def features(state: HandsState, goal: HandsGoal, obj: ArticulationState, errors: GoalErrors) -> np.ndarray:
    """Each hand's Φ (:func:`~hoi_gym.tasks.artigrasp.artigrasp_features`), float32 (n, 276);
    ``errors``: this step's :func:`goal_errors`."""
    n, point, axis = len(state.qpos), obj.hinge_point, obj.hinge_axis
    to_axis = point + np.vecdot(state.wrist_pos - point, axis)[:, None] * axis - state.wrist_pos
    world = np.concatenate([state.wrist_pos - state.object_pos, state.object_vel - state.wrist_vel,
                            errors.offsets.reshape(n, 3 * N_KEYPOINTS), axis[None].repeat(n, 0), to_axis], axis=1)
    wrist = np.matmul(world.reshape(n, -1, 3), state.wrist_rot).reshape(n, -1)  # world rows -> wrist frame: v @ R
    part = np.matmul(state.wrist_vel.reshape(n, 2, 3), state.object_rot).reshape(n, 6)
    angle, scalars = obj.angle, (obj.angle, obj.angle_velocity)
    masses = (obj.top_mass, obj.base_mass)
    rows = [(*scalars, distance, *masses, target - angle)
            for distance, target in zip(np.sqrt(np.vecdot(to_axis, to_axis)).tolist(), goal.angle)]
    computed = np.concatenate([state.qpos[:, 6:], state.finger_vel, state.link_forces, part, wrist, rows, errors.pose,
                               goal.targets, goal.targets - errors.touching], axis=1, dtype=np.float32)
    return computed.take(_FROM_COMPUTED, axis=1)


def contact_ratios(goal: HandsGoal, errors: GoalErrors) -> list[float]:
    """Each hand's matched / target contacts (0 without target contacts): its contact reward
    (:func:`~hoi_gym.tasks.imitation.contact_reward_unchecked`)."""
    return [matched / count if count else 0.0 for matched, count in zip(np.add.reduce(errors.matched, axis=1).tolist(),
                                                                         goal.target_count)]


def reward_terms(state: HandsState, goal: HandsGoal, obj: ArticulationState, base_start: Sequence[list[float]],
                 impulse_cap_per_kg: float, errors: GoalErrors, ratios: list[float]) -> list[tuple[float, ...]]:
    """Each hand's :func:`~hoi_gym.tasks.artigrasp.reward_terms_unchecked` (12 floats in
    :data:`~hoi_gym.tasks.artigrasp.REWARD_TERMS` order; its role's, ``goal.applies``);
    ``base_start``: the base's WORLD position at each hand's start (3 floats each); ``errors``,
    ``ratios``: this step's :func:`goal_errors`, :func:`contact_ratios`."""
    n = len(state.qpos)
    position = np.vecdot(np.square(errors.offsets.reshape(n, 3 * N_KEYPOINTS)), KEYPOINT_WEIGHTS).tolist()
    pose = np.vecdot(errors.pose, errors.pose).tolist()
    cap, forces = impulse_cap_per_kg * obj.mass, state.link_forces
    wrists, parts = state.wrist_vel.tolist(), state.object_vel.tolist()
    return [terms_unchecked(applies, position[i], pose[i], ratios[i], np.add.reduce(forces[i].take(links)), cap,
                            wrists[i], parts[i], goal.angle[i], obj, base_start[i])
            if any(applies) else NO_TERMS for i, (applies, links) in enumerate(zip(goal.applies, goal.target_links))]
