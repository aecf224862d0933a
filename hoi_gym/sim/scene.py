"""Scene assembly with MjSpec: :func:`build_scene` composes parts (:mod:`hoi_gym.sim.parts`: floor,
light, table, hands, objects, the robot) into a compiled :class:`Scene`; :func:`hand_object_scene` is
the hands-and-objects-on-a-table scene of D-Grasp and the generator, :func:`hand_articulated_scene`
its articulated-object variant (ArtiGrasp, SPEC §2), :func:`handover_scene` the handover's (SPEC §3).

World frame: z up, floor at z = 0, table top at its ``height``. The table is a mocap body so an
environment can move it away (D-Grasp evaluation removes it at the phase switch).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import mujoco
import numpy as np

from hoi_gym.hand import HAND_DOF
from hoi_gym.objects.articulated import ArticulatedAsset
from hoi_gym.objects.asset import ObjectAsset
from hoi_gym.robot import layout
from hoi_gym.sim import collision
from hoi_gym.sim.parts import (TABLE_HEIGHT, ArticulatedObject, Floor, Hand, HandIndex, Light, Panda, Part, PoseTracker,
                               RigidObject, Table, TableIndex)

TIMESTEP = 0.00222  # D-Grasp reference sim dt [s]
NOSLIP_ITERATIONS = 4


@dataclass
class Scene:
    """A compiled scene: ``model``, ``data``, each part's index by part name (``parts``), and the
    lookups by kind: hands by side, objects (name -> body id), the table (None if there is none)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    parts: dict[str, object] = field(default_factory=dict)
    hands: dict[str, HandIndex] = field(default_factory=dict)
    objects: dict[str, int] = field(default_factory=dict)  # object name -> body id
    table: TableIndex | None = None
    home: dict[str, np.ndarray] = field(default_factory=dict)  # side -> (51,) home joint vector

    @property
    def table_top_z(self) -> float | None:
        return None if self.table is None else self.table.top_z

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
        """Move the table ``drop`` metres below its model position, out of reach (D-Grasp
        evaluation); idempotent, so each hand of a scene may do it."""
        self.data.mocap_pos[self.table.mocap, 2] = self.model.body_pos[self.table.body, 2] - drop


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


def build_scene(parts: Sequence[Part], timestep: float = TIMESTEP, integrator: str = "implicitfast") -> Scene:
    """Compose ``parts`` (in this order) into a spec (:func:`new_spec`), compile it, and reset it
    with every hand at its home pose (above the first table, else the floor)."""
    names = [p.name for p in parts]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"build_scene: duplicate part names {duplicates}")
    spec = new_spec(timestep, integrator)
    for part in parts:
        part.add(spec)
    model = spec.compile()
    indices = {p.name: p.index(model) for p in parts}
    tables = [indices[p.name] for p in parts if isinstance(p, Table)]
    hands = [p for p in parts if isinstance(p, Hand)]
    scene = Scene(
        model=model, data=mujoco.MjData(model), parts=indices,
        hands={h.side: indices[h.name] for h in hands},
        objects={p.name: indices[p.name].body for p in parts if isinstance(p, RigidObject)},
        table=tables[0] if tables else None,
    )
    base_z = scene.table_top_z or 0.0
    scene.home = {h.side: h.home(base_z) for h in hands}
    scene.reset()
    return scene


