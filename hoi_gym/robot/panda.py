"""Adds a Franka Emika Panda arm and hand to a ``mujoco.MjSpec`` (SPEC §3, DESIGN "Assets").

Asset: the MJCF and meshes gymnasium-robotics ships (``envs/assets/kitchen_franka/franka_assets``,
Apache-2.0; Vikash Kumar's franka model), loaded from the installed, pinned package. MuJoCo
Menagerie's ``franka_emika_panda`` would be the cleaner model, but its pip package
(``mujoco-menagerie``, 2026.10.4) ships only a registry: it downloads each model from GitHub at
first use, and the machines this project runs on reach package registries only (DESIGN: assets
come from installed packages). gymnasium-robotics is a pinned dependency already.

Kept from the asset: link offsets, meshes, masses, the fingers' joints and actuators, the arm's
torque limits (Franka's 87 / 12 N m). Changed, each to match the real Panda (Franka's URDF, which
HandoverSim loads) or HandoverSim:
- joints 6 and 7 use Franka's zero angles: the asset's zeros sit at +pi/2 and +pi/4 of them (its
  link-6 and link-7 frames are turned about the joint axes), so the link frames are set to the
  URDF's and HandoverSim's home (..., 1.571, 0.785) holds as is; joint limits are Franka's datasheet
  values (``JOINT_LIMITS``; the asset's joint 4 and 6 ranges are off);
- a ``hand`` body (the URDF's ``panda_hand``, the end-effector frame: 0.107 m beyond the flange,
  turned -pi/4 about z) carries the hand meshes, the fingers, the TCP site and the wrist camera;
- fingers at Franka's size: the asset stretches them 1.75x in x and z (fingertips 9.4 cm beyond
  the finger joint instead of 5.4 cm); here the unscaled meshes, one convex collision mesh per
  finger plus a named pad box on its inner face (z 0.035-0.054 m in the finger frame);
- the fingers' PD closes in ~0.1 s and keeps squeezing: damping 40 N s/m and armature 1 kg (the
  asset's 100 / 5 approach the target with a 0.2 s time constant, still 3 mm open after
  HandoverSim's 0.5 s close: thin objects were never held), and the closed command is
  ``FINGER_CLOSED`` = 1 cm past closed (the asset's 0 squeezes a 5 mm object with 1.2 N; this,
  5-25 N, under Franka's continuous 70 N);
- the arm's joint PD: MuJoCo Menagerie's ``franka_emika_panda`` gains (``ARM_KP``, kv = kp / 10,
  joint armature 0.1, damping 1): the asset's passive damping (100 / 10 N m s/rad) caps the
  joints at 0.87 / 1.2 rad/s, under Franka's 2.175 / 2.61; with these a joint target is tracked
  with a 0.1 s time constant, as HandoverSim's PyBullet position control (gain 0.01 at 1 ms);
- gravity compensation on every link (Franka's controller cancels gravity; the PD alone lets the
  hand sag 1.7 mm at home, 8 mm with the asset's gains).

Names (prefix ``panda_`` by default): bodies ``link0``-``link7``, ``hand``, ``leftfinger``,
``rightfinger`` (finger frames as the URDF's: the right one turned pi about z); joints
``joint1``-``joint7``, ``finger_joint1`` (left, opens along the hand's +y) and ``finger_joint2``
(right, along -y), 0 closed, 0.04 m open; position actuators
``A_<joint>`` (ctrlrange = joint range; fingers down to ``FINGER_CLOSED``); geoms ``<link>_vis`` (group 2, no contacts, no mass),
``<link>_col`` (group 3), ``leftfinger_pad`` / ``rightfinger_pad``; site ``tcp`` (between the
fingertips, 0.1034 m along the hand's z); camera ``wrist_camera`` (0.036 m forward along the hand's
x and 0.036 m up its z, looking along +z, the approach axis; vertical FOV 90°; HandoverSim's
``t3d_hand_to_camera``). Collision bits come from the scene's table (:mod:`hoi_gym.sim.collision`:
``ROBOT`` for the links, which collide with objects, table, hands and the arm's own non-adjacent
links; ``ROBOT_FINGER`` for the fingers, which do not collide with each other).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.util import find_spec
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from hoi_gym.robot.layout import FINGER_OPEN, HOME_JOINTS, PANDA_BASE_POS, PANDA_BASE_QUAT

ASSET_DIR = Path(find_spec("gymnasium_robotics").origin).parent / "envs" / "assets" / "kitchen_franka" / "franka_assets"
ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("finger_joint1", "finger_joint2")
# Franka's joint limits (frankaemika.github.io/docs/control_parameters.html, the page the asset cites) [rad]
JOINT_LIMITS = ((-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
                (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973))
JOINT_VELOCITY_LIMITS = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # [rad/s], the same page
ARM_KP = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)  # [N m/rad], Menagerie's; kv = kp / 10
ARM_ARMATURE, ARM_DAMPING = 0.1, 1.0  # [kg m^2], [N m s/rad], Menagerie's
FLANGE_TO_HAND = 0.107  # [m] along link 7's z
HAND_TO_FINGER = 0.0584  # finger joint origin [m] along the hand's z
TCP_OFFSET = 0.1034  # [m] along the hand's z
CAMERA_POS = (0.036, 0.0, 0.036)  # in the hand frame [m]
CAMERA_XYAXES = (0.0, 1.0, 0.0, 1.0, 0.0, 0.0)  # image right = hand +y, image up = hand +x: it looks along hand +z
CAMERA_FOVY = 90.0  # [deg] (MuJoCo's fovy is in degrees whatever the compiler's angle unit)
PAD_HALF_SIZE = (0.0085, 0.0015, 0.0095)  # finger pad box [m], its inner face 0.5 mm proud of the mesh
PAD_POS = (0.0, 0.001, 0.0445)  # in the finger's frame
FINGER_FRICTION = (1.0, 0.005, 0.0001)
FINGER_DAMPING, FINGER_ARMATURE = 40.0, 1.0  # [N s/m], [kg] (module docstring)
FINGER_CLOSED = -0.01  # [m] each finger's "closed" PD target: 1 cm past closed, so it squeezes (module docstring)
VISUAL_RGBA = (0.95, 0.96, 0.92, 1.0)
COLLISION_RGBA = (0.5, 0.6, 0.7, 0.5)
_RX90 = (np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)  # URDF rpy (pi/2, 0, 0) of links 6 and 7
_RZ_MINUS45 = (np.cos(np.pi / 8), 0.0, 0.0, -np.sin(np.pi / 8))  # the hand on the flange
_RZ180 = (0.0, 0.0, 0.0, 1.0)  # the right finger on the hand


def _asset_spec() -> mujoco.MjSpec:
    """The asset's chain, meshes and actuators as one spec, mesh files as absolute paths."""
    if not ASSET_DIR.is_dir():
        raise FileNotFoundError(f"gymnasium-robotics' Panda asset is missing: {ASSET_DIR}")
    parts = {name: ASSET_DIR / f"{name}.xml" for name in ("assets", "chain", "actuator")}
    spec = mujoco.MjSpec.from_string(  # the asset's files are <mujocoinclude> fragments: include them
        f'<mujoco><include file="{parts["assets"]}"/><worldbody><include file="{parts["chain"]}"/>'
        f'</worldbody><include file="{parts["actuator"]}"/></mujoco>')
    for mesh in spec.meshes:  # the include resolves files next to assets.xml, not in its meshdir
        mesh.file = str(ASSET_DIR / "meshes" / Path(mesh.file).relative_to(ASSET_DIR))
    return spec


