"""Adds a 51-DoF simulated human hand to a ``mujoco.MjSpec``.

Bodies (prefix ``rh_``/``lh_``): ``palm`` carries the 6 wrist joints (3 world-axis slides, then
hinges x, y, z = intrinsic XYZ Euler), so with the hand at the world origin qpos[:3] is the world
wrist position. Finger links follow the skeleton table. Collision primitives (group 3) come from the
collision table, visual geoms (group 2, no collision, no mass) form a smooth skin: a rounded palm hull
and bone capsules. 21 keypoint sites ``<p>kp_<name>`` and 51 position actuators ``<p>A_<joint>``.

Deviations from the reference (MuJoCo is not RaiSim), each also noted in CHANGELOG.md:
- joint damping 10 (wrist slides) / 1 (revolute), from the reference URDF: kp 50 / kd 0.1-0.2
  alone is under-damped in MuJoCo's explicit PD and blows up within 0.5 s (SPEC §0.1);
- gravity compensation on every hand body (RaiSim's PD carries a feed-forward term);
- finger-link inertia from the collision capsules at the link's table mass (the reference has 0);
- armature 2e-5 kg m² on the three wrist hinges: at wrist y = ±pi/2 the x and z hinge axes align and
  the joint-space inertia turns singular (MuJoCo flags QACC and the episode blows up); 2e-5 is
  1-5% of the hand's rotational inertia about the wrist axes (4e-4 to 1.5e-3);
- armature 3e-5 kg m² on every finger hinge, about a whole finger's inertia about its knuckle: the
  bare links' inertias go down to a few 1e-8 (a capsule about its own axis), and with them contact
  friction turns the phalanges instead of holding the object, so grasps slip out. Measured with
  Label+PD on 20 bundled references: success 0.05 without, 0.15 / 0.20 / 0.20 with 1e-5 / 3e-5 / 1e-4.
"""

from __future__ import annotations

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from hoi_gym.frames import quat_from_rpy, quat_of, rotation
from hoi_gym.hand.skeleton import (
    MIRROR, contact_link_names, finger_bodies, prefix, tip_offsets, wrist_joints,
)
from hoi_gym.hand.tables import collision_rows, link_masses

KP, KD_WRIST_POS, KD = 50.0, 0.1, 0.2  # SPEC §0.1 PD gains: kp, kd on wrist translation, kd elsewhere
SKIN_RGBA = (0.86, 0.70, 0.58, 1.0)
COLLISION_RGBA = (0.2, 0.5, 0.9, 0.5)
HAND_FRICTION = (0.8, 0.005, 0.0001)  # D-Grasp: hand-object friction 0.8
# Hand contacts are stiff: MuJoCo's soft contacts scale with the effective mass, and the 1.5-3 g
# distal links would otherwise sink centimetres under a few newtons. Priority 1 as the objects' geoms:
# a hand-object contact mixes both (solref about 7.5 ms) and takes the larger friction and condim.
HAND_SOLREF = (0.005, 1.0)  # time constant >= 2 dt at dt = 2.22 ms
HAND_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
LIMIT_SOLREF = (0.005, 1.0)  # joint limits as stiff as the contacts, so contacts cannot force joints past them
FINGER_ARMATURE = 3e-5  # [kg m²] on every finger hinge: grasps hold (module docstring)
WRIST_HINGE_ARMATURE = 2e-5  # [kg m²] keeps the Euler-hinge chain regular at y = ±pi/2 (module docstring)


def _mirror_pos(p: np.ndarray, side: str) -> np.ndarray:
    return MIRROR @ p if side == "left" else np.asarray(p, dtype=np.float64)


def _mirror_quat(q: np.ndarray, side: str) -> np.ndarray:
    """Reflect a rotation R -> M R M (a proper rotation) for the left hand."""
    if side == "right":
        return np.asarray(q, dtype=np.float64)
    return quat_of(Rotation.from_matrix(MIRROR @ rotation(q).as_matrix() @ MIRROR))


def _mirror_axis(axis: np.ndarray, hinge: str, side: str) -> np.ndarray:
    """x and y hinges of the left hand turn the other way (M R_x(t) M = R_x(-t)); z (flexion) keeps."""
    return -axis if side == "left" and hinge in "xy" else axis


def palm_visual_mesh(side: str = "right") -> trimesh.Trimesh:
    """Smooth palm skin (palm frame): convex hull of spheres at the wrist and the finger bases."""
    centres = [np.array([0.004, -0.002, 0.017]), np.array([0.004, -0.002, -0.024])]
    radii = [0.014, 0.014]
    for body in finger_bodies():
        if body.parent == "palm":
            centres.append(body.offset)
            radii.append(0.012 if body.link != "thproximal" else 0.013)
    spheres = [trimesh.creation.icosphere(subdivisions=2, radius=r).apply_translation(_mirror_pos(c, side))
               for c, r in zip(centres, radii)]
    return trimesh.util.concatenate(spheres).convex_hull


