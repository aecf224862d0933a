"""The ArtiGrasp task core (SPEC §2): one hand's episode on a scene with an articulated object and
maybe the other hand.

:class:`ArtiGraspCore` is one hand's part of ``HOI/ArtiGraspHand-v0`` and of
``artigrasp_v0.parallel_env`` without Gymnasium or PettingZoo (no spaces, seeding, reset options or
rendering: the adapters add them): the hand's task, bound per episode. The per-step work of all the
hands of a scene (targets, state, reward, Φ, ``info``) is :class:`~hoi_gym.envs.artigrasp_hands.ArtiGraspHands`'s,
in one set of array operations; the physics steps once for all the hands::

    sim.use(key, asset, build)                     # the scene: the hands, the object, a table
    hands = ArtiGraspHands(cores)                  # once, over the cores of the scene's hands
    for core, ref, role in zip(cores, refs, roles):
        core.load(asset, ref, role)                # indices and data views, the goal D in its part's frame
    reset_articulated_scene(sim, asset, base_pos, base_quat, angle, table_free)  # once
    for core in cores:
        core.reset(rng)                            # each hand at its start, ω̄ drawn
    observations, infos = hands.observe()          # (n, 276), one info per hand
    hands.set_targets(actions)                     # (n, 51) checked actions: every hand's PD targets
    stable = sim.step()
    observations, rewards, done, infos = hands.after_step(stable)  # the hands and the object read once

:class:`ArticulationReader` reads the object's state (the adapters' ``articulation_state()``; the
hands read it with theirs).

Roles (:class:`~hoi_gym.tasks.artigrasp.Role`): GRASP and ARTICULATE act through residual PD targets
(the wrist learned when articulating, guided towards the reference when grasping with
``wrist_guidance``); HOLD_STATIC holds the hand at the scene's home pose (wrist kp ``hold_kp``),
actions ignored, reward 0; MOTION drives the wrist with D-Grasp's motion synthesis towards a 6D goal
of the base (wrist kp ``hold_kp`` and the feed-forward lift), the policy on the fingers. A core
writes its own hand only. Frames and equations: :mod:`hoi_gym.tasks.artigrasp`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_gym.envs.artigrasp_config import ArtiGraspConfig
from hoi_gym.envs.base import SimCore
from hoi_gym.envs.hand_state import LINEAR_FIRST, OBJECT_LAYOUT, DataViews, as_slice
from hoi_gym.grasps import GraspReference
from hoi_gym.hand import joint_limits
from hoi_gym.objects import ArticulatedAsset
from hoi_gym.sim import ArticulatedIndex, Scene, critical_damping, set_pd_gains
from hoi_gym.tasks import artigrasp as task
from hoi_gym.tasks import dgrasp

ROLE_KINDS = {task.Role.GRASP: "grasp", task.Role.ARTICULATE: "articulate", task.Role.HOLD_STATIC: "grasp",
              task.Role.MOTION: "grasp"}  # the reference kind each role's goal comes from


class ArticulationReader:
    """The articulated object ``asset`` of ``scene`` as :class:`~hoi_gym.tasks.artigrasp.ArticulationState`
    (WORLD). A welded base counts 0 kg in I_art and the impulse cap, as the reference's fixed-base stage."""

    def __init__(self, scene: Scene, asset: ArticulatedAsset):
        self.scene, self.asset = scene, asset
        self.index: ArticulatedIndex = scene.parts[asset.name]
        self.fixed_base = self.index.free_qpos is None
        # what ArticulationState's checks would make of the asset's line and masses, once
        self._line = (np.array(asset.axis, dtype=np.float64), np.array(asset.anchor, dtype=np.float64))
        self._masses = (float(asset.top.mass), 0.0 if self.fixed_base else float(asset.base.mass))
        self._velocity = np.empty(6)
        self._views = DataViews.of(scene.data)
        self._values, self._fields = None, ()  # state_of's last values and its views of them

    def state(self) -> task.ArticulationState:
        """The object now, read without checks (:meth:`ArticulationState.trusted`)."""
        v, base = self._views, self.index.base
        mujoco.mj_objectVelocity(self.scene.model, self.scene.data, mujoco.mjtObj.mjOBJ_BODY, base, self._velocity, 0)
        return task.ArticulationState.trusted(
            v.xpos[base].copy(), v.xquat[base].copy(), v.xmat[base].reshape(3, 3), self._velocity[LINEAR_FIRST],
            float(v.qpos[self.index.hinge_qpos]), float(v.qvel[self.index.hinge_dof]), *self._line, *self._masses)

    def state_of(self, values: np.ndarray) -> task.ArticulationState:
        """The object's state from its values read with the hands' (:class:`~hoi_gym.envs.hand_state.HandsReader`'s
        :data:`~hoi_gym.envs.hand_state.OBJECT_LAYOUT`): :meth:`state`'s values, its arrays views of
        ``values`` (made once for the reader's buffer, which every read overwrites)."""
        if values is not self._values:
            at = OBJECT_LAYOUT
            self._values, self._fields = values, (values[at["base_pos"]], values[at["base_quat"]],
                                                  values[at["base_rot"]].reshape(3, 3), values[at["base_vel"]])
        angle, velocity = values[OBJECT_LAYOUT["hinge"]].tolist()
        return task.ArticulationState.trusted(*self._fields, angle, velocity, *self._line, *self._masses)


