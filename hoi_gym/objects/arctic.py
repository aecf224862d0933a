"""Procedural stand-ins for the 10 ARCTIC objects of ArtiGrasp, sized and weighed by
``assets/arctic_standin.tsv`` (its header gives the sources of every figure).

Each part is built from boxes, cylinders and convex prisms whose bounding box is the table's size
for that part (x, y, z), and gets the table's mass and the inertia of its solid at that mass.
Object frame (:mod:`hoi_gym.objects.articulated`): x front, y left, z up; at angle 0 the object is
closed, a positive angle opens it. Collision: the primitives themselves (the ketchup bottle's body
is one convex prism).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from hoi_gym.io import tsv_rows

from . import shapes as sh
from .articulated import ArticulatedAsset, assemble_articulated
from .layouts import BACK_HINGE, Layout, door_layout, lever_layout, lid_layout

COLLECTION = "arctic"
FRICTION = 0.8  # the parts' contact friction with the hand, as for the rigid objects
BOX_WALL = 0.005  # cardboard box and lid walls [m]


@dataclass(frozen=True)
class ArcticEntry:
    """One row of arctic_standin.tsv; sizes (x, y, z) in metres."""

    name: str
    base_mass: float
    top_mass: float
    base_size: tuple[float, float, float]
    top_size: tuple[float, float, float]
    upper: float
    damping: float
    frictionloss: float
    layout: str


@functools.cache
def arctic_table() -> tuple[ArcticEntry, ...]:
    """The 10 rows of arctic_standin.tsv in table order."""
    rows = []
    for fields in tsv_rows(__package__, "assets/arctic_standin.tsv"):
        name, base_mass, top_mass, base_mm, top_mm, upper, damping, frictionloss, layout = fields
        rows.append(ArcticEntry(
            name=name, base_mass=float(base_mass), top_mass=float(top_mass),
            base_size=tuple(float(v) / 1000 for v in base_mm.split("x")),
            top_size=tuple(float(v) / 1000 for v in top_mm.split("x")),
            upper=float(upper), damping=float(damping), frictionloss=float(frictionloss), layout=layout,
        ))
    return tuple(rows)


def arctic_names() -> list[str]:
    """Registry names of the stand-ins, e.g. ``arctic/laptop``."""
    return [f"{COLLECTION}/{e.name}" for e in arctic_table()]


@functools.cache
def arctic_object(name: str) -> ArticulatedAsset:
    """The stand-in of one table object (``name`` without the ``arctic/`` prefix), built once per
    process."""
    entry = next(e for e in arctic_table() if e.name == name)
    # Deviation: SPEC §0.2's stand-ins are procedural URDFs read with yourdfpy; built directly (to_urdf writes them)
    return assemble_articulated(
        f"{COLLECTION}/{name}", _LAYOUTS[name](entry.base_size, entry.top_size),
        masses=(entry.base_mass, entry.top_mass), limits=(0.0, entry.upper), damping=entry.damping,
        frictionloss=entry.frictionloss, friction=FRICTION, metadata={"source": COLLECTION, "layout": entry.layout},
    )


# --- layouts: (base size, top size) in metres -> Layout ---------------------------------------


def _slabs(base_size, top_size) -> Layout:
    """Laptop, notebook, phone: a top slab on a base slab, hinged on the back top edge."""
    return lid_layout(sh.standing_box(base_size), sh.standing_box(top_size), -base_size[0] / 2)


def _box(base_size, top_size) -> Layout:
    lid = sh.open_box(top_size, BOX_WALL, open_top=False)
    return lid_layout(sh.open_box(base_size, BOX_WALL), lid, -base_size[0] / 2)


def _capsule_machine(base_size, top_size) -> Layout:
    return lid_layout(sh.standing_box(base_size), sh.standing_box(top_size), -top_size[0] / 2)


def _espresso_machine(base_size, top_size) -> Layout:
    return lever_layout(base_size, top_size[0] / 2, top_size[2])


def _ketchup(base_size, top_size) -> Layout:
    """Rounded bottle body (80% of the height) and a neck of 0.8 of its depth; a round lid."""
    x, y, z = base_size
    body = sh.prism(sh.rounded_rectangle(x, y, 0.4 * y, n_arc=10), 0.0, 0.8 * z)
    neck = sh.cylinder(0.4 * y, 0.2 * z + 0.005).translated((0, 0, 0.9 * z - 0.0025))
    lid = sh.cylinder(top_size[0] / 2, top_size[2], sections=48)
    return lid_layout(sh.union(body, neck), lid, -top_size[0] / 2)


def _microwave(base_size, top_size) -> Layout:
    return door_layout(base_size, top_size)


def _mixer(base_size, top_size) -> Layout:
    """Foot (a quarter of the height) and a back column (a quarter of the depth); the head (0.38
    of the top's height) lies on the column, a whisk (radius 0.2 of the head's width) hangs from
    its front half."""
    x, y, z = base_size
    tx, ty, tz = top_size
    foot = sh.box((x, y, z / 4)).translated((0, 0, z / 8))
    column = sh.box((x / 4, y, z)).translated((-3 * x / 8, 0, z / 2))
    head_height, back = 0.38 * tz, -x / 2
    head = sh.box((tx, ty, head_height)).translated((back + tx / 2, 0, z + head_height / 2))
    whisk_length = tz - head_height / 2  # reaches halfway into the head
    whisk_z = z + head_height - tz + whisk_length / 2
    whisk = sh.cylinder(0.2 * ty, whisk_length).translated((back + 0.7 * tx, 0, whisk_z))
    return Layout(sh.union(foot, column), sh.union(head, whisk), BACK_HINGE, (back, 0.0, z))


def _waffle_iron(base_size, top_size) -> Layout:
    """A round plate (diameter = the y size) with a handle at the front making up the x size (a
    quarter of the diameter wide); the lid likewise, hinged on the plate's back rim."""

    def plate(size) -> sh.Shape:
        x, y, z = size
        radius, reach = y / 2, x - y  # the handle's reach beyond the rim
        disc = sh.cylinder(radius, z, sections=64).translated((0, 0, z / 2))
        handle = sh.box((reach + 0.01, y / 4, z)).translated((radius + reach / 2 - 0.005, 0, z / 2))
        return sh.union(disc, handle)

    return lid_layout(plate(base_size), plate(top_size), -base_size[1] / 2)


_LAYOUTS = {
    "box": _box,
    "capsulemachine": _capsule_machine,
    "espressomachine": _espresso_machine,
    "ketchup": _ketchup,
    "laptop": _slabs,
    "microwave": _microwave,
    "mixer": _mixer,
    "notebook": _slabs,
    "phone": _slabs,
    "waffleiron": _waffle_iron,
}
