"""Import any user mesh file (OBJ, STL, PLY, GLB/GLTF, OFF) as a simulation-ready object.

Pipeline: read (geometry only) -> scale, turn ``up`` onto +z -> check the size -> repair to a
watertight solid (metadata ``repair``: ``none`` | ``filled_holes`` | ``voxel_remesh`` |
``convex_hull``) -> a decimated simulation copy (``sim_visual``) when over SIM_FACES faces ->
convex collision parts from a copy of at most DECOMPOSE_FACES faces (the hull when the solid is
nearly convex, else CoACD, cached on disk by content hash; metadata ``decomposition``) -> object
frame, mass, inertia. ``visual`` keeps the full-resolution repaired mesh for metrics.
"""

from __future__ import annotations

from pathlib import Path

import coacd
import manifold3d
import numpy as np
import scipy.ndimage
import trimesh

from . import cache
from .asset import ConvexPart, ObjectAsset
from .assembly import assemble
from .shapes import Shape, clean

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
MIN_EXTENT, MAX_EXTENT = 0.005, 2.0  # metres, largest extent after scaling
DEFAULT_DENSITY = 500.0  # kg/m^3, mid-range of everyday objects (procedural: 200-1500)
SIM_FACES = 10_000  # max faces of the simulation copy
DECOMPOSE_FACES = 3_000  # max faces of the copy given to CoACD (its time grows with faces: 7 s at 8k)
CONVEX_RATIO = 0.97  # volume / hull volume above which the hull alone is the collision shape
VOXELS = 48  # voxel remesh resolution along the largest extent (about 1 s)
VOXEL_CLOSING = 2  # voxels of morphological closing: seals holes up to about 4 voxels wide
# CoACD settings chosen for speed (seconds per mesh) at a concavity threshold of 5%. Its manifold
# preprocessing is off: the input is already repaired, and on a decimated (not always watertight)
# copy the preprocessing took 30-80 s instead of 11 s (a 3,000-face thin-walled cup).
COACD = dict(threshold=0.05, max_convex_hull=32, preprocess_mode="off", resolution=1000, mcts_nodes=10,
             mcts_iterations=60, decimate=True, max_ch_vertex=64, seed=0)
_UP = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "-x": (-1, 0, 0), "-y": (0, -1, 0), "-z": (0, 0, -1)}