def reference_base_pose(asset: ArticulatedAsset, reference: GraspReference) -> tuple[np.ndarray, np.ndarray]:
    """The base's WORLD pose (pos (3,), quat (4,)) that ``reference`` (its part's pose at its angle) implies."""
    return task.base_pose(reference.part, reference.object_pos, reference.object_quat, asset.axis, asset.anchor,
                          reference.angle)


def reset_articulated_scene(sim: SimCore, asset: ArticulatedAsset, base_pos: np.ndarray, base_quat: np.ndarray,
                            angle: float, table_free: bool = False) -> None:
    """Start an episode in the current scene of ``sim``, once, before the hands' cores reset: the
    model fields the last episode changed put back, the data reset with every hand at its home pose,
    the base at (``base_pos`` (3,), ``base_quat`` (4,)) WORLD (a welded base: its model pose, put
    back at the next reset), the hinge at ``angle`` [rad]; ``table_free`` (a reference made without
    support): the table collides with the objects only."""
    sim.restore()
    scene = sim.scene
    scene.reset()
    model, data, index = scene.model, scene.data, scene.parts[asset.name]
    if index.free_qpos is None:
        sim.keep("body_pos", index.base)
        sim.keep("body_quat", index.base)
        model.body_pos[index.base], model.body_quat[index.base] = base_pos, base_quat
    else:
        data.qpos[index.free_qpos:index.free_qpos + 7] = np.concatenate([base_pos, base_quat])
    data.qpos[index.hinge_qpos] = angle
    if table_free:
        sim.table_without_hands()
    mujoco.mj_forward(model, data)