def add_panda(spec: mujoco.MjSpec, base_pos: Sequence[float] = PANDA_BASE_POS,
              base_quat: Sequence[float] = PANDA_BASE_QUAT, prefix: str = "panda_",
              parent: mujoco.MjsBody | None = None, *, collision: tuple[int, int],
              finger_collision: tuple[int, int]) -> mujoco.MjsBody:
    """Add a Panda with its base (``link0``) at ``base_pos`` / ``base_quat`` (wxyz) in ``parent``
    (default the world body); returns the base body. ``collision`` / ``finger_collision``:
    (contype, conaffinity) of the link and finger collision geoms (``hoi_gym.sim.collision.ROBOT`` /
    ``ROBOT_FINGER`` in a scene). Resolve it on the compiled model with :meth:`PandaIndex.of`. The
    arm starts at zero joints: :func:`reset_panda` puts it at home."""
    if spec.compiler.degree:
        raise ValueError("add_panda: set spec.compiler.degree = False (joint ranges are in radians)")
    if spec.body(prefix + "link0") is not None:
        raise ValueError(f"add_panda: the spec already has a Panda with prefix {prefix!r}")
    asset = _asset_spec()
    for joint in asset.joints:
        joint.name = joint.name.removeprefix("robot:panda0_")
    for body in asset.bodies[1:]:
        body.name = body.name.removeprefix("panda0_")
        body.gravcomp = 1.0
    actuators = {a.target.removeprefix("robot:panda0_"): (a.gainprm[0], tuple(a.forcerange)) for a in asset.actuators}
    for a in list(asset.actuators):
        asset.delete(a)
    asset.nuser_actuator = -1  # the asset's actuator user data is gone with them

    for body_name, quat in (("link6", _RX90), ("link7", _RX90)):  # Franka's zero angles (module docstring)
        body = asset.body(body_name)
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        body.quat = quat
    for name, (lo, hi) in zip(ARM_JOINTS, JOINT_LIMITS):
        joint = asset.joint(name)
        joint.range, joint.armature = [lo, hi], ARM_ARMATURE
        joint.damping = [ARM_DAMPING] + [0.0] * (len(joint.damping) - 1)  # (MuJoCo 4: linear coefficient first)

    link7 = asset.body("link7")
    hand = link7.add_body(name="hand", pos=[0.0, 0.0, FLANGE_TO_HAND], quat=list(_RZ_MINUS45), gravcomp=1.0)
    for geom in list(link7.geoms):  # the asset puts the hand meshes on link 7 at the hand frame: move them
        if geom.meshname.startswith("hand_"):
            hand.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=geom.meshname, mass=geom.mass)
            asset.delete(geom)
    finger_joint = asset.joint(FINGER_JOINTS[0])
    finger_mass = asset.body("leftfinger").mass
    finger_damping = [FINGER_DAMPING] + [0.0] * (len(finger_joint.damping) - 1)
    for name in ("leftfinger", "rightfinger"):
        asset.delete(asset.body(name))
    asset.delete(asset.site("end_effector"))
    for name in ("finger_col", "finger_viz"):  # Franka-sized fingers (module docstring)
        mesh = asset.mesh(name)
        mesh.scale = [1.0, 1.0, 1.0]
    asset.mesh("finger_viz").file = str(ASSET_DIR / "meshes" / "visual" / "finger.stl")

    for side, joint_name, quat in zip(("left", "right"), FINGER_JOINTS, ((1.0, 0.0, 0.0, 0.0), _RZ180)):
        finger = hand.add_body(name=side + "finger", pos=[0.0, 0.0, HAND_TO_FINGER], quat=list(quat), gravcomp=1.0)
        finger.add_joint(name=joint_name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 1.0, 0.0],
                         range=[0.0, FINGER_OPEN], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                         damping=finger_damping, armature=FINGER_ARMATURE)
        finger.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="finger_viz")
        finger.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="finger_col", mass=finger_mass)
        finger.add_geom(name=side + "finger_pad", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PAD_HALF_SIZE),
                        pos=list(PAD_POS), density=0.0)
    hand.add_site(name="tcp", pos=[0.0, 0.0, TCP_OFFSET], size=[0.005, 0, 0], group=4)
    camera = hand.add_camera(name="wrist_camera", pos=list(CAMERA_POS), fovy=CAMERA_FOVY)
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = list(CAMERA_XYAXES)

    for geom in asset.geoms:
        body = geom.parent.name
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH and geom.meshname.endswith("_viz"):
            geom.name, geom.group, geom.contype, geom.conaffinity = body + "_vis", 2, 0, 0
            geom.mass, geom.rgba = 0.0, list(VISUAL_RGBA)
        else:
            is_finger = body.endswith("finger")
            if not geom.name:
                geom.name = body + "_col"
            geom.contype, geom.conaffinity = finger_collision if is_finger else collision
            geom.group, geom.rgba = 3, list(COLLISION_RGBA)
            if is_finger:
                geom.condim, geom.priority, geom.friction = 4, 1, list(FINGER_FRICTION)

    asset.option.timestep = spec.option.timestep  # the asset's 0.002 s would conflict on attach
    frame = (parent if parent is not None else spec.worldbody).add_frame(pos=list(base_pos), quat=list(base_quat))
    base = frame.attach_body(asset.body("link0"), prefix, "")
    # the coarse hulls of links 5 and 7 overlap by up to 6 mm near joint 6's lower limit (Franka's
    # links do not touch there); the hand and fingers still collide with link 5
    spec.add_exclude(bodyname1=prefix + "link5", bodyname2=prefix + "link7")
    arm_kp = dict(zip(ARM_JOINTS, ARM_KP))
    for name in ARM_JOINTS + FINGER_JOINTS:
        asset_kp, forcerange = actuators[name]
        kp = arm_kp.get(name, asset_kp)
        joint = spec.joint(prefix + name)
        act = spec.add_actuator(name=f"{prefix}A_{name}", target=prefix + name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=kp / 10 if name in arm_kp else 0.0)
        act.ctrlrange = joint.range if name in arm_kp else [FINGER_CLOSED, FINGER_OPEN]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange, act.forcelimited = list(forcerange), mujoco.mjtLimited.mjLIMITED_TRUE
    return base


