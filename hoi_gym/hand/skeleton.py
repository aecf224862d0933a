"""The hand's kinematic structure derived from the reference tables: bodies, joints, names.

Pure data, no MuJoCo: used by the MjSpec builder and by tests. A left hand is the mirror image of
the right across the palm's x-y plane (z -> -z, z runs index->little); its x and y finger hinge axes
are negated, so the same finger angles give the mirrored hand (in its palm frame) and the same limits
apply. The whole hand mirrors across the world x-y plane with :func:`mirror_qpos`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from hoi_gym.hand.tables import FINGER_JOINTS, FINGERS, LINK_PARTS, skeleton_rows

SIDES = ("right", "left")
HAND_DOF = 51  # wrist position (3), wrist XYZ Euler angles (3), 15 finger joints x 3 hinges
N_FINGER_DOF = HAND_DOF - 6
N_KEYPOINTS = 21  # keypoint_names(): wrist, 15 joints, 5 tips
N_CONTACT_LINKS = 16  # contact_link_names(): palm, then proximal/middle/distal per finger
TIP_KEYPOINTS = slice(16, 21)  # the 5 fingertips among the keypoints
THUMB_LINKS = slice(13, 16)  # the thumb's proximal, middle, distal links among the contact links
MIRROR = np.diag([1.0, 1.0, -1.0])  # right-hand palm frame -> left-hand palm frame


@dataclass(frozen=True)
class FingerBody:
    """A finger link: ``offset`` (3,) from its parent body origin (right hand), three hinges."""

    link: str  # e.g. 'ffproximal'
    parent: str  # 'palm' or the previous link
    keypoint: str  # keypoint at its origin, e.g. 'FFJ2'
    joints: tuple[str, str, str]  # e.g. ('FFJ2_x', 'FFJ2_y', 'FFJ2_z')
    offset: np.ndarray
    axes: np.ndarray  # (3, 3) hinge axes, rows x, y, z
    limits: np.ndarray  # (3, 2) [lower, upper]


def prefix(side: str) -> str:
    """Name prefix of a hand: 'rh_' or 'lh_'; ValueError for an unknown side."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    return "rh_" if side == "right" else "lh_"


@cache
def wrist_joints() -> tuple[tuple[str, str, np.ndarray, tuple[float, float]], ...]:
    """The 6 wrist joints (name, 'slide'|'hinge', world axis (3,), (lower, upper))."""
    rows = skeleton_rows()[:6]
    # the table's +-3.14 wrist rotation limits mean a full turn: +-pi, so that every orientation's
    # Euler angles (scipy returns [-pi, pi]) lie inside them and MuJoCo's limits never push back
    return tuple((r.name, "slide", r.axis, (r.lower, r.upper)) if r.kind == "prismatic"
                 else (r.name, "hinge", r.axis, (-np.pi, np.pi)) for r in rows)


@cache
def _parse_fingers() -> tuple[tuple[FingerBody, ...], dict[str, np.ndarray]]:
    """Finger links and tip offsets from the skeleton rows after the wrist."""
    rows = skeleton_rows()[6:]
    bodies, tips = [], {}
    i, pending = 0, np.zeros(3)
    parent = "palm"
    while i < len(rows):
        row = rows[i]
        if row.kind == "fixed":
            if row.name.endswith("Tip"):
                tips[row.name[:2]] = pending + row.offset
                pending, parent = np.zeros(3), "palm"
            else:
                pending = pending + row.offset
            i += 1
            continue
        group = rows[i:i + 3]
        finger, joint = row.name[:2], row.name[2:4]
        if finger not in FINGERS or joint not in FINGER_JOINTS or any(g.kind != "revolute" for g in group):
            raise ValueError(f"hand_skeleton.tsv: unexpected joint group at {row.name}")
        if any(np.any(g.offset) for g in group[1:]):
            raise ValueError(f"hand_skeleton.tsv: offsets on inner hinges of {row.name}")
        link = finger.lower() + LINK_PARTS[FINGER_JOINTS.index(joint)]
        bodies.append(FingerBody(
            link=link, parent=parent, keypoint=finger + joint,
            joints=tuple(f"{finger}{joint}_{a}" for a in "xyz"),
            offset=pending + row.offset,
            axes=np.array([g.axis for g in group]),
            limits=np.array([[g.lower, g.upper] for g in group]),
        ))
        pending, parent = np.zeros(3), link
        i += 3
    if len(bodies) != 15 or set(tips) != set(FINGERS):
        raise ValueError("hand_skeleton.tsv: expected 15 finger joints and 5 tips")
    return tuple(bodies), tips


def finger_bodies() -> tuple[FingerBody, ...]:
    """The 15 finger links in SPEC order (FF, MF, RF, LF, TH; J2, J1, J0), right hand."""
    return _parse_fingers()[0]


def tip_offsets() -> dict[str, np.ndarray]:
    """Fingertip point per finger, (3,) offset in its distal link frame (right hand)."""
    return _parse_fingers()[1]


def joint_names(side: str = "right") -> list[str]:
    """The 51 joint names of a hand in SPEC order: 3 wrist slides, 3 wrist hinges, 45 finger hinges."""
    p = prefix(side)
    return [p + j[0] for j in wrist_joints()] + [p + n for b in finger_bodies() for n in b.joints]


def keypoint_names() -> list[str]:
    """The 21 keypoints: wrist, 15 joints (finger order, J2 J1 J0), 5 tips (FF MF RF LF TH)."""
    return ["wrist"] + [b.keypoint for b in finger_bodies()] + [f + "tip" for f in FINGERS]


def contact_link_names() -> list[str]:
    """The 16 contact links: palm, then proximal/middle/distal per finger; index 15 = thumb distal."""
    return ["palm"] + [b.link for b in finger_bodies()]


def joint_limits(side: str = "right") -> np.ndarray:
    """(51, 2) [lower, upper] per joint in SPEC order (same for both sides; see module doc)."""
    prefix(side)
    wrist = np.array([lim for *_, lim in wrist_joints()])
    return np.concatenate([wrist, np.concatenate([b.limits for b in finger_bodies()])])


def mirror_qpos(qpos: np.ndarray) -> np.ndarray:
    """The joint vector (51,) of the other hand that is the mirror image of ``qpos`` across the
    world x-y plane: M R M with M = diag(1, 1, -1) negates the z position and the x and y wrist
    Euler angles; the finger angles are shared (see the module docstring)."""
    q = np.array(qpos, dtype=np.float64)
    q[[2, 3, 4]] *= -1.0
    return q
