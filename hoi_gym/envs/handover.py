"""``HOI/Handover-v0``: human-to-robot handover from point clouds (SPEC §3), HandoverSim's task in MuJoCo.

Scene (:func:`hoi_gym.sim.handover_scene`): HandoverSim's table and Panda, a human hand replaying a
:class:`~hoi_gym.human.HandoverScene` and the object it hands over. Every 1 ms physics step:
- the human hand is kinematic: its 51 joints are overwritten from the scene (velocities: the
  trajectory's finite difference) before the step, so it pushes and nothing pushes it back. Joint
  positions, not mocap bodies: the hand stays the one articulated model (its links, skin and contact
  classes); a mocap hand would need a body per link and the hand's forward kinematics every step. It
  collides with the robot only, and any such contact ends the episode (``contact``);
- the object is pulled to the scene's pose by a force-capped PD (:class:`~hoi_gym.sim.PoseTracker`:
  50 N, 5 N m, 5 ms behind a moving target, as HandoverSim's position motors) and collides with the
  robot only, until released; then the tracker lets go and the object collides with everything but
  the hand (both model changes are undone at the next reset);
- HandoverSim's release and status rules (:mod:`hoi_gym.tasks.handover`) read the contacts.
While the human holds still and nothing touches or counts towards a release, MuJoCo takes the steps
in one call (:func:`hoi_gym.sim.stepping.contact_free_steps`; the same steps, bit for bit).

Action: a delta end-effector pose (6,) in [-1, 1] (:func:`hoi_gym.robot.action_to_target`) turned
into arm joint targets by IK once per ``ACTION_PERIOD`` (0.15 s = 150 physics steps); the gripper stays
open. ``setting="sequential"``: actions are ignored (the robot holds still) until the human has
stopped (the scene's ``stop_time``; HandoverSim's policies wait a fixed 3 s); ``"simultaneous"``: from
the start. The grasp phase (:func:`grasp_and_retreat`) runs when a policy calls it, or by itself with
``auto_grasp=True`` once ``grasp_predictor(observation)`` exceeds ``grasp_threshold``.

Observation (Dict): ``points`` (1024, 5) float32 in the end-effector (Panda ``hand``) frame: xyz [m]
and one-hot (object, hand), from the wrist camera (ray cast, no OpenGL; ``camera_size`` pixels
square, vertical FOV 90°; the table and the robot's fingers hide what lies behind them): the last
non-empty cloud of each class, object 896 + hand 128 points (:func:`hoi_gym.tasks.handover.merge_clouds`);
``joints`` (7,) arm angles [rad]; ``gripper_width`` (1,) [m]; ``ee_pose`` (7,) world position and
wxyz quaternion of the end-effector. Reward: 1 on success, else 0 (sparse, SPEC); terminated once the
status is not ``running`` (the 13 s timeout included, a failure in HandoverSim), truncated on a
physics blow-up (``info["sim_unstable"]``).
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from typing import Callable, Sequence

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle
from PIL import Image, ImageDraw

from hoi_gym import checks, frames
from hoi_gym.envs.base import RENDER_MODES, SimCore, SimEnv
from hoi_gym.human import HandoverScene, load_scene
from hoi_gym.human.sets import SPLIT_KINDS, SUBSETS, load_handover_set
from hoi_gym.objects import ObjectAsset, load_object
from hoi_gym.robot import PandaController, PandaIndex, action_to_target, reset_panda
from hoi_gym.robot.ik import ACTION_DIM
from hoi_gym.robot.layout import ACTION_PERIOD, HOME_JOINTS, TIMESTEP
from hoi_gym.robot.panda import ARM_JOINTS, CAMERA_FOVY, CAMERA_POS, JOINT_LIMITS
from hoi_gym.sim import HandIndex, Scene, TrackerIndex, collision, handover_scene, set_pd_gains
from hoi_gym.sim.pointcloud import (PointCloud, RayCastCamera, RenderedCamera, body_geoms, focal_length, geom_classes,
                                    kinect_noise)
from hoi_gym.sim.render import free_camera
from hoi_gym.sim.stepping import contact_free_steps, instabilities, warning_counts
from hoi_gym.tasks import handover as task

# HandoverSim's 1 ms physics step is kept: the raw physics runs 14-21x real time on one loaded core here
FRAME_SKIP = round(ACTION_PERIOD / TIMESTEP)  # physics steps per action (150)
SETTINGS = ("sequential", "simultaneous")
MAX_GRASP_STANDOFF = 0.2  # [m] the largest grasp_standoff (SPEC's 0.08; a value in cm fails early)
POINTCLOUDS = ("raycast", "rendered")
RENDER_VIEWS = ("scene", "wrist")
# wrist-camera pixels per side: near grasp distance (benchmarks/handover_clouds.py) 32 x 32 still covers the
# object's visible surface to 3.0 mm (median 122 points, at least 30; 64 x 64: 1.6 mm, 490) in 0.8 ms a frame, not 2.7
CAMERA_SIZE = 32
# IK per action (benchmarks/handover_ik.py, 205 reachable actions; the controller's default solver, dls): 2 iterations
# at LM damping 0.1 leave a median error of 0.04 mm, 90% within 3.1 mm (mink's QP: 3.4 mm, in 2.6x the time;
# mink at 5 and damping 1.0: 0.01 / 0.10 mm; 2 at 1.0: 0.27 / 9.0 mm)
IK_ITERATIONS = 2
IK_LM_DAMPING = 0.1  # less damping, so 2 iterations converge; unreachable targets end as near (mean 14.4 vs 15.0 mm)
# physics steps MuJoCo takes in one call while nothing can happen (13 us a call: 0.8% of an action's physics at 3
# calls); a call that meets a contact is taken again one step at a time: at most a third of an action's physics lost
CONTACT_FREE_BATCH = 50
N_HAND_PARTS = 6  # palm and five fingers: the units of the mislabelling study
OBJECT_CLASS, HAND_CLASS = 1, 2  # geom classes of the point clouds
RELEASE_STEPS = round(task.RELEASE_TIME / TIMESTEP)
SUCCESS_STEPS = round(task.SUCCESS_TIME / TIMESTEP)
SCENE_VIEW = free_camera((1.2127, -0.5531, 1.4090), (0.08, 0.24, 1.19))  # HandoverSim's offscreen camera
_BIG = np.finfo(np.float32).max
# contact roles of the collision geoms
_NONE, _ROBOT, _LEFT, _RIGHT, _HUMAN, _OBJECT, _OTHER = range(7)


@dataclass(frozen=True)
class Touches:
    """What touches what in the current contacts (normal force > 0, as HandoverSim's thresholds)."""

    human: bool = False  # the robot touches the human hand
    robot_object: bool = False  # any robot link or finger touches the object
    fingers: tuple[bool, bool] = (False, False)  # the left / right finger touches the object
    pads: tuple[bool, bool] = (False, False)  # ... inside its pad region
    other: bool = False  # the object touches something else (the table, the floor)


NO_TOUCH = Touches()


class ContactReader:
    """Reads :class:`Touches` from a handover scene's contacts (every physics step)."""

    def __init__(self, model: mujoco.MjModel, panda: PandaIndex, hand: HandIndex, object_body: int):
        if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ValueError("ContactReader reads normal forces as the elliptic cone's first row: build the scene "
                             "with hoi_gym.sim.new_spec")
        collides = (model.geom_contype > 0) | (model.geom_conaffinity > 0)
        roles = np.where(collides, _OTHER, _NONE)
        roles[np.isin(model.geom_bodyid, panda.bodies) & collides] = _ROBOT
        for role, body in zip((_LEFT, _RIGHT), panda.finger_bodies):
            roles[(model.geom_bodyid == body) & collides] = role
        roles[np.isin(model.geom_bodyid, hand.link_bodies) & collides] = _HUMAN
        roles[(model.geom_bodyid == object_body) & collides] = _OBJECT
        self.roles, self.finger_bodies = roles, panda.finger_bodies

    def __call__(self, data: mujoco.MjData) -> Touches:
        if data.ncon == 0:
            return NO_TOUCH
        contact = data.contact
        roles = self.roles[contact.geom]  # (ncon, 2)
        human, with_object = (roles == _HUMAN).any(axis=1), (roles == _OBJECT).any(axis=1)
        rows = np.flatnonzero(human | with_object)
        if len(rows) == 0:
            return NO_TOUCH
        address = contact.efc_address[rows]  # the normal force's constraint row, -1 for an excluded contact
        rows, address = rows[address >= 0], address[address >= 0]
        rows = rows[data.efc_force[address] > 0]
        # contact positions are MuJoCo's midpoints between the surfaces (HandoverSim: the point on the finger)
        partner = roles[rows].sum(axis=1) - _OBJECT  # the object's partner (rows with the object)
        on_object = with_object[rows]
        partner, object_rows = partner[on_object], rows[on_object]
        fingers, pads = [False, False], [False, False]
        for k, (role, body) in enumerate(zip((_LEFT, _RIGHT), self.finger_bodies.tolist())):
            at = object_rows[partner == role]
            if len(at):
                local = frames.to_local(contact.pos[at], data.xpos[body], data.xmat[body].reshape(3, 3))
                fingers[k], pads[k] = True, bool(task.in_pad_region(local).any())
        return Touches(human=bool(human[rows].any()),
                       robot_object=bool(np.isin(partner, (_ROBOT, _LEFT, _RIGHT)).any()),
                       fingers=(fingers[0], fingers[1]), pads=(pads[0], pads[1]), other=bool((partner == _OTHER).any()))


@dataclass
class _Rig:
    """What the env derives from one compiled scene (one per hand side and object)."""

    scene: Scene
    panda: PandaIndex
    hand: HandIndex
    tracker: TrackerIndex
    object_body: int
    object_geoms: np.ndarray
    object_qpos: int
    controller: PandaController
    contacts: ContactReader
    camera: RayCastCamera | RenderedCamera
    geom_class: np.ndarray  # (ngeom,) object / hand class of each visual geom
    part_geoms: list[np.ndarray]  # the hand's visual geoms per part: palm, then the five fingers


def _rig(scene: Scene, side: str, asset: ObjectAsset, camera_size: int, pointcloud: str) -> _Rig:
    """The env's indices, controller, contact reader and camera of a :func:`handover_scene`."""
    m = scene.model
    panda, hand, tracker = scene.parts["panda"], scene.hands[side], scene.parts[f"{asset.name}_target"]
    body = scene.objects[asset.name]
    parts = [[hand.link_bodies[0]]] + [hand.link_bodies[1 + 3 * k:4 + 3 * k] for k in range(5)]
    classes = geom_classes(m, [[body], hand.link_bodies])
    occluders = body_geoms(m, [scene.table.body, *panda.finger_bodies])
    camera = (RayCastCamera if pointcloud == "raycast" else RenderedCamera)(m, panda.camera, camera_size, camera_size,
                                                                           classes, occluders)
    return _Rig(scene=scene, panda=panda, hand=hand, tracker=tracker, object_body=body,
                object_geoms=np.flatnonzero((m.geom_bodyid == body) & (m.geom_contype > 0)),
                object_qpos=int(scene.parts[asset.name].free_qpos),
                controller=PandaController(m, panda, iterations=IK_ITERATIONS, lm_damping=IK_LM_DAMPING),
                contacts=ContactReader(m, panda, hand, body),
                camera=camera,
                geom_class=classes, part_geoms=[body_geoms(m, bodies) for bodies in parts])


def human_motion(scene: HandoverScene, first: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                      np.ndarray, bool]:
    """The human of ``scene`` over the physics steps ``first`` .. ``first + n``: joint positions
    (n + 1, 51), velocities (n, 51: the finite difference), object position (n + 1, 3) and
    quaternion (n + 1, 4), and whether any of it moves."""
    qpos, pos, quat = scene.frames((first + np.arange(n + 1)) * TIMESTEP)
    qvel = np.diff(qpos, axis=0) / TIMESTEP
    moving = bool(qvel.any()) or not ((pos == pos[0]).all() and (quat == quat[0]).all())
    return qpos, qvel, pos, quat, moving


def resting_human(scene: HandoverScene) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """:func:`human_motion` from :func:`rest_step` on, one row of each (all rows are the same)."""
    qpos, pos, quat = scene.frames(np.array([np.inf]))  # HandoverScene.frames clips it to the last frame
    return qpos, np.zeros_like(qpos), pos, quat, False


def rest_step(scene: HandoverScene) -> int:
    """The first physics step at which HandoverScene.frames clips the time to the last frame."""
    step = int(np.ceil(scene.duration / TIMESTEP))
    while not _past_last_frame(scene, step):
        step += 1
    while step > 0 and _past_last_frame(scene, step - 1):
        step -= 1
    return step


def _past_last_frame(scene: HandoverScene, step: int) -> bool:
    return step * TIMESTEP / scene.dt >= scene.steps - 1  # HandoverScene.frames' clip, at the step's time


def _span(index: np.ndarray) -> slice:
    """Consecutive ids (k,) as the equal slice (indexing with it makes a view)."""
    start = int(index[0])
    if not np.array_equal(index, np.arange(start, start + len(index))):
        raise ValueError(f"expected consecutive ids, got {index.tolist()}")
    return slice(start, start + len(index))


def _check_kwargs(setting, split, subset, auto_grasp, grasp_predictor, grasp_threshold, grasp_standoff, pointcloud,
                  camera_size, depth_noise, mislabel_parts, max_time, render_view, width, height) -> None:
    """The domain checks of HandoverEnv's kwargs (render_mode and the scenes are checked where they are used)."""
    checks.check_choice("setting", setting, SETTINGS)
    checks.check_choice("split", split, SPLIT_KINDS)
    checks.check_choice("subset", subset, (*SUBSETS, "all"))
    checks.check_bool("auto_grasp", auto_grasp)
    if grasp_predictor is not None and not callable(grasp_predictor):
        raise TypeError(f"grasp_predictor must be a callable(observation) -> probability, got "
                        f"{type(grasp_predictor).__name__}")
    if auto_grasp and grasp_predictor is None:
        raise ValueError("auto_grasp=True needs a grasp_predictor: a callable(observation) -> the probability "
                         "that the forward grasp succeeds")
    checks.check_in_range("grasp_threshold", grasp_threshold, 0.0, 1.0)
    checks.check_in_range("grasp_standoff", grasp_standoff, 0.0, MAX_GRASP_STANDOFF)
    checks.check_choice("pointcloud", pointcloud, POINTCLOUDS)
    checks.check_int("camera_size", camera_size, 1)
    checks.check_non_negative("depth_noise", depth_noise)
    mislabel_parts = checks.check_int("mislabel_parts", mislabel_parts, 0)
    if mislabel_parts > N_HAND_PARTS:
        raise ValueError(f"mislabel_parts must be in [0, {N_HAND_PARTS}] (palm and five fingers), got {mislabel_parts}")
    checks.check_positive("max_time", max_time)
    checks.check_choice("render_view", render_view, RENDER_VIEWS)
    checks.check_int("width", width, 1)
    checks.check_int("height", height, 1)


def _arm_start(joints) -> np.ndarray:
    """``reset``'s 'arm' option: (7,) finite joint angles [rad] within Franka's limits (ValueError naming the joint)."""
    joints = checks.check_array("options['arm']", joints, (len(ARM_JOINTS),))
    lo, hi = np.array(JOINT_LIMITS).T
    outside = np.flatnonzero((joints < lo) | (joints > hi))
    if len(outside):
        k = int(outside[0])
        raise ValueError(f"options['arm']: {ARM_JOINTS[k]} = {joints[k]:.4f} rad is outside its limits "
                         f"[{lo[k]:.4f}, {hi[k]:.4f}]")
    return joints


def _scene_list(scenes) -> list[HandoverScene]:
    """``scenes`` (HandoverScenes or paths of scene files) as a list of HandoverScene."""
    if isinstance(scenes, (str, os.PathLike, HandoverScene)) or not isinstance(scenes, Sequence):
        raise TypeError(f"scenes must be a list of HandoverScene or scene-file paths, got {type(scenes).__name__}")
    if not scenes:
        raise ValueError("scenes is empty: give at least one HandoverScene or scene file")
    out = []
    for i, s in enumerate(scenes):
        if isinstance(s, (str, os.PathLike)):
            s = load_scene(s)
        if not isinstance(s, HandoverScene):
            raise TypeError(f"scenes[{i}] must be a HandoverScene or a scene-file path, got {type(s).__name__}")
        out.append(s)
    return out


class HandoverEnv(SimEnv, gym.Env, EzPickle):
    """Human-to-robot handover (module docstring); every switch a kwarg, checked at construction.

    setting: 'sequential' or 'simultaneous'. scenes: HandoverScenes or scene-file paths; without them
    the bundled set ``collection`` in ``subset`` (train / val / test / all) of split ``split`` (s0-s3).
    auto_grasp: run :func:`grasp_and_retreat` within the step after which ``grasp_predictor`` (a
    callable(observation) -> probability) exceeds ``grasp_threshold`` (SPEC: 0.9). grasp_standoff: how
    far [m] the grasp phase moves forward before it closes (SPEC 0.08; 0: it closes where it is, the
    thesis' "w/o standoff" ablation, where the policy approaches the grasp itself). pointcloud:
    'raycast' (no OpenGL) or 'rendered' (depth + segmentation images; needs OpenGL, e.g.
    ``MUJOCO_GL=egl``): the same clouds. camera_size: the wrist camera's pixels per side.
    depth_noise: scale of the Kinect depth noise (0: none, 1: the sensor's;
    :func:`hoi_gym.sim.pointcloud.kinect_noise`). mislabel_parts: how many of the six hand parts
    (palm, fingers), drawn per episode, the segmentation labels as object (0-6, the robustness
    study). max_time: the timeout [s] (SPEC 13). render_view: what ``render()`` shows, 'scene' (from
    HandoverSim's offscreen camera) or 'wrist' (the wrist camera), at width x height.
    """

    RESET_OPTIONS = ("scene", "static_human", "arm")

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / ACTION_PERIOD)}

    def __init__(self, setting: str = "sequential", collection: str = "ycb", split: str = "s0", subset: str = "train",
                 scenes: Sequence[HandoverScene | str | os.PathLike] | None = None, auto_grasp: bool = False,
                 grasp_predictor: Callable[[dict], float] | None = None, grasp_threshold: float = 0.9,
                 grasp_standoff: float = task.GRASP_STANDOFF, pointcloud: str = "raycast",
                 camera_size: int = CAMERA_SIZE, depth_noise: float = 0.0,
                 mislabel_parts: int = 0, max_time: float = task.MAX_TIME, render_mode: str | None = None,
                 render_view: str = "scene", width: int = 480, height: int = 360):
        EzPickle.__init__(self, setting, collection, split, subset, scenes, auto_grasp, grasp_predictor,
                          grasp_threshold, grasp_standoff, pointcloud, camera_size, depth_noise, mislabel_parts,
                          max_time, render_mode,
                          render_view, width, height)
        _check_kwargs(setting=setting, split=split, subset=subset, auto_grasp=auto_grasp,
                      grasp_predictor=grasp_predictor, grasp_threshold=grasp_threshold,
                      grasp_standoff=grasp_standoff, pointcloud=pointcloud,
                      camera_size=camera_size, depth_noise=depth_noise, mislabel_parts=mislabel_parts,
                      max_time=max_time, render_view=render_view, width=width, height=height)
        self.sim = SimCore(1, render_mode, (width, height))  # checks render_mode; one physics step at a time
        self.setting, self.auto_grasp, self.grasp_predictor = setting, auto_grasp, grasp_predictor
        self.grasp_threshold, self.pointcloud, self.camera_size = float(grasp_threshold), pointcloud, camera_size
        self.grasp_standoff = float(grasp_standoff)
        self.depth_noise = float(depth_noise)
        self.mislabel_parts, self.max_time, self.render_view = mislabel_parts, float(max_time), render_view
        self.render_mode = render_mode
        self.scenes = _scene_list(scenes) if scenes is not None else load_handover_set(collection, split, subset)
        if not self.scenes:
            raise ValueError(f"no handover scenes in subset {subset!r} of split {split!r} of {collection!r}")
        self._max_steps = round(self.max_time / TIMESTEP)
        self._assets: dict[str, ObjectAsset] = {}
        self._rigs: dict[tuple[str, str], _Rig] = {}
        self.observation_space = spaces.Dict({
            "points": spaces.Box(np.tile(np.array([-_BIG] * 3 + [0, 0], np.float32), (task.N_POINTS, 1)),
                                 np.tile(np.array([_BIG] * 3 + [1, 1], np.float32), (task.N_POINTS, 1)),
                                 dtype=np.float32),
            "joints": spaces.Box(-_BIG, _BIG, (len(ARM_JOINTS),), np.float32),
            "gripper_width": spaces.Box(-_BIG, _BIG, (1,), np.float32),
            "ee_pose": spaces.Box(-_BIG, _BIG, (7,), np.float32),
        })
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        self._load(self.scenes[0])
        for name, size, buffer in (("width", width, self.model.vis.global_.offwidth),
                                   ("height", height, self.model.vis.global_.offheight)):
            if size > buffer:
                raise ValueError(f"{name} must be <= {buffer} (the scene's offscreen buffer), got {size}")
        self._status, self._released, self._unstable = task.Status.RUNNING, False, False
        self._steps = self._substeps = 0

    # ------------------------------------------------------------------ scenes

    def _asset(self, name: str) -> ObjectAsset:
        if name not in self._assets:
            self._assets[name] = load_object(name)
        return self._assets[name]

    def _load(self, human: HandoverScene) -> None:
        """Make the model of ``human``'s hand side and object current (built once, then reused)."""
        asset, key = self._asset(human.object_name), (human.side, human.object_name)
        scene = self.sim.use(key, asset, lambda: handover_scene(human.side, asset))
        rig = self._rigs.get(key)
        if rig is None or rig.scene is not scene:
            rig = self._rigs[key] = _rig(scene, human.side, asset, self.camera_size, self.pointcloud)
        self._rig, self.human_scene = rig, human
        d = self.data  # the scene's (SimEnv.data)
        hand = rig.hand
        # views fetched once (each MjData attribute access makes a new array)
        self._hand_qpos, self._hand_qvel = d.qpos[_span(hand.qpos)], d.qvel[_span(hand.dof)]
        self._target_views = (d.mocap_pos[rig.tracker.mocap], d.mocap_quat[rig.tracker.mocap])
        self._ee_pos, self._ee_quat = d.xpos[rig.panda.hand_body], d.xquat[rig.panda.hand_body]
        self._object_com = d.xipos[rig.object_body]
        self._counts = warning_counts(d)

    @property
    def dt(self) -> float:
        """Control step [s]."""
        return ACTION_PERIOD

    # ------------------------------------------------------------------ read-only accessors

    @property
    def panda(self) -> PandaIndex:
        """The Panda's index arrays in the current model."""
        return self._rig.panda

    @property
    def hand(self) -> HandIndex:
        """The human hand's index arrays in the current model."""
        return self._rig.hand

    @property
    def object_body(self) -> int:
        """Body id of the handed-over object in the current model."""
        return self._rig.object_body

    @property
    def table_geom(self) -> int:
        """Geom id of the table's collision box in the current model."""
        return self._rig.scene.table.geom

    @property
    def steps(self) -> int:
        """Control steps since the last reset (a grasp phase counts as the step it ran in)."""
        return self._steps

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return self._substeps * TIMESTEP

    @property
    def released(self) -> bool:
        """Whether the human has let go of the object."""
        return self._released

    @property
    def status(self) -> str:
        """The episode status: 'running', 'success' or the failures ('contact', 'drop', 'timeout', joined by '+')."""
        return task.status_name(self._status)

    @property
    def human_stopped(self) -> bool:
        """Whether the human has stopped moving (the scene's ``stop_time`` has passed)."""
        return self.time >= self.human_scene.stop_time

    @property
    def robot_active(self) -> bool:
        """Whether the robot may move: always when simultaneous, once the human has stopped when sequential."""
        return self.setting == "simultaneous" or self.human_stopped

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and wxyz quaternion (4,) of the end-effector (the Panda ``hand`` frame) now."""
        return self._ee_pos.copy(), self._ee_quat.copy()

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's world position (3,) and wxyz quaternion (4,) now (its object frame)."""
        return self.data.xpos[self.object_body].copy(), self.data.xquat[self.object_body].copy()

    def wrist_cloud(self) -> PointCloud:
        """The wrist camera's segmented cloud of the current state (camera frame; classes 1 object,
        2 hand, as the scene is, before noise and mislabelling)."""
        return self._rig.camera(self.data)

    def touches(self) -> Touches:
        """What touches what in the current contacts (those of the last physics step)."""
        return self._rig.contacts(self.data)

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """options: 'scene' (a HandoverScene, or an index into ``scenes``; default one drawn at
        random); 'static_human' (bool, default False: the human held at the scene's last frame from
        the start, :meth:`HandoverScene.static`, so ``human_stopped`` holds at t = 0; SPEC §3 stage 1);
        'arm' (7,) [rad] (the arm's start joints, within Franka's limits; default home). Another key
        or a bad value raises ValueError / TypeError before anything changes."""
        options = checks.check_options("options", options, self.RESET_OPTIONS)
        human = options.get("scene")
        if human is not None and not isinstance(human, HandoverScene):
            human = self.scenes[checks.check_index("options['scene']", human, len(self.scenes), "a HandoverScene")]
        static = checks.check_bool("options['static_human']", options.get("static_human", False))
        arm = _arm_start(options.get("arm", HOME_JOINTS))
        super().reset(seed=seed)
        if human is None:
            human = self.scenes[int(self.np_random.integers(len(self.scenes)))]
        if static:
            human = human.static()
        self.sim.restore()  # model fields the last episode changed (the release)
        self._load(human)
        m, d, rig = self.model, self.data, self._rig
        mujoco.mj_resetData(m, d)
        qpos, pos, quat = human.frame(0.0)
        d.qpos[rig.object_qpos:rig.object_qpos + 7] = np.concatenate([pos, quat])
        self._target_views[0][:], self._target_views[1][:] = pos, quat
        self._hand_qpos[:] = qpos
        reset_panda(m, d, rig.panda, arm)  # fingers open; runs mj_forward
        self._released, self._unstable, self._steps, self._substeps = False, False, 0, 0
        self._release_counters, self._status_state = task.ReleaseCounters(), task.StatusState()
        self._status, self._quiet = task.Status.RUNNING, True  # quiet: not released, no release condition counting
        self._kept = [np.zeros((0, 3)), np.zeros((0, 3))]  # the last non-empty world cloud of object and hand
        # the human from this step on, computed once (HandoverScene.frames costs 3% of the physics of every step)
        self._rest_step, self._resting = rest_step(human), resting_human(human)
        self._point_class = rig.geom_class.copy()
        for part in self.np_random.permutation(N_HAND_PARTS)[:self.mislabel_parts]:
            self._point_class[rig.part_geoms[part]] = OBJECT_CLASS
        self._show()
        self._last_obs = self._observe()
        return self._last_obs, self._info()

    def step(self, action):
        """One action period (0.15 s): the action (6,) in [-1, 1] moves the end-effector target (ignored
        in the sequential setting until the human stops), the rules end the episode at the physics
        step their status is set; with ``auto_grasp``, the grasp phase follows when the predictor
        fires. ValueError for a wrong shape or a non-finite action; RuntimeError after the episode
        has ended."""
        target = action_to_target(action, *self.ee_pose())
        self._check_running()
        if self.robot_active:
            self.data.ctrl[self.panda.arm_actuators] = self._rig.controller.joint_targets(self.data, *target)
        self._run(FRAME_SKIP)
        self._steps += 1
        if not self.auto_grasp or not self._running() or not self.robot_active:
            return self.transition()
        obs = self._observe()
        if task.grasp_fires(self.grasp_predictor(obs), self.grasp_threshold):
            return grasp_and_retreat(self)
        return self._transition(obs)

    def move_to(self, pos: Sequence[float], quat: Sequence[float], closed: bool, duration: float) -> bool:
        """Hold the end-effector at the world pose (pos (3,), quat (4,) wxyz; one IK solve) with the
        gripper closed or open for ``duration`` seconds (whole physics steps), under the episode's
        rules; True once the episode has ended (its status is set, or the physics blew up).
        RuntimeError if the robot may not move yet (sequential, before the human stops) or the episode
        has ended."""
        pos, quat = checks.check_array("pos", pos, (3,)), checks.check_unit_quat("quat", quat)
        closed = checks.check_bool("closed", closed)
        steps = max(round(checks.check_positive("duration", duration) / TIMESTEP), 1)
        self._check_running()
        if not self.robot_active:
            raise RuntimeError("the robot may move only once the human has stopped (setting='sequential'): "
                               "step until info['human_stopped']")
        self.data.ctrl[self.panda.arm_actuators] = self._rig.controller.joint_targets(self.data, pos, quat)
        self._rig.controller.set_gripper(self.data, closed)
        self._run(steps)
        return not self._running()

    def transition(self):
        """The step result (observation, reward, terminated, truncated, info) of the current state;
        observing updates the kept clouds. After a blow-up (MuJoCo has reset the data) the
        observation is the last one before it."""
        return self._transition(self._last_obs if self._unstable else self._observe())

    def _transition(self, obs: dict):
        self._last_obs = obs
        self._show()
        success = self._status == task.Status.SUCCESS
        return obs, float(success), self._status != task.Status.RUNNING, self._unstable, self._info()

    def _running(self) -> bool:
        return self._status == task.Status.RUNNING and not self._unstable

    def _check_running(self) -> None:
        if not self._running():
            ended = "the physics blew up" if self._unstable else f"status {self.status!r}"
            raise RuntimeError(f"the episode has ended ({ended}): call reset()")

    # ------------------------------------------------------------------ physics and rules

    def _run(self, n: int) -> None:
        """Up to ``n`` physics steps with the human replayed and the rules applied after each; stops
        when the episode ends, or when the physics blows up (MuJoCo has then reset the data, or
        raised FatalError: the episode is truncated)."""
        qpos, qvel, pos, quat, moving = (self._resting if self._substeps >= self._rest_step else
                                         human_motion(self.human_scene, self._substeps, n))
        hand_qpos, hand_qvel = self._hand_qpos, self._hand_qvel
        target_pos, target_quat = self._target_views
        m, d, counts, read, last = self.model, self.data, self._counts, self._rig.contacts, self._max_steps
        # guarded_step's checks, inline: without its call and second sum per step the loop costs 2.5% of
        # the physics less
        blown = instabilities(d, counts)
        batching, k = not moving, 0
        try:
            while k < n:
                # a human holding still is set once: with no PD, no limits, gravity compensated and nothing but
                # the robot to touch (which ends the episode) the hand stays where it is set
                if moving or k == 0:
                    hand_qpos[...] = qpos[k]  # ([...]: half the cost of [:])
                    hand_qvel[...] = qvel[k]
                    if not self._released:
                        target_pos[...] = pos[k]
                        target_quat[...] = quat[k]
                # nothing moving, nothing touching, nothing counting: until a contact (or the timeout step) the
                # rules would only count the steps, so MuJoCo may take them in one call
                if batching and self._quiet and d.ncon == 0:
                    batch = min(n - k, CONTACT_FREE_BATCH, last - 1 - self._substeps)
                    if batch > 1:
                        if contact_free_steps(m, d, batch):
                            self._substeps += batch
                            k += batch
                            continue
                        batching = False  # a contact or a blow-up in those steps: one at a time
                mujoco.mj_step(m, d)
                if instabilities(d, counts) != blown:
                    self._unstable = True
                    return
                self._substeps += 1
                k += 1
                touch = read(d) if d.ncon else NO_TOUCH
                # nothing touching while nothing counts: the rules would keep the counters at 0 and the status running
                if touch is NO_TOUCH and self._quiet and self._substeps < last:
                    continue
                self._apply_rules(touch)
                if self._status != task.Status.RUNNING:
                    return
        except mujoco.FatalError:
            self._unstable = True

    def _apply_rules(self, touch: Touches) -> None:
        """One physics step of HandoverSim's release check (before the release) and status."""
        if not self._released:
            counters, release = task.release_step(self._release_counters, touch.pads, touch.robot_object,
                                                  RELEASE_STEPS)
            self._release_counters = counters
            if release:
                self._release()
            self._quiet = not (self._released or counters.active or counters.passive)
        self._status_state, self._status = task.status_step(
            self._status_state, human_contact=touch.human, released=self._released, fingers_hold=all(touch.fingers),
            # the object's height: its centre of mass (HandoverSim: its model's origin, near the centre)
            object_touches_table_or_other=touch.other, object_z=float(self._object_com[2]), hand_pos=self._ee_pos,
            steps=self._substeps, success_steps_needed=SUCCESS_STEPS, max_steps=self._max_steps)

    def _release(self) -> None:
        """The human lets go: the tracker's gains to zero, the object collides with all but the hand."""
        rig, m = self._rig, self.model
        for field in ("actuator_gainprm", "actuator_biasprm"):
            self.sim.keep(field, rig.tracker.actuators)
        set_pd_gains(m, rig.tracker.actuators, 0.0, 0.0)
        self.sim.keep("geom_contype", rig.object_geoms)
        self.sim.keep("geom_conaffinity", rig.object_geoms)
        for g in rig.object_geoms:
            collision.set_bits(m, g, collision.OBJECT)
        self._released = True

    # ------------------------------------------------------------------ observation, info

    def _observe(self) -> dict:
        rig, d, rng = self._rig, self.data, self.np_random
        cloud = self.wrist_cloud()
        points = cloud.points
        if self.depth_noise > 0:
            points = kinect_noise(points, rng, self.depth_noise)
        cam = rig.panda.camera
        world = frames.to_world(points, d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3))
        classes = self._point_class[cloud.geoms]
        for k, cls in enumerate((OBJECT_CLASS, HAND_CLASS)):
            seen = world[classes == cls]
            if len(seen) > task.N_POINTS:  # kept as the reference keeps them: at most N_POINTS, drawn
                seen = seen[rng.choice(len(seen), task.N_POINTS, replace=False)]
            if len(seen):
                self._kept[k] = seen
        ee_pos, ee_rot = self._ee_pos, d.xmat[rig.panda.hand_body].reshape(3, 3)
        local = [frames.to_local(kept, ee_pos, ee_rot) for kept in self._kept]
        return {
            "points": task.merge_clouds(local[0], local[1], rng),
            "joints": d.qpos[rig.panda.arm_qpos].astype(np.float32),
            "gripper_width": np.array([d.qpos[rig.panda.finger_qpos].sum()], dtype=np.float32),
            "ee_pose": np.concatenate([self._ee_pos, self._ee_quat]).astype(np.float32),
        }

    def _info(self) -> dict:
        success = self._status == task.Status.SUCCESS
        return {"status": self.status, "is_success": success, "reward_success": float(success),
                "released": self._released, "human_stopped": self.human_stopped, "time": self.time,
                "object_name": self.human_scene.object_name, "sim_unstable": self._unstable}

    # ------------------------------------------------------------------ rendering

    def render(self):
        """rgb_array: (height, width, 3) uint8 of the scene (HandoverSim's view) or the wrist
        camera (``render_view``); human: update the viewer window (done after every reset and step);
        None without a mode."""
        camera = self.panda.camera if self.render_view == "wrist" else None
        return self.sim.render(**SCENE_VIEW, camera=camera)

    def close(self):
        super().close()
        for rig in getattr(self, "_rigs", {}).values():
            if isinstance(rig.camera, RenderedCamera):
                rig.camera.close()
        self._rigs = {}


