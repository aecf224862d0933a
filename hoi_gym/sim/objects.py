"""Add an :class:`~hoi_gym.objects.ObjectAsset` to a MuJoCo ``MjSpec`` as a rigid body.

Contact parameters of object geoms (they carry ``priority=1``, so MuJoCo uses them, not the
other geom's, for every contact the object makes: with the hand, the table, other objects):
- condim 4: sliding plus torsional friction. Pinch grasps between two fingertips rely on
  torsional friction to stop the object spinning about the grip axis; rolling friction
  (condim 6) is not needed and costs more.
- friction (asset.friction, 0.005, 0.0001): torsional 0.005 m is about (2/3) * 0.8 * 1 cm, the
  torque-per-force of a 1 cm soft fingertip patch; rolling keeps MuJoCo's default (unused).
- solref (0.01, 1): time constant 10 ms = 4.5 sim steps of 2.22 ms (MuJoCo needs >= 2 steps),
  half the default 20 ms: a 1 cm drop onto the table penetrates about 1 mm instead of 2.5 mm.
- solimp (0.95, 0.99, 0.001): stiffer than the default (0.9, 0.95) at rest, same 1 mm width.
- margin 0.1 mm: with MuJoCo 3.11's native CCD, a convex mesh resting flat on a box with zero
  margin keeps dropping to 2 of its 4 contact points (measured: COM speed spikes of 4-11 mm/s
  for ever); any positive margin makes the multi-contact search stable (<= 0.15 mm/s). Objects
  rest 0.1 mm above what they stand on.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_gym.objects.asset import CollisionPrimitive, ObjectAsset
from hoi_gym.sim.collision import OBJECT, VISUAL, Bits

COLLISION_GROUP = 3
VISUAL_GROUP = 2
CONDIM = 4
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION = 0.0001
SOLREF = (0.01, 1.0)
SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
MARGIN = 1e-4
OBJECT_INERTIAS = ("real", "unit")

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
}


def add_object(
    spec: mujoco.MjSpec,
    asset: ObjectAsset,
    name: str,
    pos=(0.0, 0.0, 0.0),
    quat=(1.0, 0.0, 0.0, 0.0),
    free: bool = True,
    parent: mujoco.MjsBody | None = None,
    inertia: str = "real",
    bits: Bits = OBJECT,
) -> mujoco.MjsBody:
    """Add ``asset`` as body ``name`` at ``pos`` / ``quat`` (wxyz) of its object frame.

    free: a free joint named ``{name}_free`` (the body must then be a child of the world);
    otherwise the body is fixed to ``parent`` (default the world: static).
    Geoms: collision pieces ``{name}_col{i}`` in group 3 and the visual mesh ``{name}_visual`` in
    group 2 (no contacts, no mass); meshes ``{name}_part{i}`` / ``{name}_visual`` so that several
    objects can share one spec. Inertia: explicit (asset mass, com); ``inertia`` 'real' is the
    asset's full inertia tensor, 'unit' the D-Grasp reference's identity (1 kg m² about every axis:
    the object barely turns; for comparisons with the thesis). bits: the collision pieces'
    (contype, conaffinity) (:mod:`hoi_gym.sim.collision`; ``HELD_OBJECT`` for the handover's object).
    """
    if inertia not in OBJECT_INERTIAS:
        raise ValueError(f"object {name!r}: inertia must be one of {OBJECT_INERTIAS}, got {inertia!r}")
    if free and parent is not None:
        raise ValueError(f"object {name!r}: a free body must be a child of the world, not of {parent.name!r}")
    body = (parent or spec.worldbody).add_body(name=name, pos=list(pos), quat=list(quat))
    body.explicitinertial = True
    body.mass = asset.mass
    body.ipos = list(asset.com)
    i = asset.inertia if inertia == "real" else np.eye(3)
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    if free:
        body.add_freejoint(name=f"{name}_free")

    contact = dict(
        group=COLLISION_GROUP,
        contype=bits[0],
        conaffinity=bits[1],
        condim=CONDIM,
        priority=1,
        friction=[asset.friction, TORSIONAL_FRICTION, ROLLING_FRICTION],
        solref=list(SOLREF),
        solimp=list(SOLIMP),
        margin=MARGIN,
        density=0.0,
    )
    for k, piece in enumerate(asset.collision):
        if isinstance(piece, CollisionPrimitive):
            size = list(piece.size) + [0.0] * (3 - len(piece.size))
            body.add_geom(name=f"{name}_col{k}", type=_GEOM_TYPES[piece.kind], size=size,
                          pos=list(piece.pos), quat=list(piece.quat), **contact)
        else:
            spec.add_mesh(name=f"{name}_part{k}", uservert=np.ravel(piece.vertices).tolist())
            body.add_geom(name=f"{name}_col{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_part{k}",
                          **contact)

    mesh = asset.visual if asset.sim_visual is None else asset.sim_visual
    spec.add_mesh(name=f"{name}_visual", uservert=np.ravel(mesh.vertices).tolist(),
                  userface=np.ravel(mesh.faces).tolist())
    body.add_geom(name=f"{name}_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_visual",
                  group=VISUAL_GROUP, contype=VISUAL[0], conaffinity=VISUAL[1], density=0.0, mass=0.0, rgba=[0.7, 0.6, 0.5, 1])
    return body
