"""Seeded generator of everyday graspable objects (3 to 25 cm, 15 shape families).

Object ``index`` of ``seed`` is drawn from its own random stream, ``SeedSequence([seed, index])``,
so it is the same however it is requested (alone, in a batch, in any order, in any process).
Every object is built analytically in milliseconds, faster than reading it back from disk, so the
cache is in-process only (an LRU keyed by (seed, index)).
"""

from __future__ import annotations

import functools

import numpy as np
import tqdm

from . import shapes as sh
from .asset import ObjectAsset
from .assembly import assemble

COLLECTION = "procedural"
DENSITY_RANGE = (200.0, 1500.0)  # kg/m^3: foam, wood, plastics, filled containers
# Deviation: mass = density x volume is capped at MAX_MASS. Solid blocks 25 cm across would weigh
# several kg at 1500 kg/m^3; everyday objects that big are hollow containers, and the hand lifts ~1 kg.
MAX_MASS = 1.0
FRICTION = 0.8
CACHE_SIZE = 2048  # about 100 kB per object


def procedural_name(seed: int, index: int) -> str:
    """Registry name of one object, ``procedural/<seed>/<index>``."""
    return f"{COLLECTION}/{seed}/{index}"


@functools.lru_cache(maxsize=CACHE_SIZE)
def procedural_object(seed: int, index: int) -> ObjectAsset:
    """Object ``index`` (>= 0) of generator ``seed`` (>= 0)."""
    if seed < 0 or index < 0:
        raise ValueError(f"procedural seed and index must be >= 0, got seed {seed}, index {index}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    family = FAMILIES[int(rng.integers(len(FAMILIES)))]
    shape = _BUILDERS[family](rng)
    material = float(rng.uniform(*DENSITY_RANGE))
    return assemble(
        procedural_name(seed, index),
        shape,
        mass=min(material * shape.mesh.volume, MAX_MASS),
        friction=FRICTION,
        metadata={"source": COLLECTION, "family": family, "seed": seed, "index": index,
                  "material_density": material},
    )


def procedural_objects(n: int, seed: int = 0, progress: bool | None = None) -> list[ObjectAsset]:
    """Objects 0 .. n-1 of generator ``seed``; ``progress`` shows a bar (default: when n >= 500)."""
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    show = n >= 500 if progress is None else progress
    return [procedural_object(seed, i) for i in tqdm.trange(n, desc="procedural objects", disable=not show)]


# --- families: rng -> Shape (metres) --------------------------------------------------------------


def _box(rng) -> sh.Shape:
    x, y = rng.uniform(0.02, 0.12, 2)
    return sh.box((x, y, rng.uniform(0.03, min(0.25, 4 * min(x, y)))))


def _rounded_box(rng) -> sh.Shape:
    x, y = rng.uniform(0.03, 0.15, 2)
    outline = sh.rounded_rectangle(x, y, rng.uniform(0.1, 0.5) * min(x, y), n_arc=8)
    return sh.prism(outline, 0.0, rng.uniform(0.02, min(0.2, 4 * min(x, y))))


def _cylinder(rng) -> sh.Shape:
    r = rng.uniform(0.015, 0.06)
    return sh.cylinder(r, rng.uniform(0.03, min(0.25, 8 * r)))


def _sphere(rng) -> sh.Shape:
    return sh.sphere(rng.uniform(0.015, 0.06))


def _ellipsoid(rng) -> sh.Shape:
    a, b = rng.uniform(0.02, 0.08, 2)
    return sh.ellipsoid((a, b, rng.uniform(0.4, 0.9) * min(a, b)))  # lying on its shortest axis


def _capsule(rng) -> sh.Shape:
    r = rng.uniform(0.01, 0.035)
    return sh.capsule(r, rng.uniform(max(0.06, 3 * r), 0.25)).transformed(sh.rotation_to_x())


def _frustum(rng) -> sh.Shape:
    r0 = rng.uniform(0.02, 0.06)
    h = rng.uniform(0.03, min(0.25, 6 * r0))
    return sh.revolved([0.0, h], [r0, r0 * rng.uniform(0.3, 1.2)])


def _bottle(rng) -> sh.Shape:
    r = rng.uniform(0.02, 0.05)
    body, shoulder, neck = rng.uniform(0.06, 0.16), rng.uniform(0.02, 0.05), rng.uniform(0.015, 0.04)
    r_neck = r * rng.uniform(0.25, 0.45)
    z = np.array([0.0, body, body + shoulder / 2, body + shoulder, body + shoulder + neck])
    radii = [r, r, (r + r_neck) / 2 + 0.3 * (r - r_neck), r_neck, r_neck]
    return sh.revolved(z * min(1.0, 0.25 / z[-1]), radii)


def _cup(rng) -> sh.Shape:
    r = rng.uniform(0.025, 0.045)
    h = rng.uniform(0.06, 0.15)
    wall = rng.uniform(0.003, 0.006)
    return sh.cup(r, h, wall, floor=wall + rng.uniform(0.001, 0.005), top_radius=r * rng.uniform(1.0, 1.3))


def _mug(rng) -> sh.Shape:
    r = rng.uniform(0.03, 0.05)
    h = rng.uniform(0.07, 0.12)
    wall = rng.uniform(0.003, 0.006)
    tube = rng.uniform(0.004, 0.007)
    handle = sh.side_handle(r - wall, h * rng.uniform(0.45, 0.6), loop=h * rng.uniform(0.2, 0.3),
                            tube_radius=tube, sweep=np.radians(rng.uniform(150, 230)))
    return sh.union(sh.cup(r, h, wall, floor=wall + 0.002), handle)


def _bowl(rng) -> sh.Shape:
    rim = rng.uniform(0.05, 0.11)
    wall = rng.uniform(0.003, 0.006)
    return sh.bowl(rim, rng.uniform(0.3, 0.6) * rim, wall, foot_radius=rng.uniform(0.35, 0.55) * rim,
                   floor=wall + 0.001)


def _l_block(rng) -> sh.Shape:
    (l1, l2), (w1, w2), t = rng.uniform(0.06, 0.2, 2), rng.uniform(0.02, 0.05, 2), rng.uniform(0.02, 0.05)
    return sh.union(sh.box((l1, w1, t)).translated((l1 / 2, w1 / 2, 0)),
                    sh.box((w2, l2, t)).translated((w2 / 2, l2 / 2, 0)))


def _t_block(rng) -> sh.Shape:
    (l1, l2), (w1, w2), t = rng.uniform(0.06, 0.2, 2), rng.uniform(0.02, 0.05, 2), rng.uniform(0.02, 0.05)
    return sh.union(sh.box((l1, w1, t)), sh.box((w2, l2, t)).translated((0, -l2 / 2, 0)))


def _torus(rng) -> sh.Shape:
    big = rng.uniform(0.03, 0.08)
    ring = np.column_stack([sh.circle(big, 24), np.zeros(24)])
    return sh.tube(ring, rng.uniform(0.008, min(0.02, 0.5 * big)), closed=True)


def _mallet(rng) -> sh.Shape:
    """Handle lying along x with its end in a box head; both rest on the table."""
    r, length = rng.uniform(0.008, 0.015), rng.uniform(0.1, 0.2)
    head = rng.uniform([0.03, 0.06], [0.06, 0.12])
    handle = sh.cylinder(r, length).transformed(sh.rotation_to_x()).translated((length / 2, 0, r))
    return sh.union(handle, sh.box((head[0], head[1], head[0])).translated((length, 0, head[0] / 2)))


_BUILDERS = {
    "box": _box,
    "rounded_box": _rounded_box,
    "cylinder": _cylinder,
    "sphere": _sphere,
    "ellipsoid": _ellipsoid,
    "capsule": _capsule,
    "frustum": _frustum,
    "bottle": _bottle,
    "cup": _cup,
    "mug": _mug,
    "bowl": _bowl,
    "l_block": _l_block,
    "t_block": _t_block,
    "torus": _torus,
    "mallet": _mallet,
}
FAMILIES = tuple(_BUILDERS)