def grasp_and_retreat(env: gym.Env, record: Callable[[], None] | None = None):
    """SPEC §3's open-loop grasp phase (handover-sim2real's ``grasp_and_back``) on a HandoverEnv (or
    a wrapper of one), from its current state: the env's ``grasp_standoff`` forward along the gripper
    axis in ``GRASP_WAYPOINTS`` waypoints of one action period each (none when it is 0), the gripper closed for ``CLOSE_TIME``, then
    back to the goal centre in ``RETREAT_STEP`` waypoints, the last held until the episode ends
    (success, a failure or the timeout). The retreat keeps the end-effector's orientation (the
    reference's IK leaves it free). ``record()``, if given, is called after each waypoint (a video's
    frames). Returns what :meth:`HandoverEnv.step` returns, at the end."""
    env = env.unwrapped
    record = record or (lambda: None)
    pos, quat = env.ee_pose()
    standoff = env.grasp_standoff
    approach = task.approach_waypoints(pos, frames.matrix(quat), standoff) if standoff else np.empty((0, 3))
    for p in approach:
        ended = env.move_to(p, quat, closed=False, duration=ACTION_PERIOD)
        record()
        if ended:
            return env.transition()
    ended = env.move_to(approach[-1] if standoff else pos, quat, closed=True, duration=task.CLOSE_TIME)
    record()
    if ended:
        return env.transition()
    pos, quat = env.ee_pose()
    retreat = task.retreat_waypoints(pos)  # with the orientation kept (the reference's IK leaves it free)
    for p in itertools.chain(retreat, itertools.repeat(retreat[-1])):
        ended = env.move_to(p, quat, closed=True, duration=ACTION_PERIOD)
        record()
        if ended:
            return env.transition()


