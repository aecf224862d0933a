"""Scene parts: each adds itself to an ``MjSpec`` and, once the spec is compiled, looks itself up
in the model as an index object (ids, qpos / dof addresses, actuators, sites).

A part is any object with ``name``, ``add(spec)`` and ``index(model)``; :func:`hoi_gym.sim.scene.build_scene`
composes them in the order given (the order fixes the model's body and geom order, hence contact
order). Collision bits come from :mod:`hoi_gym.sim.collision`. World frame: z up, floor at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, Sequence

import mujoco
import numpy as np

from hoi_gym.frames import quat_from_matrix
from hoi_gym.hand import HAND_DOF, add_hand, contact_link_names, joint_names, keypoint_names, open_pose, prefix
from hoi_gym.objects.articulated import ArticulatedAsset
from hoi_gym.objects.asset import ObjectAsset
from hoi_gym.robot import PandaIndex, add_panda
from hoi_gym.robot.layout import PANDA_BASE_POS, PANDA_BASE_QUAT
from hoi_gym.sim import collision
from hoi_gym.sim.control import lagging_gains
from hoi_gym.sim.objects import COLLISION_GROUP, SOLIMP, SOLREF, add_object

TABLE_HEIGHT = 0.5  # D-Grasp's table top [m]
TABLE_HALF_SIZE = (0.4, 0.4, 0.025)  # D-Grasp's table [m]
TABLE_RGBA = (0.62, 0.48, 0.34, 1.0)
HOME_X = {"right": 0.15, "left": -0.15}  # home wrist x of each hand [m]
HOME_HEIGHT = 0.25  # home wrist height above the table (or the floor) [m]


class Part(Protocol):
    """What :func:`~hoi_gym.sim.scene.build_scene` needs of a part."""

    name: str

    def add(self, spec: mujoco.MjSpec) -> None: ...

    def index(self, model: mujoco.MjModel): ...


@dataclass(frozen=True)
class Floor:
    """A plane at z = 0."""

    size: float = 2.0
    name: str = "floor"

    def add(self, spec: mujoco.MjSpec) -> None:
        spec.worldbody.add_geom(name=self.name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[self.size, self.size, 0.05],
                                rgba=[0.8, 0.8, 0.8, 1], contype=collision.FLOOR[0], conaffinity=collision.FLOOR[1])

    def index(self, model: mujoco.MjModel) -> int:
        return model.geom(self.name).id


@dataclass(frozen=True)
class Light:
    """A directional light, not casting shadows."""

    pos: tuple[float, float, float] = (0.0, 0.0, 2.5)
    dir: tuple[float, float, float] = (0.0, 0.0, -1.0)
    name: str = "top"

    def add(self, spec: mujoco.MjSpec) -> None:
        spec.worldbody.add_light(name=self.name, pos=list(self.pos), dir=list(self.dir), castshadow=False)

    def index(self, model: mujoco.MjModel) -> int:
        return model.light(self.name).id


@dataclass(frozen=True)
class TableIndex:
    """A table in a compiled model: its mocap body, collision geom, mocap slot and top height [m]."""

    body: int
    geom: int
    mocap: int
    top_z: float


@dataclass(frozen=True)
class Table:
    """A mocap box table (an env can move it away) with its top at z = ``height``, centred at ``xy``;
    collision box in group 3, visual in group 2."""

    height: float = TABLE_HEIGHT
    half_size: tuple[float, float, float] = TABLE_HALF_SIZE
    xy: tuple[float, float] = (0.0, 0.0)
    name: str = "table"

    def add(self, spec: mujoco.MjSpec) -> None:
        hx, hy, hz = self.half_size
        body = spec.worldbody.add_body(name=self.name, mocap=True, pos=[self.xy[0], self.xy[1], self.height - hz])
        body.add_geom(name=f"{self.name}_col", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz], group=3,
                      friction=[0.5, 0.005, 0.0001], condim=3, contype=collision.TABLE[0],
                      conaffinity=collision.TABLE[1])
        body.add_geom(name=f"{self.name}_vis", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz], group=2,
                      contype=collision.VISUAL[0], conaffinity=collision.VISUAL[1], rgba=TABLE_RGBA)

    def index(self, model: mujoco.MjModel) -> TableIndex:
        body = model.body(self.name)
        return TableIndex(body=body.id, geom=model.geom(f"{self.name}_col").id, mocap=int(body.mocapid[0]),
                          top_z=float(self.height))


@dataclass(frozen=True)
class HandIndex:
    """Index arrays of one hand in a compiled model (all in SPEC order)."""

    side: str
    qpos: np.ndarray  # (51,) qpos addresses
    dof: np.ndarray  # (51,) qvel addresses
    actuators: np.ndarray  # (51,) actuator ids (ctrl indices)
    keypoint_sites: np.ndarray  # (21,) site ids
    link_bodies: np.ndarray  # (16,) contact-link body ids
    palm_body: int

    @classmethod
    def of(cls, model: mujoco.MjModel, side: str) -> "HandIndex":
        """Look the hand ``side`` up in a compiled model (built with :func:`hoi_gym.hand.add_hand`)."""
        p = prefix(side)
        joints = [model.joint(n) for n in joint_names(side)]
        return cls(
            side=side,
            qpos=np.array([j.qposadr[0] for j in joints]),
            dof=np.array([j.dofadr[0] for j in joints]),
            actuators=np.array([model.actuator(p + "A_" + n[len(p):]).id for n in joint_names(side)]),
            keypoint_sites=np.array([model.site(p + "kp_" + k).id for k in keypoint_names()]),
            link_bodies=np.array([model.body(p + link).id for link in contact_link_names()]),
            palm_body=model.body(p + "palm").id,
        )


@dataclass(frozen=True)
class Hand:
    """A 51-DoF hand (:func:`hoi_gym.hand.add_hand`, prefix ``rh_`` / ``lh_``); ``options``: its
    keyword arguments (gains, damping); ``bits``: its collision bits (default ``collision.HAND[side]``;
    ``collision.REPLAYED_HAND`` for the handover's human)."""

    side: str = "right"
    options: dict = field(default_factory=dict)
    bits: collision.Bits | None = None

    @property
    def name(self) -> str:
        return f"{self.side}_hand"

    def add(self, spec: mujoco.MjSpec) -> None:
        add_hand(spec, self.side, collision=self.bits or collision.HAND[self.side], **self.options)

    def index(self, model: mujoco.MjModel) -> HandIndex:
        return HandIndex.of(model, self.side)

    def home(self, base_z: float) -> np.ndarray:
        """(51,) home joint vector: the open hand ``HOME_HEIGHT`` above ``base_z``, clear of objects."""
        q = np.zeros(HAND_DOF)
        q[:3] = (HOME_X[self.side], 0.0, base_z + HOME_HEIGHT)
        q[6:] = open_pose()
        return q


@dataclass(frozen=True)
class ObjectIndex:
    """A rigid object in a compiled model: body id, free joint's qpos address (None if fixed)."""

    body: int
    free_qpos: int | None


@dataclass(frozen=True)
class RigidObject:
    """An :class:`~hoi_gym.objects.ObjectAsset` at ``pos`` / ``quat`` (wxyz) of its object frame,
    named ``asset.name``; ``free``: a free joint, else welded to the world; ``inertia``: 'real' or
    'unit', ``bits``: the collision bits (see :func:`hoi_gym.sim.objects.add_object`)."""

    asset: ObjectAsset
    pos: Sequence[float] = (0.0, 0.0, 0.0)
    quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0)
    free: bool = True
    inertia: str = "real"
    bits: collision.Bits = collision.OBJECT

    @property
    def name(self) -> str:
        return self.asset.name

    def add(self, spec: mujoco.MjSpec) -> None:
        add_object(spec, self.asset, self.asset.name, pos=self.pos, quat=self.quat, free=self.free,
                   inertia=self.inertia, bits=self.bits)

    def index(self, model: mujoco.MjModel) -> ObjectIndex:
        body = model.body(self.asset.name).id
        free = int(model.jnt_qposadr[model.body_jntadr[body]]) if self.free else None
        return ObjectIndex(body=body, free_qpos=free)


