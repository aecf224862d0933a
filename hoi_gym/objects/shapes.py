"""Pure builders of simulation shapes: a watertight mesh plus convex collision pieces covering it.

Every builder returns a :class:`Shape` in its own frame (metres, z up, centred at the origin unless
stated); composites move pieces with :meth:`Shape.translated` / :meth:`Shape.transformed` and join
them with :func:`union`. Collision pieces are built analytically: MuJoCo primitives where a piece is
exactly one, otherwise convex vertex sets (MuJoCo collides with their convex hulls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely.geometry
import trimesh
from trimesh import transformations as tf

from .asset import CollisionPrimitive, ConvexPart

Piece = CollisionPrimitive | ConvexPart

FULL_TURN = 2.0 * np.pi


@dataclass(frozen=True)
class Shape:
    """mesh: watertight solid; parts: collision pieces whose union approximates the mesh."""

    mesh: trimesh.Trimesh
    parts: tuple[Piece, ...]

    def transformed(self, matrix: np.ndarray) -> Shape:
        """The shape moved by a rigid 4x4 transform."""
        matrix = np.asarray(matrix, dtype=float)
        rot, shift = matrix[:3, :3], matrix[:3, 3]
        q_rot = tf.quaternion_from_matrix(matrix)
        parts = []
        for part in self.parts:
            if isinstance(part, ConvexPart):
                parts.append(ConvexPart(part.vertices @ rot.T + shift))
            else:
                pos = tuple(float(v) for v in rot @ np.asarray(part.pos) + shift)
                quat = tuple(float(v) for v in tf.quaternion_multiply(q_rot, part.quat))
                parts.append(CollisionPrimitive(part.kind, part.size, pos, quat))
        return Shape(self.mesh.copy().apply_transform(matrix), tuple(parts))

    def translated(self, offset) -> Shape:
        """The shape shifted by ``offset`` (3,)."""
        return self.transformed(tf.translation_matrix(offset))


def union(*shapes: Shape) -> Shape:
    """Boolean union of the meshes (manifold3d) and the concatenation of the collision pieces."""
    mesh = trimesh.boolean.union([s.mesh for s in shapes], engine="manifold")
    return Shape(mesh, tuple(p for s in shapes for p in s.parts))


def rotation_to_x() -> np.ndarray:
    """4x4 rotation turning the local z axis onto +x (a z-axis capsule/tube lying along x)."""
    return tf.rotation_matrix(np.pi / 2, (0.0, 1.0, 0.0))


# --- primitives ------------------------------------------------------------------------------


def box(extents) -> Shape:
    """Box of full ``extents`` (3,) centred at the origin; collision = the exact box primitive."""
    extents = np.asarray(extents, dtype=float)
    prim = CollisionPrimitive("box", tuple(float(v) for v in extents / 2))
    return Shape(trimesh.creation.box(extents), (prim,))


def cylinder(radius: float, height: float, sections: int = 48) -> Shape:
    """Cylinder along z centred at the origin; collision = the exact cylinder primitive."""
    prim = CollisionPrimitive("cylinder", (float(radius), float(height) / 2))
    return Shape(trimesh.creation.cylinder(radius, height, sections=sections), (prim,))


def sphere(radius: float) -> Shape:
    """Sphere centred at the origin; collision = the exact sphere primitive."""
    prim = CollisionPrimitive("sphere", (float(radius),))
    return Shape(trimesh.creation.icosphere(3, radius), (prim,))


def ellipsoid(semi_axes) -> Shape:
    """Ellipsoid with semi-axes (3,) along x, y, z; collision = the exact ellipsoid primitive."""
    semi_axes = np.asarray(semi_axes, dtype=float)
    mesh = trimesh.creation.icosphere(3, 1.0).apply_scale(semi_axes)
    return Shape(mesh, (CollisionPrimitive("ellipsoid", tuple(float(v) for v in semi_axes)),))


def capsule(radius: float, length: float) -> Shape:
    """Capsule along z of end-to-end ``length`` centred at the origin; exact capsule primitive."""
    half = (length - 2 * radius) / 2
    mesh = trimesh.creation.capsule(height=2 * half, radius=radius, count=[24, 24])
    return Shape(mesh, (CollisionPrimitive("capsule", (float(radius), float(half))),))


# --- convex and swept solids -----------------------------------------------------------------


def convex(points) -> Shape:
    """Convex hull of ``points`` (N, 3): one convex collision part, exact."""
    mesh = trimesh.convex.convex_hull(np.asarray(points, dtype=float))
    return Shape(mesh, (ConvexPart(np.asarray(mesh.vertices)),))


def circle(radius: float, n: int = 32, center=(0.0, 0.0)) -> np.ndarray:
    """(n, 2) points on a circle."""
    a = np.linspace(0, FULL_TURN, n, endpoint=False)
    return np.column_stack([np.cos(a), np.sin(a)]) * radius + np.asarray(center, dtype=float)


def rounded_rectangle(width: float, depth: float, radius: float, n_arc: int = 8) -> np.ndarray:
    """(4 n_arc, 2) outline of a width (x) by depth (y) rectangle centred at the origin, with
    corners rounded to ``radius``."""
    radius = min(radius, width / 2, depth / 2)
    cx, cy = width / 2 - radius, depth / 2 - radius
    points = []
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        a = np.linspace(k * np.pi / 2, (k + 1) * np.pi / 2, n_arc)
        points.append(np.column_stack([sx * cx + radius * np.cos(a), sy * cy + radius * np.sin(a)]))
    return np.concatenate(points)


def lofted(*sections: tuple[np.ndarray, float]) -> Shape:
    """Convex hull of planar outlines: each section = ((N, 2) xy outline, z). Exact if convex."""
    return convex(np.concatenate([np.column_stack([xy, np.full(len(xy), z)]) for xy, z in sections]))


def prism(outline: np.ndarray, z0: float, z1: float) -> Shape:
    """Convex prism: a convex (N, 2) outline extruded from z0 to z1."""
    return lofted((outline, z0), (outline, z1))


def revolved(
    z,
    r_outer,
    r_inner=None,
    *,
    angle: float = FULL_TURN,
    sectors: int = 16,
    bands=None,
    subdivisions: int = 4,
) -> Shape:
    """Solid of revolution about z, swept from +x over ``angle``: between consecutive knots the
    region r_inner <= r <= r_outer, radii varying linearly in z.

    z (K,) non-decreasing knots (repeat a knot to step ``r_inner``, e.g. a cup's floor);
    r_outer, r_inner (K,) radii (r_inner None = solid). Collision: for each band (knot indices in
    ``bands``, default every knot), a single convex part if the band is solid and a full turn,
    else ``sectors`` convex wedges; a wedge is the hull of its band's profile at
    ``subdivisions + 1`` angles, so it lies inside the outer surface and cuts the inner surface
    by a chord (depth r_inner (1 - cos(angle / 2 sectors))).
    """
    z = np.asarray(z, dtype=float)
    r_outer = np.asarray(r_outer, dtype=float)
    r_inner = np.zeros_like(z) if r_inner is None else np.asarray(r_inner, dtype=float)
    profile = np.concatenate([np.column_stack([r_outer, z]), np.column_stack([r_inner, z])[::-1]])
    keep = np.r_[True, np.any(np.diff(profile, axis=0) != 0, axis=1)]
    profile = profile[keep]
    full = np.isclose(angle, FULL_TURN)
    mesh = trimesh.creation.revolve(
        np.vstack([profile, profile[:1]]),
        angle=None if full else angle,
        cap=not full,
        sections=sectors * subdivisions,
    )
    clean(mesh)

    bands = range(len(z)) if bands is None else bands
    parts = []
    for k0, k1 in zip(bands[:-1], bands[1:]):
        if z[k1] <= z[k0]:
            continue
        zs, ro, ri = z[k0 : k1 + 1], r_outer[k0 : k1 + 1], r_inner[k0 : k1 + 1]
        if full and not ri.any():
            parts.append(_revolved_hull(zs, ro, ri, np.linspace(0, FULL_TURN, sectors * subdivisions, endpoint=False)))
            continue
        edges = np.linspace(0, angle, sectors + 1)
        for a0, a1 in zip(edges[:-1], edges[1:]):
            parts.append(_revolved_hull(zs, ro, ri, np.linspace(a0, a1, subdivisions + 1)))
    return Shape(mesh, tuple(parts))


def _revolved_hull(zs, r_outer, r_inner, angles) -> ConvexPart:
    """Convex part through the outer and inner profile points (r, z) at the given angles."""
    c, s = np.cos(angles), np.sin(angles)
    points = [
        np.column_stack([r * c, r * s, np.full_like(c, zk)])
        for zk, ro, ri in zip(zs, r_outer, r_inner)
        for r in (ro, ri)
    ]
    return ConvexPart(np.unique(np.concatenate(points).round(12), axis=0))


def cup(radius: float, height: float, wall: float, floor: float, top_radius: float | None = None,
        sectors: int = 16) -> Shape:
    """Open cup standing on z = 0, outer radius ``radius`` at the bottom widening linearly to
    ``top_radius`` (default: straight) at the rim, radial ``wall`` thickness, solid ``floor``:
    one floor part + ``sectors`` wall wedges."""
    top = radius if top_radius is None else top_radius
    at_floor = radius + (top - radius) * floor / height
    return revolved(
        [0.0, floor, floor, height],
        [radius, at_floor, at_floor, top],
        [0.0, 0.0, at_floor - wall, top - wall],
        sectors=sectors,
    )


def bowl(rim_radius: float, height: float, wall: float, foot_radius: float, floor: float) -> Shape:
    """Spherical-cap shell standing on z = 0: outer sphere through the flat foot circle
    (``foot_radius``, z 0) and the rim (``rim_radius``, ``height``), concentric inner sphere
    ``wall`` smaller, flat inner floor at z = ``floor`` (>= wall): floor part + 3 bands x 16
    wall wedges."""
    zc = (height**2 + rim_radius**2 - foot_radius**2) / (2 * height)  # outer sphere centre on z
    r_out = np.hypot(foot_radius, zc)
    z_wall = np.linspace(floor, height, 10)
    z = np.r_[0.0, floor, z_wall]
    outer = np.sqrt(r_out**2 - (z - zc) ** 2)
    inner = np.r_[0.0, 0.0, np.sqrt((r_out - wall) ** 2 - (z_wall - zc) ** 2)]
    return revolved(z, outer, inner, bands=[0, 1, 2, 5, 8, 11])


def side_handle(inner_radius: float, z_mid: float, loop: float, tube_radius: float, sweep: float) -> Shape:
    """Handle on the +x side of a vertical cylindrical wall of inner radius ``inner_radius``: a
    circular arc of radius ``loop`` in the xz plane spanning ``sweep`` radians about height
    ``z_mid``, its ends sunk in the wall with the tube flush to the inner surface."""
    end_x = inner_radius + tube_radius
    centre_x = end_x - loop * np.cos(sweep / 2)
    a = np.linspace(-sweep / 2, sweep / 2, 13)
    path = np.column_stack([centre_x + loop * np.cos(a), np.zeros_like(a), z_mid + loop * np.sin(a)])
    return tube(path, tube_radius)


def tube(path, radius: float, closed: bool = False, sides: int = 16) -> Shape:
    """Circular tube of ``radius`` swept along ``path`` (K, 3), flat-capped unless ``closed``
    (the last point joins the first: a ring). Collision: one convex part per segment, the hull of
    spheres of ``radius`` at its ends (so the pieces round off the ends of an open tube)."""
    path = np.asarray(path, dtype=float)
    profile = shapely.geometry.Polygon(circle(radius, sides))
    mesh = trimesh.creation.sweep_polygon(profile, np.vstack([path, path[:1]]) if closed else path)
    clean(mesh)
    ends = np.vstack([path, path[:1]]) if closed else path
    ball = trimesh.creation.icosphere(1, radius).vertices
    parts = tuple(ConvexPart(np.concatenate([ball + a, ball + b])) for a, b in zip(ends[:-1], ends[1:]))
    return Shape(mesh, parts)


def clean(mesh: trimesh.Trimesh) -> None:
    """Merge coincident vertices (ignoring normals and UVs), drop degenerate faces and unused
    vertices, and turn a closed mesh of negative volume outward, in place."""
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if mesh.volume < 0:
        mesh.invert()