def from_mesh(
    path,
    mass: float | None = None,
    scale: float = 1.0,
    density: float = DEFAULT_DENSITY,
    friction: float = 0.8,
    name: str | None = None,
    up: str = "z",
) -> ObjectAsset:
    """Object from a mesh file: vertices times ``scale`` are metres, the file's ``up`` axis
    ("x", "y", "z", "-x", ...) becomes +z; mass [kg] = ``mass`` or ``density`` [kg/m^3] x volume.
    Name defaults to ``mesh/<file stem>``. Raises FileNotFoundError or ValueError (unreadable or
    empty file, zero volume, largest extent outside [5 mm, 2 m], non-positive mass or scale)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if mass is not None and not mass > 0:
        raise ValueError(f"mass must be positive, got {mass}")
    if not scale > 0:
        raise ValueError(f"scale must be positive, got {scale}")
    if up not in _UP:
        raise ValueError(f"up must be one of {sorted(_UP)}, got {up!r}")

    raw = read_mesh(path)
    raw.apply_transform(trimesh.geometry.align_vectors(_UP[up], (0, 0, 1)) @ np.diag([scale] * 3 + [1]))
    _check_size(raw, path, scale)
    visual, repair = repaired(raw)
    if not visual.volume > 1e-12:
        raise ValueError(f"{path}: the mesh encloses no volume")
    sim = _decimated(visual, SIM_FACES)
    parts, decomposition = convex_parts(visual)
    return assemble(
        name or f"mesh/{path.stem}",
        Shape(visual, parts),
        mass=mass,
        density=None if mass is not None else density,
        friction=friction,
        metadata={"source": str(path), "repair": repair, "decomposition": decomposition,
                  "faces": len(visual.faces)},
        sim_visual=sim,
    )


def read_mesh(path: Path) -> trimesh.Trimesh:
    """Geometry of the file as one mesh (scenes concatenated, materials dropped); ValueError if
    unreadable, empty or not finite."""
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as err:  # trimesh raises many types for malformed files
        raise ValueError(f"cannot read mesh file {path}: {err}") from err
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ValueError(f"mesh file {path} contains no triangles")
    vertices = np.asarray(loaded.vertices, dtype=float)
    if not np.isfinite(vertices).all():
        raise ValueError(f"mesh file {path} has non-finite vertex coordinates")
    return trimesh.Trimesh(vertices, np.asarray(loaded.faces), process=False)


def _check_size(mesh: trimesh.Trimesh, path: Path, scale: float) -> None:
    extents = mesh.extents
    largest = float(extents.max())
    if largest == 0:
        raise ValueError(f"{path}: all vertices coincide: zero volume")
    if not MIN_EXTENT <= largest <= MAX_EXTENT:
        hint = scale * 10.0 ** np.round(np.log10(0.1 / largest))  # brings it to about 10 cm
        raise ValueError(
            f"{path}: largest extent {largest:.4g} m at scale={scale:g} is outside [{MIN_EXTENT}, {MAX_EXTENT}] m; "
            f"give the file's unit through `scale` (e.g. scale={hint:g})"
        )
    if extents.min() <= 1e-6 * largest:
        raise ValueError(f"{path}: the mesh is flat (extents {np.round(extents, 6)} m): zero volume")


def repaired(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, str]:
    """A watertight, outward-oriented copy and how it was obtained."""
    mesh = mesh.copy()
    clean(mesh)
    mesh.update_faces(mesh.unique_faces())
    if mesh.is_volume:
        return mesh, "none"
    trimesh.repair.fill_holes(mesh)
    trimesh.repair.fix_normals(mesh)
    if mesh.is_volume:
        return mesh, "filled_holes"
    remeshed = _voxel_remesh(mesh)
    if remeshed is not None:
        return remeshed, "voxel_remesh"
    return mesh.convex_hull, "convex_hull"


def _voxel_remesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    """Surface of the mesh's voxelised solid, or None if that encloses nothing (an open sheet).

    Shell = voxels hit by surface samples; solid = shell closed by VOXEL_CLOSING voxels and
    flood-filled. The surface is manifold3d's level set of the distance to the shell's voxel
    centres (positive inside), outset by a quarter voxel so that walls thinner than a voxel
    survive: within about half a voxel of the input surface."""
    pitch = float(mesh.extents.max()) / VOXELS
    pad = VOXEL_CLOSING + 2
    samples, _ = trimesh.sample.sample_surface(mesh, int(8 * mesh.area / pitch**2), seed=0)
    index = np.floor((samples - mesh.bounds[0]) / pitch).astype(int) + pad
    shell = np.zeros(index.max(axis=0) + pad + 1, dtype=bool)
    shell[tuple(index.T)] = True
    closed = scipy.ndimage.binary_dilation(shell, iterations=VOXEL_CLOSING)
    closed = scipy.ndimage.binary_fill_holes(closed)
    solid = scipy.ndimage.binary_erosion(closed, iterations=VOXEL_CLOSING, border_value=0) | shell
    if solid.sum() <= shell.sum():  # nothing enclosed: an open surface, not a solid
        return None
    distance = scipy.ndimage.distance_transform_edt(~shell)  # voxels to the nearest shell centre
    field = (np.where(solid, distance, -distance) + 0.25).tolist()  # lists: fast scalar access
    origin = [float(v) + (0.5 - pad) * pitch for v in mesh.bounds[0]]  # centre of voxel (0, 0, 0)
    top = [n - 2 for n in shell.shape]

    def field_at(x: float, y: float, z: float) -> float:
        """Trilinear interpolation of the field (called once per level-set grid point)."""
        u, v, w = (x - origin[0]) / pitch, (y - origin[1]) / pitch, (z - origin[2]) / pitch
        i, j, k = min(max(int(u), 0), top[0]), min(max(int(v), 0), top[1]), min(max(int(w), 0), top[2])
        u, v, w = u - i, v - j, w - k
        total = 0.0
        for di, fi in ((0, 1 - u), (1, u)):
            for dj, fj in ((0, 1 - v), (1, v)):
                row = field[i + di][j + dj]
                total += fi * fj * (row[k] * (1 - w) + row[k + 1] * w)
        return total

    bounds = [*origin, *(o + n * pitch for o, n in zip(origin, top))]
    surface = manifold3d.Manifold.level_set(field_at, bounds, pitch).to_mesh()
    out = trimesh.Trimesh(np.asarray(surface.vert_properties[:, :3], float), np.asarray(surface.tri_verts))
    clean(out)
    return out if out.is_volume else None


def _decimated(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh | None:
    """A quadric-decimated copy with ``max_faces`` faces (fast_simplification through trimesh),
    or None when ``mesh`` is already that small. Not guaranteed watertight."""
    if len(mesh.faces) <= max_faces:
        return None
    return mesh.simplify_quadric_decimation(face_count=max_faces)


def convex_parts(solid: trimesh.Trimesh) -> tuple[tuple[ConvexPart, ...], str]:
    """Convex collision parts of a watertight ``solid`` and the method used: its hull
    ("convex_hull") when nearly convex, else a CoACD decomposition of a copy of at most
    DECOMPOSE_FACES faces ("coacd")."""
    coarse = _decimated(solid, DECOMPOSE_FACES)
    return _convex_parts(solid, solid if coarse is None else coarse)


def _convex_parts(visual: trimesh.Trimesh, coarse: trimesh.Trimesh) -> tuple[tuple[ConvexPart, ...], str]:
    """Collision parts of the watertight ``visual`` and the method used: its hull
    ("convex_hull") when nearly convex, else a CoACD decomposition of its ``coarse`` copy ("coacd")."""
    hull = visual.convex_hull
    if visual.volume >= CONVEX_RATIO * hull.volume:
        return (ConvexPart(np.asarray(hull.vertices)),), "convex_hull"
    key = cache.content_key(repr(sorted(COACD.items())), coarse.vertices, coarse.faces)
    arrays = cache.load_arrays("convex", key)
    if arrays is None:
        coacd.set_log_level("error")
        pieces = coacd.run_coacd(coacd.Mesh(np.asarray(coarse.vertices), np.asarray(coarse.faces)), **COACD)
        arrays = [np.asarray(vertices, dtype=float) for vertices, _ in pieces]
        cache.save_arrays("convex", key, arrays)
    return tuple(ConvexPart(a) for a in arrays), "coacd"
