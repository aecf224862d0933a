"""Pure builders of simulation shapes: a watertight mesh plus convex collision pieces covering it.

Every builder returns a :class:`Shape` in its own frame (metres, z up, centred at the origin unless
stated); composites move pieces with :meth:`Shape.translated` / :meth:`Shape.transformed` and join
them with :func:`union`. Collision pieces are built analytically: MuJoCo primitives where a piece is
exactly one, otherwise convex vertex sets (MuJoCo collides with their convex hulls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.spatial
import shapely.geometry
import trimesh
from trimesh import transformations as tf

from .asset import CollisionPrimitive, ConvexPart

Piece = CollisionPrimitive | ConvexPart

FULL_TURN = 2.0 * np.pi
WEDGE_TOLERANCE = 0.1  # max deviation of a revolved wedge's inner face, as a fraction of the wall,
WEDGE_MAX_DEVIATION = 0.0005  # and in metres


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


def standing_box(extents) -> Shape:
    """Box of full ``extents`` (3,) standing on z = 0, centred in x and y; exact box primitive."""
    return box(extents).translated((0, 0, float(extents[2]) / 2))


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


def revolved(z, r_outer, r_inner=None, *, angle: float = FULL_TURN, bands=None, sections: int = 64) -> Shape:
    """Solid of revolution about z, swept from +x over ``angle``: between consecutive knots the
    region r_inner <= r <= r_outer, radii varying linearly in z; mesh with ``sections`` steps
    per turn.

    z (K,) non-decreasing knots (repeat a knot to step ``r_inner``, e.g. a cup's floor);
    r_outer, r_inner (K,) radii (r_inner None = solid). Collision, per band (knot indices in
    ``bands``, default every knot): a solid full-turn band is one convex part; any other band is
    a ring of convex wedges, each the hull of the band's outer profile sampled along its arc and
    of the ends of its inner face, a secant placed to deviate from the inner surface by +-half
    its sagitta (around the axis and along the profile); the wedge count keeps the azimuthal
    deviation within WEDGE_TOLERANCE of the band's thinnest wall and WEDGE_MAX_DEVIATION.
    """
    z = np.asarray(z, dtype=float)
    r_outer = np.asarray(r_outer, dtype=float)
    r_inner = np.zeros_like(z) if r_inner is None else np.asarray(r_inner, dtype=float)
    profile = np.concatenate([np.column_stack([r_outer, z]), np.column_stack([r_inner, z])[::-1]])
    profile = profile[np.r_[True, np.any(np.diff(profile, axis=0) != 0, axis=1)]]
    full = np.isclose(angle, FULL_TURN)
    mesh = trimesh.creation.revolve(np.vstack([profile, profile[:1]]), angle=None if full else angle,
                                    cap=not full, sections=max(4, round(sections * angle / FULL_TURN)))
    clean(mesh)

    bands = range(len(z)) if bands is None else bands
    parts = []
    for k0, k1 in zip(bands[:-1], bands[1:]):
        if z[k1] - z[k0] <= 1e-9:  # a step of r_inner, no band
            continue
        zs, ro, ri = z[k0 : k1 + 1], r_outer[k0 : k1 + 1], r_inner[k0 : k1 + 1]
        if full and not ri.any():
            arc = np.linspace(0, FULL_TURN, sections, endpoint=False)
            parts.append(ConvexPart(np.concatenate([_ring(ro, zs, arc), [[0, 0, zs[0]], [0, 0, zs[-1]]]])))
            continue
        inner_ends = _inner_secant(zs, ro, ri)
        n = _wedge_count(angle, float(ri.max()), float(np.min(ro - ri)))
        half = angle / n / 2
        push = (1 + 1 / np.cos(half)) / 2  # secant end radius: +-half the sagitta about the arc
        for a0 in np.linspace(0, angle, n + 1)[:-1]:
            outer = _ring(ro, zs, np.linspace(a0, a0 + 2 * half, 5))
            inner = _ring(inner_ends[:, 0] * push, inner_ends[:, 1], np.array([a0, a0 + 2 * half]))
            parts.append(ConvexPart(np.unique(np.concatenate([outer, inner]).round(12), axis=0)))
    return Shape(mesh, tuple(parts))


def _wedge_count(angle: float, radius: float, wall: float) -> int:
    """Wedges over ``angle`` so that a secant at ``radius`` deviates by at most
    min(WEDGE_TOLERANCE * wall, WEDGE_MAX_DEVIATION): deviation ~ radius * half_angle^2 / 4."""
    deviation = min(WEDGE_TOLERANCE * wall, WEDGE_MAX_DEVIATION)
    return int(np.clip(np.ceil(angle / 2 * np.sqrt(radius / (4 * deviation))), 2, 64))


def _inner_secant(zs, r_outer, r_inner) -> np.ndarray:
    """(2, 2) ends (r, z) of a band's inner face in the profile plane: the chord between the
    band's first and last inner points, moved towards the wall by half the distance the inner
    profile bulges beyond it, so the face deviates by +-half that sagitta (r clamped at 0)."""
    inner = np.column_stack([r_inner, zs])
    ends = inner[[0, -1]]
    chord = ends[1] - ends[0]
    normal = np.array([chord[1], -chord[0]]) / np.linalg.norm(chord)
    if normal @ (np.array([r_outer.mean(), zs.mean()]) - inner.mean(axis=0)) < 0:
        normal = -normal  # towards the wall
    bulge = max(0.0, float(np.max((inner - ends[0]) @ normal)))
    moved = ends + bulge / 2 * normal
    moved[:, 0] = np.maximum(moved[:, 0], 0.0)  # an end on the axis stays on it
    return moved


def _ring(radii, zs, angles) -> np.ndarray:
    """(len(zs) * len(angles), 3) points at radius radii[k], height zs[k], for each angle."""
    c, s = np.cos(angles), np.sin(angles)
    return np.concatenate([np.column_stack([r * c, r * s, np.full_like(c, zk)]) for r, zk in zip(radii, zs)])


def cup(radius: float, height: float, wall: float, floor: float, top_radius: float | None = None) -> Shape:
    """Open cup standing on z = 0, outer radius ``radius`` at the bottom widening linearly to
    ``top_radius`` (default: straight) at the rim, radial ``wall`` thickness, solid ``floor``:
    one floor part + a ring of wall wedges."""
    top = radius if top_radius is None else top_radius
    at_floor = radius + (top - radius) * floor / height
    return revolved(
        [0.0, floor, floor, height],
        [radius, at_floor, at_floor, top],
        [0.0, 0.0, at_floor - wall, top - wall],
    )


def open_box(extents, wall: float, open_top: bool = True) -> Shape:
    """Box of full ``extents`` (3,) standing on z = 0, centred in x and y, open at the top (or,
    ``open_top=False``, at the bottom: a lid): a floor and four walls ``wall`` thick; collision =
    their five box primitives."""
    x, y, z = (float(v) for v in extents)
    floor = box((x, y, wall)).translated((0, 0, wall / 2))
    height, mid = z - wall, wall + (z - wall) / 2
    walls = [box((wall, y, height)).translated((s * (x - wall) / 2, 0, mid)) for s in (-1, 1)]
    walls += [box((x - 2 * wall, wall, height)).translated((0, s * (y - wall) / 2, mid)) for s in (-1, 1)]
    shape = union(floor, *walls)
    return shape if open_top else shape.transformed(tf.rotation_matrix(np.pi, (1.0, 0.0, 0.0), (0.0, 0.0, z / 2)))


def bowl(rim_radius: float, height: float, wall: float, foot_radius: float, floor: float) -> Shape:
    """Bowl standing on z = 0: outer sphere through the flat foot circle (``foot_radius``, z 0)
    and the rim (``rim_radius``, ``height``); inner sphere through the floor centre (0, ``floor``)
    and the inner rim (``rim_radius - wall``, ``height``), so the cavity is concave down to its
    centre (a ball comes to rest there) and the wall thickens towards the foot. Collision: a foot
    part + 4 bands of wall wedges."""
    inner_rim = rim_radius - wall
    zc = (height**2 + rim_radius**2 - foot_radius**2) / (2 * height)  # outer sphere centre on z
    r_out = np.hypot(foot_radius, zc)
    zc_in = (inner_rim**2 + height**2 - floor**2) / (2 * (height - floor))
    r_in = zc_in - floor
    polar = np.linspace(np.arccos((zc - floor) / r_out), np.arccos((zc - height) / r_out), 9)
    z_wall = np.r_[floor, zc - r_out * np.cos(polar[1:])]  # knots evenly spaced along the wall
    z = np.r_[0.0, z_wall]
    outer = np.sqrt(r_out**2 - (z - zc) ** 2)
    inner = np.r_[0.0, np.sqrt(np.clip(r_in**2 - (z_wall - zc_in) ** 2, 0, None))]
    if not np.all(outer[1:] - inner[1:] > 0):
        raise ValueError(f"bowl: the inner surface crosses the outer one (wall {wall}, floor {floor})")
    return revolved(z, outer, inner, bands=[0, 1, 3, 5, 7, 9])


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
    if closed:
        path = np.vstack([path, path[:1]])
    mesh = trimesh.creation.sweep_polygon(shapely.geometry.Polygon(circle(radius, sides)), path)
    clean(mesh)
    ball = trimesh.creation.icosphere(1, radius).vertices
    parts = tuple(ConvexPart(np.concatenate([ball + a, ball + b])) for a, b in zip(path[:-1], path[1:]))
    return Shape(mesh, parts)


def contains(parts, points) -> np.ndarray:
    """(N,) bool: which ``points`` (N, 3) lie inside at least one collision piece."""
    points = np.asarray(points, dtype=float)
    inside = np.zeros(len(points), dtype=bool)
    for part in parts:
        if isinstance(part, ConvexPart):
            planes = scipy.spatial.ConvexHull(part.vertices).equations  # outward normal . p + offset <= 0
            inside |= np.all(points @ planes[:, :3].T + planes[:, 3] <= 1e-9, axis=1)
            continue
        rot = tf.quaternion_matrix(part.quat)[:3, :3]
        p = (points - np.asarray(part.pos)) @ rot  # into the primitive frame
        size = np.asarray(part.size)
        if part.kind == "box":
            inside |= np.all(np.abs(p) <= size, axis=1)
        elif part.kind == "sphere":
            inside |= np.linalg.norm(p, axis=1) <= size[0]
        elif part.kind == "ellipsoid":
            inside |= np.sum((p / size) ** 2, axis=1) <= 1
        elif part.kind == "cylinder":
            inside |= (np.hypot(p[:, 0], p[:, 1]) <= size[0]) & (np.abs(p[:, 2]) <= size[1])
        elif part.kind == "capsule":
            axis_gap = np.clip(np.abs(p[:, 2]) - size[1], 0, None)
            inside |= np.hypot(np.hypot(p[:, 0], p[:, 1]), axis_gap) <= size[0]
    return inside


def clean(mesh: trimesh.Trimesh) -> None:
    """Merge coincident vertices (ignoring normals and UVs), drop degenerate faces and unused
    vertices, and turn a closed mesh of negative volume outward, in place."""
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if mesh.volume < 0:
        mesh.invert()