def render_points(points: np.ndarray, path: str | os.PathLike | None = None, size: int = 256) -> np.ndarray:
    """(size, size, 3) uint8 picture of an observation's ``points`` (n, 5: xyz in the end-effector
    frame, one-hot object / hand) as the wrist camera sees them: object orange, hand blue, the
    nearest on top; rows without a class are left out. Written to ``path`` as PNG if given."""
    points = np.asarray(points, dtype=np.float64)
    rel = points[:, :3] - CAMERA_POS  # the camera looks along the hand's z; image right = hand y, up = hand x
    keep = (points[:, 3:].sum(axis=1) > 0) & (rel[:, 2] > 1e-6)
    rel, cls = rel[keep], points[keep, 4] > 0.5
    f = focal_length(CAMERA_FOVY, size)
    u, v = size / 2 + f * rel[:, 1] / rel[:, 2], size / 2 - f * rel[:, 0] / rel[:, 2]
    image = Image.new("RGB", (size, size), (32, 32, 36))
    draw = ImageDraw.Draw(image)
    radius = max(size // 128, 1)
    for i in np.argsort(-rel[:, 2]):
        colour = (60, 130, 240) if cls[i] else (245, 140, 30)
        draw.ellipse((u[i] - radius, v[i] - radius, u[i] + radius, v[i] + radius), fill=colour)
    if path is not None:
        image.save(path, format="PNG")
    return np.asarray(image)
