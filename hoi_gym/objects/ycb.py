"""Procedural proxies of the 21 DexYCB objects, sized and weighed by ``assets/ycb_proxy.tsv``.

Each proxy stands in its canonical resting pose (z up). Its size along x, y, z comes from the
table's bbox_mm through a per-object layout (which bbox entry sets which axis; None = not set by
the table, e.g. the protrusion of a mug's handle); its mass is the table's mass_kg exactly.
Collision: the table's MuJoCo primitive where the reference code used box/cylinder, otherwise
analytic convex pieces (primitives where a piece is exactly one).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from hoi_gym.io import tsv_rows

import numpy as np
import trimesh
from trimesh import transformations as tf

from . import shapes as sh
from .asset import ObjectAsset
from .assembly import assemble

COLLECTION = "ycb"
FRICTION = 0.8  # D-Grasp's object friction with the hand


@dataclass(frozen=True)
class YcbEntry:
    """One row of ycb_proxy.tsv: bbox_mm as given (2 or 3 numbers), dgrasp_dims in metres."""

    id: int
    name: str
    mass: float
    dgrasp_prim: str
    dgrasp_dims: tuple[float, ...]
    bbox_mm: tuple[float, ...]
    proxy_shape: str

    @property
    def target_extents(self) -> tuple[float | None, float | None, float | None]:
        """Proxy size along object x, y, z [m] that the table prescribes (None = free)."""
        return tuple(None if i is None else self.bbox_mm[i] / 1000 for i in _PROXIES[self.name][1])


@functools.cache
def ycb_table() -> tuple[YcbEntry, ...]:
    """The 21 rows of ycb_proxy.tsv in table order."""
    rows = []
    for fields in tsv_rows(__package__, "assets/ycb_proxy.tsv"):
        id_, name, mass, prim, dims, bbox, shape = fields
        rows.append(
            YcbEntry(
                id=int(id_),
                name=name,
                mass=float(mass),
                dgrasp_prim=prim,
                dgrasp_dims=() if dims == "-" else tuple(float(v) for v in dims.split()),
                bbox_mm=tuple(float(v) for v in bbox.split("x")),
                proxy_shape=shape,
            )
        )
    return tuple(rows)


def ycb_names() -> list[str]:
    """Registry names of the proxies, e.g. ``ycb/003_cracker_box``."""
    return [f"{COLLECTION}/{e.name}" for e in ycb_table()]


@functools.cache
def ycb_proxy(name: str) -> ObjectAsset:
    """The proxy of one table object (``name`` without the ``ycb/`` prefix), built once per process."""
    entry = next(e for e in ycb_table() if e.name == name)
    builder = _PROXIES[name][0]
    return assemble(
        f"{COLLECTION}/{name}",
        builder(entry.target_extents),
        mass=entry.mass,
        friction=FRICTION,
        metadata={"source": COLLECTION, "ycb_id": entry.id, "proxy_shape": entry.proxy_shape},
    )


# --- builders: size (x, y, z) in metres -> Shape ------------------------------------------------


def _can(size) -> sh.Shape:
    return sh.cylinder(size[1] / 2, size[2], sections=64)


def _marker(size) -> sh.Shape:
    """Capsule lying along x. Deviation: the table's dgrasp_prim says box (with radius-height
    dims, 0.009 0.121); its proxy_shape says capsule, a MuJoCo primitive too: the capsule is used."""
    return sh.capsule(size[2] / 2, size[0]).transformed(sh.rotation_to_x())


def _rounded_box(size) -> sh.Shape:
    """Box with rounded vertical edges; collision = the reference code's box primitive."""
    x, y, z = size
    outline = sh.rounded_rectangle(x, y, 0.3 * x, n_arc=10)
    return sh.Shape(sh.prism(outline, -z / 2, z / 2).mesh, sh.box(size).parts)


def _mustard(size) -> sh.Shape:
    """Flat rounded body with a tapered shoulder (one convex part) and a narrow cylindrical cap."""
    x, y, z = size
    outline = sh.rounded_rectangle(x, y, 0.4 * x, n_arc=10)
    neck_z, neck_r = 0.86 * z, 0.24 * x
    body = sh.lofted((outline, 0.0), (outline, 0.66 * z), (sh.circle(neck_r, 32), neck_z))
    cap = sh.cylinder(0.2 * x, z - neck_z + 0.005).translated((0, 0, (z + neck_z - 0.005) / 2))
    return sh.union(body, cap)