@dataclass(frozen=True)
class ArticulatedIndex:
    """An articulated object in a compiled model: the base and top body ids, the hinge's joint id
    and its qpos / dof addresses, the base's free joint qpos / dof addresses (None with a fixed
    base), and each part's collision geom ids."""

    base: int
    top: int
    hinge: int
    hinge_qpos: int
    hinge_dof: int
    free_qpos: int | None
    free_dof: int | None
    base_geoms: np.ndarray
    top_geoms: np.ndarray


@dataclass(frozen=True)
class ArticulatedObject:
    """An :class:`~hoi_gym.objects.ArticulatedAsset` with its base (object) frame at ``pos`` /
    ``quat`` (wxyz): bodies ``<name>_base`` and ``<name>_top`` (a child of the base), each added as
    a rigid object (:func:`hoi_gym.sim.objects.add_object`, collision ``bits``), and the hinge joint
    ``<name>_hinge`` (limits, damping, frictionloss of the asset). ``fixed_base``: the base is
    welded to the world, else it has the free joint ``<name>_base_free``. The model starts at the
    asset's rest angle (the hinge's reference angle, so qpos0 holds it and angles keep the asset's
    meaning). The two parts never collide with each other."""

    asset: ArticulatedAsset
    pos: Sequence[float] = (0.0, 0.0, 0.0)
    quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0)
    fixed_base: bool = False
    bits: collision.Bits = collision.OBJECT

    @property
    def name(self) -> str:
        return self.asset.name

    def add(self, spec: mujoco.MjSpec) -> None:
        a, base, top = self.asset, f"{self.name}_base", f"{self.name}_top"
        base_body = add_object(spec, a.base, base, pos=self.pos, quat=self.quat, free=not self.fixed_base,
                               bits=self.bits)
        rest = a.top_transform(a.rest_angle)  # the top body's frame at the rest angle, in the base frame
        top_body = add_object(spec, a.top, top, pos=rest[:3, 3], quat=quat_from_matrix(rest[:3, :3]), free=False,
                              parent=base_body, bits=self.bits)
        # the hinge line is the same in the top's frame: the rest transform turns about it
        top_body.add_joint(name=f"{self.name}_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=a.axis.tolist(),
                           pos=a.anchor.tolist(), range=list(a.limits), limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                           damping=a.damping, frictionloss=a.frictionloss, ref=a.rest_angle,
                           solref_limit=list(SOLREF), solimp_limit=list(SOLIMP))  # as stiff as the contacts
        spec.add_exclude(bodyname1=base, bodyname2=top)  # a fixed base is welded: MuJoCo's parent filter skips it

    def index(self, model: mujoco.MjModel) -> ArticulatedIndex:
        base, top = model.body(f"{self.name}_base").id, model.body(f"{self.name}_top").id
        hinge = model.joint(f"{self.name}_hinge")
        free = None if self.fixed_base else model.joint(f"{self.name}_base_free")
        free_qpos, free_dof = (None, None) if free is None else (int(free.qposadr[0]), int(free.dofadr[0]))
        return ArticulatedIndex(
            base=base, top=top, hinge=hinge.id, hinge_qpos=int(hinge.qposadr[0]), hinge_dof=int(hinge.dofadr[0]),
            free_qpos=free_qpos, free_dof=free_dof,
            base_geoms=_collision_geoms(model, base), top_geoms=_collision_geoms(model, top),
        )