def hand_object_scene(hands: Sequence[str] = ("right",), objects: Sequence[ObjectAsset] = (),
                      object_poses: Sequence[tuple[Sequence[float], Sequence[float]]] | None = None,
                      table: bool = True, table_height: float = TABLE_HEIGHT, fixed_objects: bool = False,
                      floor: bool = True, timestep: float = TIMESTEP, integrator: str = "implicitfast",
                      hand_kwargs: dict | None = None, object_inertia: str = "real") -> Scene:
    """Hands and objects on a table (D-Grasp's scene, the generator's).

    objects: assets, named in the model by ``asset.name``; object_poses: (pos (3,), quat (4, wxyz))
    per object in the world (default: resting on the table centre, spaced along x).
    fixed_objects: weld objects to the world (no freejoint), e.g. for grasp synthesis.
    hand_kwargs: passed to :func:`hoi_gym.hand.add_hand` (gains, damping).
    object_inertia: 'real' (the mesh's at the asset's mass) or 'unit' (the D-Grasp reference's identity).
    """
    if len(set(hands)) != len(hands):
        raise ValueError(f"hand_object_scene: duplicate hand side in {hands}")
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise ValueError(f"hand_object_scene: duplicate object names in {names}")
    if object_poses is None:
        base = table_height if table else 0.0
        object_poses = [((0.25 * (i - (len(objects) - 1) / 2), 0.0, base), (1.0, 0.0, 0.0, 0.0))
                        for i in range(len(objects))]
    if len(object_poses) != len(objects):
        raise ValueError(f"hand_object_scene: {len(objects)} objects but {len(object_poses)} poses")
    parts: list[Part] = [Floor()] if floor else []
    parts.append(Light())
    if table:
        parts.append(Table(height=table_height))
    parts += [Hand(side, dict(hand_kwargs or {})) for side in hands]
    parts += [RigidObject(asset, pos=tuple(pos), quat=tuple(quat), free=not fixed_objects, inertia=object_inertia)
              for asset, (pos, quat) in zip(objects, object_poses)]
    return build_scene(parts, timestep=timestep, integrator=integrator)


def hand_articulated_scene(asset: ArticulatedAsset, hands: Sequence[str] = ("right",),
                           pose: tuple[Sequence[float], Sequence[float]] | None = None, table: bool = True,
                           table_height: float = TABLE_HEIGHT, fixed_base: bool = False, floor: bool = True,
                           timestep: float = TIMESTEP, hand_kwargs: dict | None = None) -> Scene:
    """Hands and one articulated object on a table: :func:`hand_object_scene` with an
    :class:`~hoi_gym.sim.parts.ArticulatedObject` (part ``asset.name``, its index in
    ``scene.parts``; at the asset's rest angle) in place of the rigid objects.

    pose: (pos (3,), quat (4, wxyz)) of the base (object) frame in the world (default: resting on
    the table centre, or the floor); fixed_base: the base welded there, else free.
    """
    if len(set(hands)) != len(hands):
        raise ValueError(f"hand_articulated_scene: duplicate hand side in {hands}")
    if pose is None:
        pose = ((0.0, 0.0, table_height if table else 0.0), (1.0, 0.0, 0.0, 0.0))
    parts: list[Part] = [Floor()] if floor else []
    parts.append(Light())
    if table:
        parts.append(Table(height=table_height))
    parts += [Hand(side, dict(hand_kwargs or {})) for side in hands]
    parts.append(ArticulatedObject(asset, pos=tuple(pose[0]), quat=tuple(pose[1]), fixed_base=fixed_base))
    return build_scene(parts, timestep=timestep)


def handover_scene(side: str, asset: ObjectAsset, timestep: float = layout.TIMESTEP) -> Scene:
    """HandoverSim's scene (:mod:`hoi_gym.robot.layout`): floor, table, a ``side`` human hand that
    touches the robot only (``collision.REPLAYED_HAND``) and has neither PD (zero gains) nor joint
    limits (an env sets its joints every step, continuous wrist angles may pass ±pi), the object ``asset`` (free; ``collision.HELD_OBJECT`` until an env releases
    it) with its :class:`PoseTracker` (part ``<object>_target``), and the Panda (part ``panda``).
    The object starts at the world origin: an env places it."""
    scene = build_scene([Floor(), Light(), Table(height=layout.TABLE_TOP_Z, half_size=layout.TABLE_TOP_HALF_SIZE,
                                                 xy=layout.TABLE_CENTER_XY),
                         Hand(side, options=dict(kp=0.0, kd_wrist_pos=0.0, kd=0.0), bits=collision.REPLAYED_HAND),
                         RigidObject(asset, bits=collision.HELD_OBJECT), PoseTracker(asset), Panda()],
                        timestep=timestep)
    scene.model.jnt_limited[scene.model.dof_jntid[scene.hands[side].dof]] = 0
    return scene
