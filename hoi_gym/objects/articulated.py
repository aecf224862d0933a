"""The articulated asset (ArtiGrasp, SPEC §0.2, §2): two rigid parts, ``base`` and ``top``, joined
by one revolute joint (the hinge).

Frames: the object frame is the base's frame, as for a rigid object: metres, z up in the
canonical resting pose, origin at the centre of the bottom face of the base's bounding box. Both
parts, the hinge axis and its anchor are given in the object frame at hinge angle 0 (ARCTIC's
convention: 0 = closed). The top at angle q is the top at 0 turned by q about the axis through
the anchor (right-hand rule), :func:`hinge_transform`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from trimesh import transformations as tf

from hoi_gym.checks import check_array, check_in_range, check_non_negative, check_positive

from .asset import ObjectAsset
from .assembly import assemble, frozen, object_frame_offset
from .layouts import Layout

AXIS_TOLERANCE = 1e-6  # |‖axis‖ − 1| up to this is rounding and gets normalized
PART_NAMES = ("base", "top")


@dataclass(frozen=True, eq=False)  # identity semantics: assets hold meshes and arrays
class ArticulatedAsset:
    """An articulated object ready to simulate; checked at construction (ValueError / TypeError
    naming the field).

    base, top: the parts as :class:`ObjectAsset` (visual mesh, collision pieces, mass [kg], com
    (3,), inertia (3, 3) about the COM, contact friction), both in the object frame at angle 0.
    axis (3,): unit hinge direction; anchor (3,): a point on the hinge line [m].
    limits (lower, upper) [rad], lower < upper; damping [N m s / rad]; frictionloss: the hinge's
    dry friction torque [N m]; rest_angle [rad]: the angle a scene starts at, within the limits.
    """

    name: str
    base: ObjectAsset
    top: ObjectAsset
    axis: np.ndarray
    anchor: np.ndarray
    limits: tuple[float, float]
    damping: float = 0.0
    frictionloss: float = 0.0
    rest_angle: float = 0.0
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise TypeError(f"ArticulatedAsset.name must be a string, got {type(self.name).__name__}")
        if not self.name:
            raise ValueError("ArticulatedAsset.name must not be empty")
        for part in PART_NAMES:
            _check_part(f"{self.name}: {part}", getattr(self, part))
        axis = check_array(f"{self.name}: axis", self.axis, (3,))
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            raise ValueError(f"{self.name}: axis must be a unit vector, got {axis.tolist()} (norm {norm:.6g})")
        limits = check_array(f"{self.name}: limits", self.limits, (2,))
        if not limits[0] < limits[1]:
            raise ValueError(f"{self.name}: limits must be (lower, upper) with lower < upper, got {limits.tolist()}")
        set_ = object.__setattr__  # frozen: store the checked, converted values
        set_(self, "axis", frozen(axis / norm))
        set_(self, "anchor", frozen(check_array(f"{self.name}: anchor", self.anchor, (3,))))
        set_(self, "limits", (float(limits[0]), float(limits[1])))
        set_(self, "damping", check_non_negative(f"{self.name}: damping", self.damping))
        set_(self, "frictionloss", check_non_negative(f"{self.name}: frictionloss", self.frictionloss))
        set_(self, "rest_angle", check_in_range(f"{self.name}: rest_angle", self.rest_angle, *self.limits))

    @property
    def mass(self) -> float:
        """Total mass m_base + m_top [kg]."""
        return self.base.mass + self.top.mass

    def top_transform(self, angle: float) -> np.ndarray:
        """(4, 4) pose of the top at hinge ``angle`` [rad] relative to the top at angle 0."""
        return hinge_transform(self.axis, self.anchor, angle)


def hinge_transform(axis, anchor, angle: float) -> np.ndarray:
    """(4, 4) rotation by ``angle`` [rad] about the line through ``anchor`` (3,) along the unit
    ``axis`` (3,)."""
    return tf.rotation_matrix(float(angle), np.asarray(axis, dtype=float), np.asarray(anchor, dtype=float))


def assemble_articulated(
    name: str,
    layout: Layout,
    *,
    masses: tuple[float, float],
    limits: tuple[float, float],
    damping: float = 0.0,
    frictionloss: float = 0.0,
    rest_angle: float = 0.0,
    friction: float = 0.8,
    metadata: dict | None = None,
) -> ArticulatedAsset:
    """The asset of ``layout`` moved into the object frame (the centre of the bottom face of the
    base's bounding box to the origin, axes kept). masses: (m_base, m_top) [kg]; each part gets
    the inertia of its mesh solid at its mass; friction: both parts' contact friction with the
    hand. Parts are named ``<name>/base`` and ``<name>/top``."""
    offset = object_frame_offset(layout.base.mesh)
    parts = {part: assemble(f"{name}/{part}", shape.translated(offset), mass=m, friction=friction, centre=False)
             for part, shape, m in zip(PART_NAMES, (layout.base, layout.top), masses)}
    return ArticulatedAsset(name=name, axis=layout.axis, anchor=np.asarray(layout.anchor, dtype=float) + offset,
                            limits=limits, damping=damping, frictionloss=frictionloss, rest_angle=rest_angle,
                            metadata=dict(metadata or {}), **parts)


def _check_part(name: str, part) -> None:
    if not isinstance(part, ObjectAsset):
        raise TypeError(f"{name} must be an ObjectAsset, got {type(part).__name__}")
    check_positive(f"{name} mass", part.mass)
    check_array(f"{name} com", part.com, (3,))
    inertia = check_array(f"{name} inertia", part.inertia, (3, 3))
    if not np.allclose(inertia, inertia.T, atol=1e-12) or np.linalg.eigvalsh(inertia).min() <= 0:
        raise ValueError(f"{name} inertia must be symmetric positive definite, got {inertia.tolist()}")
    check_non_negative(f"{name} friction", part.friction)
    if not part.collision:
        raise ValueError(f"{name} has no collision pieces")
