"""Scene assembly with MjSpec: floor, table, one or two hands and objects (later the robot).

World frame: z up, floor at z = 0, table top at ``table_height``. The table is a mocap body so an
environment can move it away (D-Grasp evaluation removes it at the phase switch).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import mujoco
import numpy as np

from hoi_gym.hand import HAND_DOF, add_hand, contact_link_names, joint_names, keypoint_names, open_pose, prefix
from hoi_gym.objects.asset import ObjectAsset
from hoi_gym.sim.objects import add_object

TIMESTEP = 0.00222  # D-Grasp reference sim dt [s]
TABLE_HEIGHT = 0.5  # default table top [m]
TABLE_HALF_SIZE = (0.4, 0.4, 0.025)
TABLE_RGBA = (0.62, 0.48, 0.34, 1.0)
HOME_X = {"right": 0.15, "left": -0.15}  # home wrist x of each hand [m]
NOSLIP_ITERATIONS = 4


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


@dataclass
class Scene:
    """A compiled scene: ``model``, ``data``, and name -> index lookups."""

    model: mujoco.MjModel
    data: mujoco.MjData
    hands: dict[str, HandIndex] = field(default_factory=dict)
    objects: dict[str, int] = field(default_factory=dict)  # object name -> body id
    table_top_z: float | None = None
    home: dict[str, np.ndarray] = field(default_factory=dict)  # side -> (51,) home joint vector

    def object_body_id(self, name: str) -> int:
        """Body id of the object ``name``; ValueError listing the scene's objects if absent."""
        if name not in self.objects:
            raise ValueError(f"no object {name!r} in the scene; objects: {sorted(self.objects)}")
        return self.objects[name]

    def keypoints(self, side: str) -> np.ndarray:
        """(21, 3) world keypoints of a hand (after mj_kinematics / mj_step)."""
        return self.data.site_xpos[self.hands[side].keypoint_sites].copy()

    def set_hand_qpos(self, side: str, qpos: np.ndarray, hold: bool = True) -> None:
        """Set a hand's joint vector (51,), zero its velocity; ``hold`` also sets its PD targets."""
        idx = self.hands[side]
        q = np.asarray(qpos, dtype=np.float64)
        if q.shape != (HAND_DOF,):
            raise ValueError(f"set_hand_qpos: expected shape ({HAND_DOF},), got {q.shape}")
        self.data.qpos[idx.qpos] = q
        self.data.qvel[idx.dof] = 0.0
        if hold:
            self.data.ctrl[idx.actuators] = q
        mujoco.mj_forward(self.model, self.data)

    def reset(self) -> None:
        """mj_resetData, then hold every hand at its ``home`` pose (a bare mj_resetData puts the
        wrists at the world origin, in the floor, with zero PD targets)."""
        mujoco.mj_resetData(self.model, self.data)
        for side, q in self.home.items():
            self.set_hand_qpos(side, q)

    def remove_table(self, drop: float = 1.0) -> None:
        """Move the table ``drop`` metres down, out of reach (D-Grasp evaluation)."""
        body = self.model.body("table")
        self.data.mocap_pos[body.mocapid[0], 2] -= drop


def new_spec(timestep: float = TIMESTEP, integrator: str = "implicitfast") -> mujoco.MjSpec:
    """An empty spec with the project's conventions: radians, gravity, dt, integrator, headlight."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0  # stiffer friction: objects do not creep out of a grasp
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE  # ~30% faster than dense at nv ~ 57 with contacts
    # MuJoCo's noslip solver (RaiSim's contacts are hard): Label+PD holds 0.50 instead of 0.27 of 60
    # spread references, the scripted approach+close 0.15 instead of 0.08; the grasp steps 21-29% slower
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.75, 0.82, 0.92], rgb2=[0.25, 0.3, 0.4], width=256, height=256)
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    return spec


def add_table(spec: mujoco.MjSpec, height: float, xy: Sequence[float] = (0.0, 0.0)) -> mujoco.MjsBody:
    """A mocap table whose top surface is at z = height; collision box in group 3, visual in group 2."""
    hx, hy, hz = TABLE_HALF_SIZE
    body = spec.worldbody.add_body(name="table", mocap=True, pos=[xy[0], xy[1], height - hz])
    body.add_geom(name="table_col", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz], group=3,
                  friction=[0.5, 0.005, 0.0001], condim=3)
    body.add_geom(name="table_vis", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz], group=2,
                  contype=0, conaffinity=0, rgba=TABLE_RGBA)
    return body


def build_scene(hands: Sequence[str] = ("right",), objects: Sequence[ObjectAsset] = (),
                object_poses: Sequence[tuple[Sequence[float], Sequence[float]]] | None = None,
                table: bool = True, table_height: float = TABLE_HEIGHT, fixed_objects: bool = False,
                floor: bool = True, timestep: float = TIMESTEP, integrator: str = "implicitfast",
                hand_kwargs: dict | None = None, object_inertia: str = "real") -> Scene:
    """Compose and compile a scene.

    objects: assets, named in the model by ``asset.name``; object_poses: (pos (3,), quat (4, wxyz))
    per object in the world (default: resting on the table centre, spaced along x).
    fixed_objects: weld objects to the world (no freejoint), e.g. for grasp synthesis.
    hand_kwargs: passed to :func:`hoi_gym.hand.add_hand` (gains, damping).
    object_inertia: 'real' (the mesh's at the asset's mass) or 'unit' (the D-Grasp reference's identity).
    """
    spec = new_spec(timestep, integrator)
    if floor:
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05],
                                rgba=[0.8, 0.8, 0.8, 1])
    spec.worldbody.add_light(name="top", pos=[0, 0, 2.5], dir=[0, 0, -1], castshadow=False)
    if table:
        add_table(spec, table_height)
    if len(set(hands)) != len(hands):
        raise ValueError(f"build_scene: duplicate hand side in {hands}")
    for side in hands:
        add_hand(spec, side, **(hand_kwargs or {}))
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise ValueError(f"build_scene: duplicate object names in {names}")
    if object_poses is None:
        base = table_height if table else 0.0
        object_poses = [((0.25 * (i - (len(objects) - 1) / 2), 0.0, base), (1.0, 0.0, 0.0, 0.0))
                        for i in range(len(objects))]
    if len(object_poses) != len(objects):
        raise ValueError(f"build_scene: {len(objects)} objects but {len(object_poses)} poses")
    for asset, (pos, quat) in zip(objects, object_poses):
        add_object(spec, asset, asset.name, pos=pos, quat=quat, free=not fixed_objects, inertia=object_inertia)
    model = spec.compile()
    scene = Scene(
        model=model, data=mujoco.MjData(model),
        hands={side: HandIndex.of(model, side) for side in hands},
        objects={name: model.body(name).id for name in names},
        table_top_z=table_height if table else None,
    )
    for side in scene.hands:  # home: open hand 25 cm above the table, clear of objects
        home = np.zeros(HAND_DOF)
        home[:3] = (HOME_X[side], 0.0, (table_height if table else 0.0) + 0.25)
        home[6:] = open_pose()
        scene.home[side] = home
    scene.reset()
    return scene
