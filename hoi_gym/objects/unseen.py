"""A fixed test set of 24 user-style meshes, for checking a method on shapes nobody tuned it for.

None is a YCB proxy, and none comes from the procedural families' builders: they are trimesh
primitives, booleans, extrusions and sweeps (handles, rings, thin plates, long and flat shapes,
non-convex channels and hooks, 1 to 30 cm), written to mesh files in four formats and loaded through
:func:`~hoi_gym.objects.from_mesh` with a material density, exactly as a user's file would be
(repair, decimation, CoACD decomposition, cached on disk). Every mesh is in metres, z up in the
pose it rests in, and the same on every call (the one random shape has a fixed seed)::

    from hoi_gym.objects.unseen import unseen_objects
    for obj in unseen_objects("out/unseen"):   # ObjectAsset named "mesh/<name>"
        ...
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely.geometry
import trimesh
from trimesh import transformations as tf

from . import shapes
from .asset import ObjectAsset
from .mesh_import import from_mesh


@dataclass(frozen=True)
class UnseenMesh:
    """One mesh of the set: ``build()`` returns it (metres, z up), ``density`` [kg/m^3] is its
    material's, ``suffix`` the file format it is written in."""

    name: str
    build: Callable[[], trimesh.Trimesh]
    density: float
    suffix: str


def _union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(meshes, engine="manifold")


def _difference(a: trimesh.Trimesh, *cut: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([a, *cut], engine="manifold")


def _at(mesh: trimesh.Trimesh, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> trimesh.Trimesh:
    return mesh.apply_translation((x, y, z))


def _lying(mesh: trimesh.Trimesh, axis=(0.0, 1.0, 0.0)) -> trimesh.Trimesh:
    """``mesh`` turned a quarter about ``axis`` (default: its z axis onto x)."""
    return mesh.apply_transform(tf.rotation_matrix(np.pi / 2, axis))


def _extruded(outline, height: float, holes=()) -> trimesh.Trimesh:
    """A (N, 2) outline (with (M, 2) holes) extruded from z = 0 to ``height``."""
    return trimesh.creation.extrude_polygon(shapely.geometry.Polygon(outline, holes), height)


def _arc(radius: float, start: float, stop: float, n: int = 16) -> np.ndarray:
    """(n, 3) points on a circle of ``radius`` about the origin in the xy plane, angles in radians."""
    a = np.linspace(start, stop, n)
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)])


def _mug() -> trimesh.Trimesh:
    handle = _lying(trimesh.creation.torus(0.028, 0.006, 32, 12), (1.0, 0.0, 0.0))  # a vertical loop
    body = _union(_at(trimesh.creation.cylinder(0.04, 0.095, sections=48), z=0.0475), _at(handle, x=0.045, z=0.05))
    return _difference(body, _at(trimesh.creation.cylinder(0.036, 0.095, sections=48), z=0.0535))  # 6 mm floor


def _bowl() -> trimesh.Trimesh:
    shell = _difference(trimesh.creation.icosphere(3, 0.07), trimesh.creation.icosphere(3, 0.066))
    half = _difference(shell, _at(trimesh.creation.box((0.2, 0.2, 0.1)), z=0.05 - 0.03))  # rim 3 cm below the centre
    return _difference(half, _at(trimesh.creation.box((0.2, 0.2, 0.1)), z=-0.05 - 0.066))  # a flat foot


def _star() -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 10, endpoint=False) + np.pi / 2
    r = np.where(np.arange(10) % 2 == 0, 0.05, 0.02)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _hexagon(across_flats: float) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    return np.column_stack([np.cos(a), np.sin(a)]) * across_flats / np.sqrt(3)


def _goblet() -> trimesh.Trimesh:
    """Foot, thin stem and an open cup, revolved about z (profile (r, z) pairs)."""
    profile = [(0, 0), (0.035, 0), (0.035, 0.005), (0.005, 0.008), (0.005, 0.075), (0.04, 0.09), (0.04, 0.15),
               (0.037, 0.15), (0.037, 0.093), (0.0, 0.08)]
    return trimesh.creation.revolve(np.array(profile + profile[:1], dtype=float), sections=48)