class ArtiGraspCore:
    """One hand's ArtiGrasp episode: its start pose, role, goal and the episode's changes to the
    model; :class:`~hoi_gym.envs.artigrasp_hands.ArtiGraspHands` steps it (PD targets from actions
    by role, Φ (276), reward r_im + r_task, every weighted term in ``info["reward_*"]``, the total
    clipped ±10, ``info``).

    config: checked (:meth:`ArtiGraspConfig.validate`). sim: the SimCore whose current scene holds
    hand ``side`` and the episode's articulated object. Per episode: :meth:`load`,
    :func:`reset_articulated_scene` (once for all the cores), :meth:`reset`; mid-episode maybe
    :meth:`start_motion`, :meth:`set_reference`. Attributes: ``asset``, ``reference``, ``role``,
    ``goal`` (:class:`~hoi_gym.tasks.artigrasp.ArtiGraspGoal`), ``grasp_goal`` (its D-Grasp goal),
    ``part_body`` (the body of the part it works on), ``contact_bodies`` (the bodies its contacts
    count on), ``guided`` (wrist guidance on), ``hold`` (HOLD_STATIC's (51,) targets, else None),
    ``base_start`` (3,) (the base's WORLD position the displacement counts from), ``steps``,
    ``observation`` (the last one), ``unstable`` (the physics blew up this episode), ``motion_goal``
    (the base's goal (pos, quat) WORLD, MOTION only), ``generation`` (counts the changes of all
    these by :meth:`load`, :meth:`reset`, :meth:`start_motion`, :meth:`set_reference`).
    """

    def __init__(self, config: ArtiGraspConfig, sim: SimCore, side: str):
        self.config, self.sim, self.side = config, sim, side
        self.limits = joint_limits(side)  # (51, 2) lower, upper
        self._lower, self._upper = self.limits.T.copy()
        self.observation_size = task.FEATURE_DIM
        self.motion_goal: tuple[np.ndarray, np.ndarray] | None = None
        self.observation: np.ndarray | None = None  # none before the first reset
        self.generation = 0

    def load(self, asset: ArticulatedAsset, reference: GraspReference, role: task.Role | str) -> None:
        """Bind the episode's ``asset`` (in the sim's current scene), this hand's ``reference`` (its
        goal, in the frame of its part) and ``role``."""
        if reference.side != self.side or reference.object_name != asset.name or reference.part is None:
            raise ValueError(f"{self.side} hand: a reference of the {reference.side} hand on "
                             f"{reference.object_name!r} (part {reference.part}) cannot be used on {asset.name!r}")
        scene: Scene = self.sim.scene
        self.scene, self.asset, self.reference, self.role = scene, asset, reference, task.Role(role)
        index: ArticulatedIndex = scene.parts[asset.name]
        self.part_body = index.top if reference.part == "top" else index.base
        self._base = index.base
        # the articulating hand's contacts count on the part it turns (the reference); the others' on both parts
        self.contact_bodies = self.part_body if self.role is task.Role.ARTICULATE else np.array([index.base, index.top])
        self._hand, self._views = scene.hands[self.side], DataViews.of(scene.data)
        self._joints = as_slice(self._hand.qpos)
        self.grasp_goal = dgrasp.DGraspGoal.from_reference(reference)
        self.guided = self.config.wrist_guidance and self.role is task.Role.GRASP
        self.generation += 1

    def reset(self, rng: np.random.Generator, start_qpos: np.ndarray | None = None, angle: float | None = None,
              motion_goal: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Start the hand (after :func:`reset_articulated_scene`): at ``start_qpos`` (51,) if given,
        else HOLD_STATIC at the scene's home pose, the others at the reference's pre-grasp with the
        reset noise; ω̄ ``angle`` [rad], else drawn (:func:`~hoi_gym.tasks.artigrasp.target_angle`);
        MOTION: the base's goal ``motion_goal`` (pos (3,), quat (4,) WORLD), else drawn around the
        base's start (:data:`~hoi_gym.tasks.artigrasp.RELOCATION_RANGE`). The arrays are the
        caller's to check. ``rng`` draws the noise, ω̄, then the goal."""
        cfg = self.config
        if start_qpos is None and self.role is task.Role.HOLD_STATIC:
            start_qpos = self.scene.home[self.side]
        if start_qpos is None:
            start = dgrasp.start_pose("pregrasp", self.reference, self.reference.object_pos, self.limits, rng,
                                      cfg.reset_noise_pos, cfg.reset_noise_rot, float(cfg.reset_lift))
        else:
            start = np.clip(np.asarray(start_qpos, dtype=np.float64), self._lower, self._upper)
        self.scene.set_hand_qpos(self.side, start)
        if angle is None:
            angle = task.target_angle(rng, self.role, self.asset.limits, cfg.angle_range)
        self.goal = task.ArtiGraspGoal(self.grasp_goal, self.reference.part, angle)
        self.hold = start.copy() if self.role is task.Role.HOLD_STATIC else None
        base_pos, base_quat = self._views.xpos[self._base].copy(), self._views.xquat[self._base].copy()
        self.base_start, self._steps, self.unstable = base_pos, 0, False
        self.motion_goal = None
        if self.role is task.Role.MOTION:
            self.start_motion(motion_goal if motion_goal is not None else dgrasp.sample_goal(
                rng, base_pos, base_quat, task.RELOCATION_RANGE))
        elif self.role is task.Role.HOLD_STATIC:
            self._stiff_wrist()
        self.generation += 1

    def start_motion(self, goal: tuple[np.ndarray, np.ndarray]) -> None:
        """Hand the wrist to D-Grasp's motion synthesis from now on, towards the base's ``goal``
        (pos (3,), quat (4,) WORLD, the caller's to check): the role becomes MOTION (wrist kp
        ``hold_kp``, the feed-forward lift), its ramps counted from this step. At reset for a MOTION
        hand; mid-episode after a grasp phase, as the reference's evaluation switches a grasping
        hand's control (``control_switch_all``)."""
        self.role, self.guided = task.Role.MOTION, False
        self.motion_goal, self._motion_from = goal, self._steps
        self.scene.data.xfrc_applied[self._hand.palm_body, 2] = dgrasp.FEED_FORWARD_PER_KG * self.asset.mass
        self._stiff_wrist()
        self.generation += 1

    def set_reference(self, reference: GraspReference, role: task.Role | str, angle: float = 0.0,
                      guided: bool | None = None) -> None:
        """Mid-episode, give the hand another task from now on (a sequence's phase change, e.g. from
        grasping to articulating): ``reference`` (on this episode's object and hand), ``role`` (GRASP
        or ARTICULATE) and ω̄ ``angle`` [rad] bound as :meth:`load` and :meth:`reset` bind them, the
        physics untouched; the motion synthesis and its lift stop, the base displacement counts
        from now, the steps go on. A wrist made stiff (MOTION, HOLD_STATIC) stays so until the next
        reset. ``guided``: wrist guidance of a GRASP hand (default: the config's; False where a scripted
        phase moves the wrist itself, e.g. a sequence's release). ValueError for another role
        (HOLD_STATIC and MOTION start at reset or by :meth:`start_motion`); the other arguments are
        the caller's to check."""
        role = task.Role(role)
        if role not in (task.Role.GRASP, task.Role.ARTICULATE):
            raise ValueError(f"set_reference: role must be 'grasp' or 'articulate', got {role.value!r}")
        self.load(self.asset, reference, role)
        if guided is not None:
            self.guided = self.guided and guided
        self.goal = task.ArtiGraspGoal(self.grasp_goal, reference.part, angle)
        self.hold, self.motion_goal = None, None
        self.scene.data.xfrc_applied[self._hand.palm_body, 2] = 0.0
        self.base_start = self._views.xpos[self._base].copy()
        self.generation += 1

    def _stiff_wrist(self) -> None:
        """The wrist translation's gain raised to ``hold_kp`` (critically damped) for this episode."""
        model, wrist, kp = self.scene.model, self._hand.actuators[:3], self.config.hold_kp
        self.sim.keep("actuator_gainprm", wrist)
        self.sim.keep("actuator_biasprm", wrist)
        set_pd_gains(model, wrist, kp, critical_damping(model, self._hand, kp))

    def motion_wrist(self, wrist_euler: np.ndarray) -> np.ndarray:
        """(6,) a MOTION hand's wrist PD targets now (position, intrinsic XYZ Euler; within the joint
        limits): the motion module's (:func:`~hoi_gym.tasks.dgrasp.motion_wrist_targets`) at its
        ramps' step, the wrist joints' current Euler angles ``wrist_euler`` (3,)."""
        v, palm, base = self._views, self._hand.palm_body, self._base
        wrist = dgrasp.motion_wrist_targets(v.xpos[palm], v.xquat[palm], v.xpos[base], v.xquat[base],
                                            *self.motion_goal, self._steps - self._motion_from, wrist_euler)
        return np.clip(wrist, self._lower[:6], self._upper[:6])

    def stepped(self, stable: bool) -> None:
        """Count a control step (``stable``: SimCore.step's result; False: the physics blew up, and
        MuJoCo reset the data: ``unstable`` until the next reset)."""
        self._steps += 1
        if not stable:
            self.unstable = True

    # ------------------------------------------------------------------ read-only accessors

    @property
    def steps(self) -> int:
        """Control steps since the last reset."""
        return self._steps

    def hand_qpos(self) -> np.ndarray:
        """(51,) the hand's joint vector now (wrist position, wrist XYZ Euler angles, fingers)."""
        return self._views.qpos[self._joints].copy()
