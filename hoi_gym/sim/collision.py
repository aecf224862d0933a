"""Every collision bit of the project's scenes, in one table.

MuJoCo lets geoms a and b collide iff (contype_a & conaffinity_b) or (contype_b & conaffinity_a).
Bit 0 is the world of rigid things (objects, table, floor, the robot), bits 1 and 2 the right
and left hand, bit 3 a table that must not touch the hands. A hand's geoms never collide with its
own other links; the two hands collide with each other and with everything on bit 0. Visual geoms
collide with nothing.

The handover (SPEC §3; HandoverSim's collision filters) adds two bits the robot alone answers to:
bit 4, the replayed human hand (it touches the robot only), and bit 5, the object while the human
holds it (the robot only: not the table, not the hand). Once released the object takes ``OBJECT``
(everything on bit 0, still not the replayed hand).
"""

from __future__ import annotations

import mujoco
import numpy as np

Bits = tuple[int, int]  # (contype, conaffinity)

WORLD = 1
RIGHT_HAND = 2
LEFT_HAND = 4
TABLE_ONLY = 8
REPLAYED = 16
HELD = 32

VISUAL: Bits = (0, 0)
OBJECT: Bits = (WORLD, WORLD)
TABLE: Bits = (WORLD, WORLD)
# the table when a label has no notion of support: it still carries the objects, not the hands
TABLE_WITHOUT_HANDS: Bits = (TABLE_ONLY, WORLD)
FLOOR: Bits = (WORLD, WORLD)
HAND: dict[str, Bits] = {"right": (RIGHT_HAND, WORLD | LEFT_HAND), "left": (LEFT_HAND, WORLD | RIGHT_HAND)}
ROBOT: Bits = (WORLD, WORLD | REPLAYED | HELD)  # the Panda's links
# the Panda's fingers: not with each other, with everything the links meet
ROBOT_FINGER: Bits = (WORLD, REPLAYED | HELD)
REPLAYED_HAND: Bits = (REPLAYED, 0)  # a human hand replayed kinematically (handover): touches the robot only
HELD_OBJECT: Bits = (HELD, 0)  # an object the replayed hand holds: touches the robot only
NONE: Bits = (0, 0)  # a model built for kinematics only (forward kinematics of the hand)


def set_bits(model: mujoco.MjModel, geom: int, bits: Bits) -> None:
    """Give geom ``geom`` of a compiled model the collision ``bits`` (contype, conaffinity)."""
    model.geom_contype[geom], model.geom_conaffinity[geom] = bits


def collides(geom_bits: Bits, other: Bits) -> bool:
    """Whether geoms with these bits collide (MuJoCo's rule, before pair and parent filtering)."""
    return bool((geom_bits[0] & other[1]) or (other[0] & geom_bits[1]))


def collision_geoms(model: mujoco.MjModel, bodies) -> np.ndarray:
    """(k,) ids of the collision geoms (contype or conaffinity set) of ``bodies`` (ids)."""
    return np.flatnonzero(np.isin(model.geom_bodyid, bodies) & ((model.geom_contype > 0) | (model.geom_conaffinity > 0)))
