"""Seeded generator of hinged objects for scale (ArtiGrasp, SPEC §0.2): lids, hinged boxes, doors
and levers, parts 6 to 35 cm across (levers and doors thinner), bases up to 3 kg.

Object ``seed`` draws its kind from ``default_rng(seed)`` and everything else from its own stream,
``SeedSequence([seed, kind])``, so ``procedural_articulated(seed)`` is the same object as
``procedural_articulated(seed, <its kind>)``, however and in whatever order it is requested. The
hinge sits on a drawn edge (a lid or lever on any of the four sides, a door on the left or the
right), which varies the axis direction in the object frame. Cached in-process (an LRU).
"""

from __future__ import annotations

import functools

import numpy as np

from hoi_gym.checks import check_choice, check_int

from . import shapes as sh
from .articulated import ArticulatedAsset, assemble_articulated
from .layouts import Layout, door_layout, lever_layout, lid_layout

COLLECTION = "hinged"
KINDS = ("lid", "hinged_box", "door", "lever")
DENSITY_RANGE = (150.0, 1100.0)  # kg/m^3, mass / mesh volume: the ARCTIC stand-ins' parts span 150-1100
BASE_MASS_RANGE = (0.05, 3.0)  # kg, density x volume clipped to it: a 35 cm block would weigh 40 kg
TOP_MASS_RANGE = (0.005, 1.0)  # kg
DAMPING_RANGE = (0.0, 0.5)  # N m s/rad (SPEC §0.2)
FRICTIONLOSS_RANGE = (0.0, 0.02)  # N m
FRICTION = 0.8
CACHE_SIZE = 1024


def hinged_name(seed: int, kind: str) -> str:
    """Registry name of one object, ``hinged/<kind>/<seed>``."""
    return f"{COLLECTION}/{kind}/{seed}"


def kind_of(seed: int) -> str:
    """The kind that ``procedural_articulated(seed)`` draws."""
    return KINDS[int(np.random.default_rng(seed).integers(len(KINDS)))]


def procedural_articulated(seed: int, kind: str | None = None) -> ArticulatedAsset:
    """Hinged object ``seed`` (>= 0) of ``kind`` (one of KINDS; None: drawn from the seed)."""
    seed = check_int("procedural_articulated: seed", seed, minimum=0)
    kind = kind_of(seed) if kind is None else check_choice("procedural_articulated: kind", kind, KINDS)
    return _hinged(seed, kind)


@functools.lru_cache(maxsize=CACHE_SIZE)
def _hinged(seed: int, kind: str) -> ArticulatedAsset:
    rng = np.random.default_rng(np.random.SeedSequence([seed, KINDS.index(kind)]))
    layout, upper = _BUILDERS[kind](rng)
    densities = rng.uniform(*DENSITY_RANGE, 2)
    masses = (float(np.clip(densities[0] * layout.base.mesh.volume, *BASE_MASS_RANGE)),
              float(np.clip(densities[1] * layout.top.mesh.volume, *TOP_MASS_RANGE)))
    return assemble_articulated(
        hinged_name(seed, kind), layout, masses=masses, limits=(0.0, upper),
        damping=float(rng.uniform(*DAMPING_RANGE)), frictionloss=float(rng.uniform(*FRICTIONLOSS_RANGE)),
        friction=FRICTION, metadata={"source": COLLECTION, "kind": kind, "seed": seed},
    )


# --- kinds: rng -> (Layout at the back edge, then turned; upper limit [rad]) ------------------


def _lid(rng) -> tuple[Layout, float]:
    """A block (a laptop, a book, a tin) with a slab lid of its footprint or a little less."""
    size = rng.uniform([0.06, 0.06, 0.01], [0.35, 0.35, 0.12])
    lid = np.r_[size[:2] * rng.uniform(0.9, 1.0, 2), rng.uniform(0.003, min(0.04, size[2]))]
    layout = lid_layout(sh.standing_box(size), sh.standing_box(lid), -size[0] / 2)
    return layout.turned(int(rng.integers(4))), float(rng.uniform(1.5, np.pi))


def _hinged_box(rng) -> tuple[Layout, float]:
    """An open box with a lid: an inverted open box of its footprint on its rim."""
    size = rng.uniform([0.08, 0.08, 0.04], [0.35, 0.35, 0.2])
    wall = rng.uniform(0.003, 0.01)
    lid = sh.open_box((*size[:2], rng.uniform(2 * wall, 0.05)), wall, open_top=False)
    layout = lid_layout(sh.open_box(size, wall), lid, -size[0] / 2)
    return layout.turned(int(rng.integers(4))), float(rng.uniform(1.5, np.pi))


def _door(rng) -> tuple[Layout, float]:
    """A cabinet: a block with a door in front on a vertical hinge at its right or left edge."""
    body = rng.uniform([0.1, 0.12, 0.1], [0.3, 0.35, 0.3])
    door = (rng.uniform(0.005, 0.03), body[1] * rng.uniform(0.5, 1.0), body[2] * rng.uniform(0.6, 0.95))
    return door_layout(body, door, side=1.0 if rng.random() < 0.5 else -1.0), float(rng.uniform(1.5, 2.8))


def _lever(rng) -> tuple[Layout, float]:
    """A block with a round lever standing up at the front of its top, tilting forward."""
    body = rng.uniform([0.06, 0.06, 0.05], [0.2, 0.2, 0.25])
    radius, length = rng.uniform(0.006, 0.015), rng.uniform(0.06, 0.2)
    layout = lever_layout(body, radius, length, y=rng.uniform(-0.3, 0.3) * body[1])
    return layout.turned(int(rng.integers(4))), float(rng.uniform(0.8, 1.6))


_BUILDERS = {"lid": _lid, "hinged_box": _hinged_box, "door": _door, "lever": _lever}
