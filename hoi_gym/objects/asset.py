"""The object asset: everything the simulator and the metrics need to know about one rigid object.

All quantities are in the object frame (metres, kilograms), z up when the object stands in its
canonical resting pose on a table, origin at the centre of the bottom face of its bounding box
(so an object placed at height h above a surface rests on it with its origin at height h).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

PRIMITIVE_KINDS = ("box", "sphere", "capsule", "cylinder", "ellipsoid")


@dataclass(frozen=True)
class CollisionPrimitive:
    """A MuJoCo primitive geom: ``kind`` in PRIMITIVE_KINDS, ``size`` as MuJoCo's geom size
    (half-extents for box/ellipsoid; radius[, half-length] for sphere/capsule/cylinder),
    ``pos`` (3,) and ``quat`` (4, wxyz) in the object frame; capsule/cylinder axis = local z."""

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ConvexPart:
    """One convex piece of a decomposition: the convex hull of ``vertices`` (V, 3) float64 in the
    object frame (as MuJoCo builds it from a mesh given by vertices only)."""

    vertices: np.ndarray


@dataclass(frozen=True, eq=False)  # identity semantics: assets hold meshes and arrays
class ObjectAsset:
    """A rigid object ready to simulate.

    visual: full-resolution mesh (kept for rendering and metrics such as interpenetration).
    collision: primitives and/or convex parts; MuJoCo collides with convex shapes only.
    mass [kg]; com (3,) centre of mass; inertia (3, 3) about the COM, object-frame axes,
    of the visual mesh's solid at ``mass``; friction: sliding friction coefficient with the hand.
    sim_visual: a decimated copy of ``visual`` for the simulator's render geom, or None when
    ``visual`` itself is light enough.
    """

    name: str
    visual: trimesh.Trimesh
    collision: tuple[CollisionPrimitive | ConvexPart, ...]
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    friction: float = 0.8
    metadata: dict = field(default_factory=dict)
    sim_visual: trimesh.Trimesh | None = None

    @property
    def extents(self) -> np.ndarray:
        """(3,) axis-aligned size of the visual mesh [m]."""
        return self.visual.extents

    @property
    def height(self) -> float:
        """Height of the object standing in its canonical pose [m]."""
        return float(self.visual.bounds[1, 2])
