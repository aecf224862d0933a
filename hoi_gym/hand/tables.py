"""Parsers for the hand reference tables shipped in ``assets/`` (skeleton and collision primitives).

The tables describe the RIGHT hand of the D-Grasp reference code (metres, radians, URDF
conventions). Fingers extend along -x of the palm frame; y is the palm normal (the palm faces -y);
z runs from the little finger (-z) to the index finger (+z).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from hoi_gym.io import tsv_rows

import numpy as np

FINGERS = ("FF", "MF", "RF", "LF", "TH")
FINGER_JOINTS = ("J2", "J1", "J0")
# contact-link / body names of the collision table, per finger and joint (J2, J1, J0)
LINK_PARTS = ("proximal", "middle", "distal")


@dataclass(frozen=True)
class SkeletonRow:
    """One row of hand_skeleton.tsv: ``kind`` in {prismatic, revolute, fixed}."""

    name: str
    kind: str
    offset: np.ndarray  # (3,) from the parent frame
    axis: np.ndarray | None  # (3,) unit axis, None for fixed rows
    lower: float | None
    upper: float | None


@dataclass(frozen=True)
class CollisionRow:
    """One primitive of hand_collision.tsv. ``size`` is MuJoCo geom size (half extents for a box;
    radius, half-length for a capsule); ``rpy`` is URDF fixed-axis roll-pitch-yaw."""

    link: str
    kind: str
    size: tuple[float, ...]
    pos: np.ndarray
    rpy: np.ndarray


def _rows(filename: str) -> list[list[str]]:
    return tsv_rows("hoi_gym.hand", f"assets/{filename}")


def _vec(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split()], dtype=np.float64)


@cache
def skeleton_rows() -> tuple[SkeletonRow, ...]:
    """All rows of hand_skeleton.tsv in chain order."""
    out = []
    for name, kind, offset, axis, lower, upper in _rows("hand_skeleton.tsv"):
        fixed = kind == "fixed"
        out.append(SkeletonRow(name, kind, _vec(offset), None if fixed else _vec(axis),
                               None if fixed else float(lower), None if fixed else float(upper)))
    return tuple(out)


@cache
def link_masses() -> dict[str, float]:
    """Mass [kg] per link: 'palm' and '<finger><part>' e.g. 'ffproximal'."""
    return {r[0]: float(r[1]) for r in _rows("hand_collision.tsv") if r[2] == "-"}


@cache
def collision_rows() -> tuple[CollisionRow, ...]:
    """Collision primitives, each attached to its link name ('palm', 'ffproximal', ...)."""
    link_of = {"palm": "palm"}
    for finger in FINGERS:
        f = finger.lower()
        for part, short in zip(LINK_PARTS, ("pm", "md", "dd")):
            link_of[f"{f}_{short}"] = f"{f}{part}"
    out = []
    for name, _mass, kind, size, pos, rpy in _rows("hand_collision.tsv"):
        if kind == "-":
            continue
        key = "palm" if name.startswith("link_palm") else name[len("link_"):-len("_z")]
        if kind == "box":
            geom_size = tuple(float(v) for v in 0.5 * _vec(size))
        elif kind == "capsule":
            fields = dict(item.split("=") for item in size.split())
            geom_size = (float(fields["r"]), 0.5 * float(fields["len"]))
        else:
            raise ValueError(f"hand_collision.tsv: unsupported primitive {kind!r} for {name}")
        out.append(CollisionRow(link_of[key], kind, geom_size, _vec(pos), _vec(rpy)))
    return tuple(out)