def _bleach(size) -> sh.Shape:
    """Rounded body; above it a neck at the front (-y) with a cap and, at the back, a handle bar
    joined to the neck by a bridge, leaving a through-notch for the fingers."""
    x, y, z = size
    body_top, cap_r, neck_y = 0.70 * z, 0.13 * y, -0.25 * y
    outline = sh.rounded_rectangle(x, y, 0.35 * x, n_arc=10)
    body = sh.prism(outline, 0.0, body_top)
    front = outline[outline[:, 1] <= 0.05 * y]
    neck_top = 0.9 * z
    neck = sh.lofted((front, body_top - 0.005), (sh.circle(cap_r * 1.1, 32, (0, neck_y)), neck_top))
    cap = sh.cylinder(cap_r, z - neck_top + 0.005).translated((0, neck_y, (z + neck_top - 0.005) / 2))
    bar_y0, bridge_z0 = 0.28 * y, neck_top - 0.12 * (z - body_top)
    bar = sh.box((0.5 * x, y / 2 - bar_y0, neck_top - body_top + 0.005))
    bar = bar.translated((0, (y / 2 + bar_y0) / 2, (neck_top + body_top - 0.005) / 2))
    bridge = sh.box((0.5 * x, y / 2 - neck_y, neck_top - bridge_z0))
    bridge = bridge.translated((0, (y / 2 + neck_y) / 2, (neck_top + bridge_z0) / 2))
    return sh.union(body, neck, cap, bar, bridge)


def _banana(size) -> sh.Shape:
    """Tube bent along an arc in the xy plane, tapered to the ends, lying on the table along its
    whole length: one convex part per segment (hull of the spheres at its ends)."""
    length, diameter = size[0], size[2]
    r_max, sagitta, stations = diameter / 2, 0.22 * length, 9
    t = np.linspace(0, 1, stations)
    radii = r_max * (0.45 + 0.55 * np.sin(np.pi * t))
    chord = length - 2 * radii[0]
    bend = (chord**2 / 4 + sagitta**2) / (2 * sagitta)  # radius of the arc through the centres
    half = np.arcsin(chord / 2 / bend)
    a = np.linspace(-half, half, stations)
    centres = np.column_stack([bend * np.sin(a), bend * np.cos(a), radii])
    ball = trimesh.creation.icosphere(2).vertices  # unit sphere, 162 vertices
    segments = [
        sh.convex(np.concatenate([ball * radii[i] + centres[i], ball * radii[i + 1] + centres[i + 1]]))
        for i in range(stations - 1)
    ]
    return sh.union(*segments)


def _mug(size) -> sh.Shape:
    """Cylinder cup with a ring handle (x set by the handle)."""
    radius, height = size[1] / 2, size[2]
    wall = 0.12 * radius
    body = sh.cup(radius, height, wall, floor=0.075 * height)
    handle = sh.side_handle(radius - wall, 0.55 * height, loop=0.27 * height, tube_radius=0.06 * height,
                            sweep=np.radians(230))
    return sh.union(body, handle)


def _pitcher(size) -> sh.Shape:
    """Tall thin-walled cylinder with a D handle on +x."""
    radius, height = size[1] / 2, size[2]
    wall = 0.004
    body = sh.cup(radius, height, wall, floor=0.006)
    handle = sh.side_handle(radius - wall, 0.58 * height, loop=0.2 * height, tube_radius=0.009,
                            sweep=np.radians(150))
    return sh.union(body, handle)


def _bowl(size) -> sh.Shape:
    rim = size[1] / 2
    return sh.bowl(rim, size[2], wall=0.004, foot_radius=0.44 * rim, floor=0.005)


