"""Simulated human hands (right and left, 51 DoF each) built with MjSpec from the reference tables."""

from hoi_gym.hand.builder import add_hand
from hoi_gym.hand.kinematics import keypoints_fk, pose_from_qpos, qpos_from_pose
from hoi_gym.hand.poses import fist_pose, open_pose
from hoi_gym.hand.skeleton import (
    HAND_DOF, N_CONTACT_LINKS, N_FINGER_DOF, N_KEYPOINTS, SIDES, THUMB_LINKS, TIP_KEYPOINTS, contact_link_names,
    joint_limits, joint_names, keypoint_names, mirror_qpos, prefix,
)

__all__ = [
    "HAND_DOF", "N_CONTACT_LINKS", "N_FINGER_DOF", "N_KEYPOINTS", "SIDES", "THUMB_LINKS", "TIP_KEYPOINTS", "add_hand", "contact_link_names", "fist_pose", "joint_limits", "joint_names",
    "keypoint_names", "keypoints_fk", "mirror_qpos", "open_pose", "pose_from_qpos", "prefix", "qpos_from_pose",
]
