"""Imperfect variants of a grasp reference: the role of synthesized and image-based labels.

The thesis trains and evaluates on labels of varying quality (motion capture, GraspTTA,
ContactOpt); here that spread is produced by adding Gaussian noise to a clean label's hand pose.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.grasps.reference import GraspReference
from hoi_gym.hand import joint_limits, keypoints_fk, qpos_from_pose

# standard deviations at noise scale 1.0: finger angles [rad], wrist position [m], wrist rotation [rad]
UNIT_NOISE = {"finger": 0.1, "wrist_pos": 0.01, "wrist_rot": 0.1}
# largest standard deviations accepted: a finger hinge's whole range (pi rad), about a hand's length
# (10 cm: beyond it the noisy hand no longer reaches the object), a half turn (the rotation vector
# wraps at pi rad). A scale s is bounded by the tightest of them: s <= 10.
MAX_NOISE = {"finger": np.pi, "wrist_pos": 0.1, "wrist_rot": np.pi}


def perturb(ref: GraspReference, noise: float | Mapping[str, float],
            seed: int | np.random.Generator | None) -> GraspReference:
    """A noisy copy of ``ref``; the object pose is unchanged.

    noise: a scale s (standard deviations ``s * UNIT_NOISE``: 0.1 s rad per finger angle, 0.01 s m
    per wrist axis, 0.1 s rad wrist rotation) or a dict with any of the keys of UNIT_NOISE giving the
    standard deviations themselves (missing keys: no noise). The wrist rotation is perturbed by a
    random rotation vector, each component ~ N(0, sigma^2), applied in the world frame about the
    wrist. Finger angles are clipped to the hand's joint limits, widened to include the original
    angle (so zero noise returns the label's pose unchanged).

    keypoints are recomputed by forward kinematics of the new pose, in the object frame.
    target_contacts and start_qpos are kept: the label's intent, not the perturbed geometry.
    quality is replaced by the noise levels used (``noise_finger_rad``, ``noise_wrist_pos_m``,
    ``noise_wrist_rot_rad``), since the original figures describe the unperturbed grasp; ``table``
    (whether the label rests on the table, which the envs read) is kept.

    Raises TypeError if ``ref`` is not a GraspReference, ValueError for a negative, non-finite or
    absurd noise level (a standard deviation above MAX_NOISE: a scale above 10).
    """
    if not isinstance(ref, GraspReference):
        raise TypeError(f"perturb: ref must be a GraspReference, got {type(ref).__name__}")
    sigma = _noise_levels(noise)
    rng = np.random.default_rng(seed)
    lower, upper = joint_limits(ref.side)[6:].T
    finger = np.clip(ref.finger_pose + rng.normal(0.0, sigma["finger"], ref.finger_pose.shape),
                     np.minimum(lower, ref.finger_pose), np.maximum(upper, ref.finger_pose))
    wrist_pos = ref.wrist_pos + rng.normal(0.0, sigma["wrist_pos"], 3)
    turn = Rotation.from_rotvec(rng.normal(0.0, sigma["wrist_rot"], 3))
    wrist_quat = frames.quat_of(turn * frames.rotation(ref.wrist_quat))
    world = keypoints_fk(ref.side, qpos_from_pose(wrist_pos, wrist_quat, finger))
    return ref.replace(
        finger_pose=finger, wrist_pos=wrist_pos, wrist_quat=wrist_quat,
        keypoints=frames.to_local(world, ref.object_pos, ref.object_quat),
        quality={**{k: ref.quality[k] for k in ("table",) if k in ref.quality},  # whether the label rests on the table
                 "noise_finger_rad": sigma["finger"], "noise_wrist_pos_m": sigma["wrist_pos"],
                 "noise_wrist_rot_rad": sigma["wrist_rot"]},
    )


def _noise_levels(noise: float | Mapping[str, float]) -> dict[str, float]:
    if isinstance(noise, Mapping):
        unknown = sorted(set(noise) - set(UNIT_NOISE))
        if unknown:
            raise ValueError(f"noise: unknown keys {unknown}; valid: {sorted(UNIT_NOISE)}")
        levels = {key: float(noise.get(key, 0.0)) for key in UNIT_NOISE}
    else:
        levels = {key: float(noise) * unit for key, unit in UNIT_NOISE.items()}
    bad = {key: value for key, value in levels.items() if not (np.isfinite(value) and value >= 0)}
    if bad:
        raise ValueError(f"noise: standard deviations must be finite and >= 0, got {bad}")
    large = {key: value for key, value in levels.items() if value > MAX_NOISE[key]}
    if large:
        raise ValueError(f"noise: standard deviations {large} exceed the physical bounds {MAX_NOISE} "
                         f"(rad, m, rad; a scale may be at most 10); the wrist would end up far from the object")
    return levels
