"""Named finger poses (45,) in SPEC order: finger f (FF MF RF LF TH), joint j (J2 J1 J0), hinge h
(x y z) at index 9 f + 3 j + h; z is flexion. All within the joint limits of both hands."""

from __future__ import annotations

import numpy as np

from hoi_gym.hand.skeleton import joint_limits


def finger_index(finger: int, joint: int, hinge: int) -> int:
    """Index into the (45,) finger pose of finger 0-4, joint 0-2 (J2 J1 J0), hinge 0-2 (x y z)."""
    return 9 * finger + 3 * joint + hinge


def clip_fingers(pose: np.ndarray) -> np.ndarray:
    """Clip a finger pose (45,) to the joint limits (the same for both hands)."""
    lim = joint_limits()[6:]
    return np.clip(pose, lim[:, 0], lim[:, 1])


def open_pose() -> np.ndarray:
    """Flat open hand, thumb slightly abducted (the mean pose the reference starts from)."""
    pose = np.zeros(45)
    pose[finger_index(4, 0, 0)] = 0.3
    return clip_fingers(pose)


def fist_pose() -> np.ndarray:
    """Closed fist: all fingers flexed, thumb folded over."""
    pose = np.zeros(45)
    for f in range(4):
        pose[finger_index(f, 0, 2)] = 1.45
        pose[finger_index(f, 1, 2)] = 1.5
        pose[finger_index(f, 2, 2)] = 1.2
    pose[finger_index(4, 0, 0)] = 1.2
    pose[finger_index(4, 1, 0)] = 0.6
    pose[finger_index(4, 2, 0)] = 0.9
    return clip_fingers(pose)