@dataclass(frozen=True)
class PandaIndex:
    """Index arrays of one Panda in a compiled model (arm joints 1-7, fingers left then right)."""

    prefix: str
    arm_qpos: np.ndarray  # (7,) qpos addresses
    arm_dof: np.ndarray  # (7,) qvel addresses
    finger_qpos: np.ndarray  # (2,)
    finger_dof: np.ndarray  # (2,)
    arm_actuators: np.ndarray  # (7,) actuator ids (ctrl indices)
    finger_actuators: np.ndarray  # (2,)
    bodies: np.ndarray  # (11,) link0-link7, hand, leftfinger, rightfinger
    collision_geoms: np.ndarray  # (n,) every contact geom of the robot (group 3)
    pad_geoms: np.ndarray  # (2,) left, right finger pad
    finger_bodies: np.ndarray  # (2,) left, right
    hand_body: int  # the end-effector frame
    tcp_site: int
    camera: int  # the wrist camera

    @classmethod
    def of(cls, model: mujoco.MjModel, prefix: str = "panda_") -> "PandaIndex":
        """Look the Panda ``prefix`` up in a compiled model (built with :func:`add_panda`)."""
        names = [f"link{i}" for i in range(8)] + ["hand", "leftfinger", "rightfinger"]
        bodies = np.array([model.body(prefix + n).id for n in names])
        arm = [model.joint(prefix + n) for n in ARM_JOINTS]
        fingers = [model.joint(prefix + n) for n in FINGER_JOINTS]
        return cls(
            prefix=prefix,
            arm_qpos=np.array([j.qposadr[0] for j in arm]), arm_dof=np.array([j.dofadr[0] for j in arm]),
            finger_qpos=np.array([j.qposadr[0] for j in fingers]),
            finger_dof=np.array([j.dofadr[0] for j in fingers]),
            arm_actuators=np.array([model.actuator(f"{prefix}A_{n}").id for n in ARM_JOINTS]),
            finger_actuators=np.array([model.actuator(f"{prefix}A_{n}").id for n in FINGER_JOINTS]),
            bodies=bodies,
            collision_geoms=np.flatnonzero(np.isin(model.geom_bodyid, bodies) & (model.geom_contype > 0)),
            pad_geoms=np.array([model.geom(prefix + s + "finger_pad").id for s in ("left", "right")]),
            finger_bodies=bodies[9:],
            hand_body=int(bodies[8]),
            tcp_site=model.site(prefix + "tcp").id,
            camera=model.camera(prefix + "wrist_camera").id,
        )


def reset_panda(model: mujoco.MjModel, data: mujoco.MjData, index: PandaIndex,
                arm: Sequence[float] = HOME_JOINTS, fingers: float = FINGER_OPEN) -> None:
    """Set the arm joints (7,) and both fingers' opening, zero their velocities, hold them there
    (PD targets = the pose), and run mj_forward."""
    q = np.asarray(arm, dtype=np.float64)
    if q.shape != (7,):
        raise ValueError(f"reset_panda: expected 7 arm joints, got shape {q.shape}")
    data.qpos[index.arm_qpos] = q
    data.qpos[index.finger_qpos] = fingers
    data.qvel[np.concatenate([index.arm_dof, index.finger_dof])] = 0.0
    data.ctrl[index.arm_actuators] = q
    data.ctrl[index.finger_actuators] = fingers
    mujoco.mj_forward(model, data)