def _drill(size) -> sh.Shape:
    """Pistol lying on its side: barrel box along x on top (+y), handle box below its rear,
    battery box at the bottom (-y)."""
    x, y, z = size
    barrel = sh.box((x, 0.3 * y, z)).translated((0, 0.35 * y, 0))
    handle = sh.box((0.25 * x, 0.62 * y, 0.78 * z)).translated((-0.15 * x, -0.01 * y, 0))
    battery = sh.box((0.45 * x, 0.2 * y, z)).translated((-0.15 * x, -0.4 * y, 0))
    return sh.union(barrel, handle, battery)


def _scissors(size) -> sh.Shape:
    """Flat: two finger rings side by side at -y, a pivot hub, and the closed blades tapering
    to +y."""
    x, y, z = size
    ring_out = x / 4
    ring_in, ring_h = 0.6 * ring_out, 0.7 * z
    ring = sh.revolved([0.0, ring_h], [ring_out] * 2, [ring_in] * 2)
    rings = [ring.translated((s * x / 4, -y / 2 + ring_out, 0)) for s in (-1, 1)]
    hub_y0 = -y / 2 + 1.6 * ring_out
    hub = sh.box((0.3 * x, 0.15 * y, z)).translated((0, hub_y0 + 0.075 * y, z / 2))
    blade_y0 = hub_y0 + 0.1 * y
    outline = np.array([[-0.14 * x, blade_y0], [0.14 * x, blade_y0], [0.02 * x, y / 2], [-0.02 * x, y / 2]])
    blades = sh.prism(outline, 0.0, 0.35 * z)
    return sh.union(*rings, hub, blades)


def _clamp(size) -> sh.Shape:
    """Flat C: a 270 degree ring sector opening to +y, with a handle bar below it (-y)."""
    x, y, z = size
    r_out = x / 2
    opening = np.radians(90)
    ring = sh.revolved([0.0, 0.75 * z], [r_out] * 2, [0.55 * r_out] * 2, angle=2 * np.pi - opening)
    turn = tf.rotation_matrix(np.pi / 2 + opening / 2, (0.0, 0.0, 1.0))  # gap centred on +y
    ring = ring.transformed(turn)
    ring = ring.translated((0, y / 2 - ring.mesh.bounds[1, 1], 0))
    handle_len = y - (ring.mesh.bounds[1, 1] - ring.mesh.bounds[0, 1]) + 0.1 * r_out  # overlaps the C
    handle = sh.box((0.25 * x, handle_len, z)).translated((0, -y / 2 + handle_len / 2, z / 2))
    return sh.union(ring, handle)


# name: (builder, layout) -- layout[axis] = index into bbox_mm setting that axis, None = free.
# Two-number bbox rows are (diameter, height) for standing round objects and (diameter, length)
# for lying ones; 021_bleach_cleanser's row lists height first (YCB: 250 x 98 x 65), and the
# proxy stands upright.
_PROXIES = {
    "002_master_chef_can": (_can, (0, 0, 1)),
    "003_cracker_box": (sh.box, (0, 1, 2)),
    "004_sugar_box": (sh.box, (0, 1, 2)),
    "005_tomato_soup_can": (_can, (0, 0, 1)),
    "006_mustard_bottle": (_mustard, (0, 1, 2)),
    "007_tuna_fish_can": (_can, (0, 0, 1)),
    "008_pudding_box": (sh.box, (0, 1, 2)),  # its dgrasp_dims (0.21 0.089 0.035) disagree: bbox wins
    "009_gelatin_box": (sh.box, (0, 1, 2)),
    "010_potted_meat_can": (_rounded_box, (0, 1, 2)),
    "011_banana": (_banana, (1, None, 0)),
    "019_pitcher_base": (_pitcher, (None, 0, 1)),
    "021_bleach_cleanser": (_bleach, (2, 1, 0)),
    "024_bowl": (_bowl, (0, 0, 1)),
    "025_mug": (_mug, (None, 0, 1)),
    "035_power_drill": (_drill, (0, 1, 2)),
    "036_wood_block": (sh.box, (0, 1, 2)),
    "037_scissors": (_scissors, (0, 1, 2)),
    "040_large_marker": (_marker, (1, 0, 0)),
    "051_large_clamp": (_clamp, (0, 1, 2)),
    "052_extra_large_clamp": (_clamp, (0, 1, 2)),
    "061_foam_brick": (sh.box, (0, 1, 2)),
}