def add_hand(spec: mujoco.MjSpec, side: str = "right", kp: float = KP, kd_wrist_pos: float = KD_WRIST_POS,
             kd: float = KD, damping_wrist_pos: float = 10.0, damping: float = 1.0,
             parent: mujoco.MjsBody | None = None, *, collision: tuple[int, int]) -> mujoco.MjsBody:
    """Add a hand to ``spec`` (under ``parent``, default the world body); returns its palm body.

    kp: position gain of every actuator; kd_wrist_pos / kd: actuator velocity gains (wrist slides /
    other joints); damping_wrist_pos / damping: passive joint damping. ctrlrange = joint range.
    collision: (contype, conaffinity) of the collision geoms, from the scene's bit table
    (:mod:`hoi_gym.sim.collision`; ``HAND[side]`` in a scene, ``NONE`` for kinematics only).
    """
    p = prefix(side)
    if spec.compiler.degree:
        raise ValueError("add_hand: set spec.compiler.degree = False (joint ranges are in radians)")
    if spec.body(p + "palm") is not None:
        raise ValueError(f"add_hand: the spec already has a {side} hand ({p}palm)")
    parent = parent if parent is not None else spec.worldbody
    masses = link_masses()
    geoms = {link: [r for r in collision_rows() if r.link == link] for link in contact_link_names()}

    def add_collision(body: mujoco.MjsBody, link: str) -> None:
        volumes = [_primitive_volume(r.kind, r.size) for r in geoms[link]]
        for i, (row, vol) in enumerate(zip(geoms[link], volumes)):
            body.add_geom(
                name=f"{p}{link}_col{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX if row.kind == "box" else mujoco.mjtGeom.mjGEOM_CAPSULE,
                size=list(row.size) + [0.0] * (3 - len(row.size)),
                pos=_mirror_pos(row.pos, side), quat=_mirror_quat(quat_from_rpy(row.rpy), side),
                mass=masses[link] * vol / sum(volumes), group=3, rgba=COLLISION_RGBA,
                contype=collision[0], conaffinity=collision[1],
                condim=4, friction=HAND_FRICTION, priority=1, solref=HAND_SOLREF, solimp=HAND_SOLIMP,
            )

    def add_visual(body: mujoco.MjsBody, name: str, **geom) -> None:
        body.add_geom(name=f"{p}{name}_vis", group=2, contype=0, conaffinity=0, density=0.0,
                      rgba=SKIN_RGBA, **geom)

    palm = parent.add_body(name=p + "palm", gravcomp=1.0)
    for name, kind, axis, (lo, hi) in wrist_joints():
        palm.add_joint(
            name=p + name, axis=axis, range=[lo, hi], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            type=mujoco.mjtJoint.mjJNT_SLIDE if kind == "slide" else mujoco.mjtJoint.mjJNT_HINGE,
            damping=damping_wrist_pos if kind == "slide" else damping,
            armature=0.0 if kind == "slide" else WRIST_HINGE_ARMATURE,
        )
    add_collision(palm, "palm")
    mesh = palm_visual_mesh(side)
    spec.add_mesh(name=p + "palm_skin", uservert=mesh.vertices.ravel(), userface=mesh.faces.ravel())
    add_visual(palm, "palm", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=p + "palm_skin")
    palm.add_site(name=p + "kp_wrist", size=[0.004, 0, 0], group=4)

    bodies = {"palm": palm}
    children = {b.parent: b for b in finger_bodies() if b.parent != "palm"}
    for fb in finger_bodies():
        body = bodies[fb.parent].add_body(name=p + fb.link, pos=_mirror_pos(fb.offset, side), gravcomp=1.0)
        bodies[fb.link] = body
        for name, axis, (lo, hi), hinge in zip(fb.joints, fb.axes, fb.limits, "xyz"):
            body.add_joint(name=p + name, type=mujoco.mjtJoint.mjJNT_HINGE, range=[lo, hi],
                           axis=_mirror_axis(axis, hinge, side), damping=damping, armature=FINGER_ARMATURE,
                           limited=mujoco.mjtLimited.mjLIMITED_TRUE, solref_limit=LIMIT_SOLREF)
        add_collision(body, fb.link)
        child = children.get(fb.link)
        end = child.offset if child is not None else tip_offsets()[fb.keypoint[:2]]
        radius = max(r.size[0] for r in geoms[fb.link])
        add_visual(body, fb.link, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[radius, 0, 0],
                   fromto=np.concatenate([np.zeros(3), _mirror_pos(end, side)]))
        body.add_site(name=p + "kp_" + fb.keypoint, size=[0.004, 0, 0], group=4)
        if child is None:
            body.add_site(name=p + "kp_" + fb.keypoint[:2] + "tip", pos=_mirror_pos(end, side),
                          size=[0.004, 0, 0], group=4)

    names = [j[0] for j in wrist_joints()] + [n for b in finger_bodies() for n in b.joints]
    for i, name in enumerate(names):
        joint = spec.joint(p + name)
        act = spec.add_actuator(name=f"{p}A_{name}", target=p + name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=kd_wrist_pos if i < 3 else kd)
        act.ctrlrange = joint.range
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return palm


def _primitive_volume(kind: str, size: tuple[float, ...]) -> float:
    if kind == "box":
        return 8.0 * size[0] * size[1] * size[2]
    r, h = size
    return np.pi * r * r * 2.0 * h + 4.0 / 3.0 * np.pi * r ** 3