def _pebble() -> trimesh.Trimesh:
    points = np.random.default_rng(7).normal(size=(40, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    return trimesh.convex.convex_hull(points * (0.035, 0.025, 0.015))


def _spatula() -> trimesh.Trimesh:
    handle = _at(trimesh.creation.box((0.15, 0.015, 0.008)), x=-0.075, z=0.004)
    blade = _at(trimesh.creation.box((0.09, 0.07, 0.003)), x=0.045, z=0.0015)
    return _union(handle, blade)


def _tray() -> trimesh.Trimesh:
    return _difference(_at(trimesh.creation.box((0.3, 0.2, 0.03)), z=0.015),
                       _at(trimesh.creation.box((0.292, 0.192, 0.03)), z=0.019))


UNSEEN_MESHES: tuple[UnseenMesh, ...] = (
    UnseenMesh("mug_with_handle", _mug, 2300.0, ".obj"),  # ceramic, 8 cm wide + a 3.4 cm loop
    UnseenMesh("torus", lambda: _at(trimesh.creation.torus(0.045, 0.012, 48, 16), z=0.012), 1100.0, ".stl"),
    UnseenMesh("bangle", lambda: trimesh.creation.annulus(0.032, 0.036, 0.01, sections=64), 1200.0, ".ply"),
    UnseenMesh("thin_plate_2mm", lambda: trimesh.creation.box((0.15, 0.1, 0.002)), 2700.0, ".off"),  # aluminium
    UnseenMesh("coaster", lambda: trimesh.creation.cylinder(0.05, 0.006, sections=64), 240.0, ".obj"),  # cork
    UnseenMesh("rod_30cm", lambda: _lying(trimesh.creation.cylinder(0.008, 0.3, sections=24)), 700.0, ".stl"),
    UnseenMesh("cube_1cm", lambda: trimesh.creation.box((0.01, 0.01, 0.01)), 7800.0, ".ply"),  # steel
    UnseenMesh("marble_2cm", lambda: trimesh.creation.icosphere(3, 0.01), 2500.0, ".off"),  # glass
    UnseenMesh("angle_bracket", lambda: _extruded([(0, 0), (0.08, 0), (0.08, 0.004), (0.004, 0.004), (0.004, 0.08),
                                                   (0, 0.08)], 0.05), 2700.0, ".obj"),  # an L standing on its edge
    UnseenMesh("u_channel", lambda: _extruded([(0, 0), (0.08, 0), (0.08, 0.06), (0.07, 0.06), (0.07, 0.01),
                                               (0.01, 0.01), (0.01, 0.06), (0, 0.06)], 0.04), 1000.0, ".stl"),
    UnseenMesh("cone", lambda: trimesh.creation.cone(0.04, 0.1, sections=48), 500.0, ".ply"),
    UnseenMesh("bowl", _bowl, 2300.0, ".off"),
    UnseenMesh("wedge", lambda: _lying(_extruded([(0, 0), (0.12, 0), (0, 0.03)], 0.05), (1.0, 0.0, 0.0)),
               1100.0, ".obj"),  # a rubber doorstop
    UnseenMesh("pill_capsule", lambda: _lying(trimesh.creation.capsule(0.06, 0.015, count=[24, 24]), (1.0, 0.0, 0.0)),
               1000.0, ".stl"),
    UnseenMesh("pebble", _pebble, 2600.0, ".ply"),
    UnseenMesh("star_prism", lambda: _extruded(_star(), 0.025), 600.0, ".off"),  # wood
    UnseenMesh("hook", lambda: shapes.tube(np.concatenate([[[0.12, 0.03, 0.0]], _arc(0.03, np.pi / 2, 3 * np.pi / 2)]),
                                           0.006).mesh, 7800.0, ".obj"),  # a steel J lying flat
    UnseenMesh("dumbbell", lambda: _union(_at(trimesh.creation.icosphere(3, 0.025), x=-0.07),
                                          _at(trimesh.creation.icosphere(3, 0.025), x=0.07),
                                          _lying(trimesh.creation.cylinder(0.01, 0.14, sections=24))),
               1200.0, ".stl"),
    UnseenMesh("pipe", lambda: _lying(trimesh.creation.annulus(0.017, 0.02, 0.15, sections=48)), 1400.0, ".ply"),
    UnseenMesh("goblet", _goblet, 2500.0, ".off"),
    UnseenMesh("spatula", _spatula, 1100.0, ".obj"),
    UnseenMesh("tray_30cm", _tray, 1000.0, ".stl"),
    UnseenMesh("banana", lambda: shapes.tube(_arc(0.1, np.radians(-60), np.radians(60), 24), 0.018).mesh,
               950.0, ".ply"),
    UnseenMesh("hex_nut", lambda: _extruded(_hexagon(0.03), 0.015, [shapes.circle(0.009)]), 7800.0, ".off"),
)


def write_unseen_meshes(folder, names=None) -> list[tuple[UnseenMesh, Path]]:
    """Write the set's meshes (or those called ``names``, in that order) to ``folder`` (created)
    as ``<name><suffix>``, overwriting; returns each with its path. Raises ValueError for an
    unknown name."""
    by_name = {entry.name: entry for entry in UNSEEN_MESHES}
    unknown = sorted(set(names or ()) - set(by_name))
    if unknown:
        raise ValueError(f"unknown unseen meshes {unknown}; choose from {sorted(by_name)}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for entry in (by_name[name] for name in names) if names else UNSEEN_MESHES:
        path = folder / f"{entry.name}{entry.suffix}"
        entry.build().export(path)
        out.append((entry, path))
    return out


def unseen_objects(folder=None, names=None) -> list[ObjectAsset]:
    """The set's meshes (or those called ``names``) written to ``folder`` (default: a temporary
    folder) by :func:`write_unseen_meshes` and loaded through :func:`from_mesh` at their
    material's density, as ObjectAssets named ``mesh/<name>``."""
    with tempfile.TemporaryDirectory() as tmp:
        return [from_mesh(path, density=entry.density) for entry, path in write_unseen_meshes(folder or tmp, names)]