def _collision_geoms(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Ids of the geoms of ``body`` in the objects' collision group."""
    return np.flatnonzero((model.geom_bodyid == body) & (model.geom_group == COLLISION_GROUP))


@dataclass(frozen=True)
class TrackerIndex:
    """A pose tracker in a compiled model: its target's mocap slot and its 6 actuators
    (translation x, y, z, then rotation x, y, z, along the target frame's axes)."""

    mocap: int
    actuators: np.ndarray


@dataclass(frozen=True)
class PoseTracker:
    """Pulls the rigid object ``asset`` (a :class:`RigidObject` added before it) towards a target
    pose with a force-capped PD (HandoverSim's object, SPEC §3): six position actuators on a site
    transmission with a reference site (MuJoCo's Cartesian control), from a site at the object's
    centre of mass to the same point of a mocap body ``<object>_target``, whose pose (the object
    frame's) an env sets every step. Each actuator holds one axis of the target frame (HandoverSim's
    motors: the world axes and three Euler joints), translation capped at ``max_force`` [N],
    rotation at ``max_torque`` [N m]; gains per axis from the object's
    mass and moments of inertia (:func:`hoi_gym.sim.control.lagging_gains`): critically damped,
    ``lag`` seconds behind a target at constant speed, gravity's sag g lag² / 4 (0.06 mm at 5 ms).
    Zero the gains (``set_pd_gains``) to let go."""

    asset: ObjectAsset
    lag: float = 0.005
    max_force: float = 50.0
    max_torque: float = 5.0

    @property
    def name(self) -> str:
        return f"{self.asset.name}_target"

    def add(self, spec: mujoco.MjSpec) -> None:
        com = [float(c) for c in self.asset.com]
        spec.body(self.asset.name).add_site(name=f"{self.asset.name}_com", pos=com, group=5)
        target = spec.worldbody.add_body(name=self.name, mocap=True)
        target.add_site(name=self.name, pos=com, group=5)
        inertia = np.concatenate([np.full(3, self.asset.mass), np.diag(self.asset.inertia)])
        for axis, (kp, kd) in enumerate(zip(*lagging_gains(inertia, self.lag))):
            cap = self.max_force if axis < 3 else self.max_torque
            act = spec.add_actuator(name=f"{self.name}_{'xyz'[axis % 3]}{'' if axis < 3 else 'rot'}",
                                    target=f"{self.asset.name}_com", refsite=self.name,
                                    trntype=mujoco.mjtTrn.mjTRN_SITE, gear=np.eye(6)[axis].tolist())
            act.set_to_position(kp=float(kp), kv=float(kd))
            act.forcerange, act.forcelimited = [-cap, cap], mujoco.mjtLimited.mjLIMITED_TRUE

    def index(self, model: mujoco.MjModel) -> TrackerIndex:
        names = [f"{self.name}_{a}" for a in ("x", "y", "z", "xrot", "yrot", "zrot")]
        return TrackerIndex(mocap=int(model.body(self.name).mocapid[0]),
                            actuators=np.array([model.actuator(n).id for n in names]))


@dataclass(frozen=True)
class Panda:
    """A Franka Panda (:func:`hoi_gym.robot.add_panda`) with its base at ``base_pos`` / ``base_quat``
    (default: HandoverSim's), names prefixed ``prefix``."""

    base_pos: tuple[float, float, float] = tuple(PANDA_BASE_POS)
    base_quat: tuple[float, float, float, float] = tuple(PANDA_BASE_QUAT)
    prefix: str = "panda_"

    @property
    def name(self) -> str:
        return self.prefix.rstrip("_")

    def add(self, spec: mujoco.MjSpec) -> None:
        add_panda(spec, self.base_pos, self.base_quat, self.prefix, collision=collision.ROBOT,
                  finger_collision=collision.ROBOT_FINGER)

    def index(self, model: mujoco.MjModel) -> PandaIndex:
        return PandaIndex.of(model, self.prefix)
