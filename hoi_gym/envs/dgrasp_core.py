"""The D-Grasp task core (SPEC §1): one hand's episode on a scene that may hold other hands.

:class:`DGraspCore` is the task of ``HOI/DGrasp-v0`` and ``HOI/DGraspMotion-v0`` without Gymnasium (no
spaces, seeding, reset options or rendering: the adapters :class:`~hoi_gym.envs.dgrasp.DGraspEnv` and
:class:`~hoi_gym.envs.dgrasp_motion.DGraspMotionEnv` add them), so that a PettingZoo parallel env can
hold one core per hand over one :class:`~hoi_gym.envs.base.SimCore` and step the physics once::

    sim.use(key, asset, build)                         # the scene: every hand, the object, a table
    for core, ref in zip(cores, refs):
        core.load(asset, ref)                          # indices and data views, the goal D
    reset_scene(sim, refs[0])                          # once: model edits undone, mj_resetData, the object
    first = [core.reset(rng) for core in cores]        # each hand at its start: (obs, info)
    for core, action in zip(cores, actions):
        core.before_step(action)                       # each hand's PD targets
    stable = sim.step()
    results = [core.after_step(stable) for core in cores]  # (obs, reward, done, info) per hand

A core reads and writes its own hand only (the joints, actuators, palm and contact links of
``scene.hands[config.side]``) and reads the object's pose; what it changes beyond its hand is
idempotent (the table dropped at the motion phase switch), so cores of several hands can share a
scene. Frames: world (z up), the wrist (palm body) frame, the object frame, as in
:mod:`hoi_gym.tasks.dgrasp`, whose pure functions give the features, rewards and actions.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_gym import frames, metrics
from hoi_gym.approach_close import BASE_CONTROLLERS
from hoi_gym.envs.base import SimCore
from hoi_gym.envs.dgrasp_config import DGraspConfig
from hoi_gym.envs.hand_state import HandReader, check_action
from hoi_gym.grasps import GraspReference
from hoi_gym.hand import N_CONTACT_LINKS, joint_limits
from hoi_gym.objects import ObjectAsset
from hoi_gym.sim import HandIndex, Scene, critical_damping, set_pd_gains
from hoi_gym.tasks import dgrasp as task
from hoi_gym.tasks import imitation

_CONTACT_TERM = task.REWARD_TERMS.index("contact")  # r_c's place in the reward terms
# the feature-layer entries the "w/o goal space" ablation zeroes: the goals G and what depends on them
_GOAL_FEATURES = np.concatenate([np.arange(task.FEATURE_LAYOUT[b].start, task.FEATURE_LAYOUT[b].stop) for b in
                                 ("keypoint_goal", "pose_goal", "target_contacts", "matched_contacts")])


def reset_scene(sim: SimCore, reference: GraspReference) -> None:
    """Start an episode on ``reference`` in the current scene of ``sim``, once, before the hands'
    cores reset: the model fields the last episode changed put back (``sim.restore()``),
    ``mj_resetData``, the reference's object (a free rigid object part) at its pose, and, for a
    label without support (``quality["table"] == 0``), the table colliding with the objects only."""
    sim.restore()
    scene = sim.scene
    mujoco.mj_resetData(scene.model, scene.data)
    free = scene.parts[reference.object_name].free_qpos
    scene.data.qpos[free:free + 7] = np.concatenate([reference.object_pos, reference.object_quat])
    if reference.quality.get("table", 1.0) == 0:  # the table carries the object, not the hand
        sim.table_without_hands()


class DGraspCore:
    """One hand's D-Grasp episode: start pose, PD targets from actions, Φ, reward terms, ``info``,
    and (``motion=True``) the grasp phase followed by motion synthesis.

    config: checked (:meth:`DGraspConfig.validate`); the hand is ``config.side``. sim: the SimCore
    whose current scene holds that hand, the episode's object and a table (:meth:`load` binds
    them). motion: the motion env's episode (``config.grasp_steps`` grasp steps, then the table
    drops and the motion module drives the wrist to a 6D object goal; ``episode_steps`` = grasp
    steps + the stability window's; the metrics at the end), else the grasp env's
    (``config.episode_steps``, None: no end of its own).

    Per episode: :meth:`load`, :func:`reset_scene` (once for all the cores), :meth:`reset`; per control
    step: :meth:`before_step`, the physics, :meth:`after_step`. Read-only accessors: ``hand``,
    ``object_body``, ``steps``, :meth:`hand_qpos`, :meth:`object_pose`, :meth:`state`,
    ``object_track``; attributes ``asset``, ``reference``, ``goal`` (the label D), ``goal_pos`` /
    ``goal_quat`` (the motion goal, world; None without motion), ``phase``, ``observation`` (the
    last one).
    """

    def __init__(self, config: DGraspConfig, sim: SimCore, motion: bool = False):
        self.config, self.sim, self.motion = config, sim, motion
        self.flat = motion and config.flat  # Flat-RL: the policy drives the wrist throughout
        self.wrist_guidance = config.wrist_guidance and not self.flat
        self.action_bound = float(config.action_bound)
        base = BASE_CONTROLLERS.get(config.base_controller)
        self._base_controller = None if base is None else base()  # DGraspConfig.base_controller
        weights = config.reward_weights
        if not config.contact_reward:
            weights = task.RewardWeights(**{**vars(weights), "contact": 0.0, "impulse": 0.0})
        self.reward_weights, self._weights = weights, task.weight_values(weights)
        self.limits = joint_limits(config.side)  # (51, 2) lower, upper
        self._lower, self._upper = self.limits.T.copy()
        self.observation_size = ((task.FEATURE_DIM if config.features == "dgrasp" else task.RAW_DIM)
                                 + (task.FLAT_GOAL_DIM if self.flat else 0))
        self.episode_steps = None if motion else config.episode_steps  # motion: set by load (the scene's dt)
        self.phase, self.goal_pos, self.goal_quat = "grasp", None, None

    # ------------------------------------------------------------------ episode

    def load(self, asset: ObjectAsset, reference: GraspReference) -> None:
        """Bind the episode's object ``asset`` (in the sim's current scene) and its grasp
        ``reference`` (the goal D): indices, data views, contact table."""
        scene: Scene = self.sim.scene
        self.scene, self.asset, self.reference = scene, asset, reference
        self.goal = task.DGraspGoal.from_reference(reference)
        self._body = scene.object_body_id(asset.name)
        self._reader = reader = HandReader(scene, self.config.side, self._body)
        self._hand, self._views = reader.hand, reader.views
        self._joints, self._actuators = reader.joints, reader.actuators
        # live views of the object's position and rotation matrix (MuJoCo's xmat: mju_quat2Mat of xquat)
        self._object_xpos = self._views.xpos[self._body]
        self._object_xmat = self._views.xmat[self._body].reshape(3, 3)
        if self.motion:
            self.episode_steps = self.config.grasp_steps + metrics.window_steps(self.sim.dt, self.config.window_s)

    def reset(self, rng: np.random.Generator, start_qpos: np.ndarray | None = None,
              hold_pose: np.ndarray | None = None,
              goal: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, dict]:
        """Start the hand's episode (after :meth:`load` and :func:`reset_scene`); returns the first
        observation and ``info``. start_qpos (51,): the hand's start (no noise), else the config's
        start rule with its reset noise (or, with ``label_start_prob``, the label); hold_pose
        (51,): PD targets fixed there, actions ignored; goal: the motion goal (world position (3,),
        unit wxyz quaternion (4,)), else drawn from ``goal_range`` around the object's start. The
        arrays are the caller's to check (finite, shaped). ``rng`` draws the label start, the noise,
        then the goal."""
        cfg, ref = self.config, self.reference
        # the draw only when the curriculum is on, so label_start_prob=0 keeps the reference's RNG stream
        if start_qpos is None and cfg.label_start_prob > 0 and rng.uniform() < cfg.label_start_prob:
            start_qpos = ref.qpos
        start = self._start_pose(rng) if start_qpos is None else np.asarray(start_qpos, dtype=np.float64)
        self.scene.set_hand_qpos(cfg.side, start)
        self._object_start = self._views.xpos[self._body].copy()
        self._unstable, self._steps, self.phase = False, 0, "grasp"
        self._hold = None if hold_pose is None else np.clip(np.asarray(hold_pose, dtype=np.float64), *self.limits.T)
        if self.motion:
            self.goal_pos, self.goal_quat = goal if goal is not None else task.sample_goal(
                rng, self._object_start, self._views.xquat[self._body], cfg.goal_range)
            self._track: list[np.ndarray] = []
            self._heights: list[float] = []
            self._held = True  # no failure (metrics.failure_step) in the track so far
            self._frozen: np.ndarray | None = None
            self._metrics: dict[str, float] = {}
        state = self._state()
        self.observation = self._observe(state)
        return self.observation, self._info(state)

    def _start_pose(self, rng: np.random.Generator) -> np.ndarray:
        """The episode's start (``DGraspConfig.start_pose``), with its reset noise."""
        cfg, ref = self.config, self.reference
        centre = ref.object_pos + frames.rotation(ref.object_quat).apply(self.asset.visual.bounds.mean(axis=0))
        return task.start_pose(cfg.start_pose, ref, centre, self.limits, rng, cfg.reset_noise_pos,
                               cfg.reset_noise_rot, float(cfg.reset_lift), cfg.start_distance)

    def before_step(self, action) -> None:
        """Check ``action`` (51,) (ValueError: wrong shape, NaN or inf), switch to the motion phase
        when its step has come, and set the hand's PD targets."""
        a = check_action(action)
        if self.motion and self._steps == self.config.grasp_steps:
            self._start_motion()
        if self._base_controller is not None:  # the action is a residual on the controller's
            a = a + self._base_controller(self)
        self._views.ctrl[self._actuators] = self._targets(a)

    def after_step(self, stable: bool) -> tuple[np.ndarray, float, bool, dict]:
        """After the physics step (``stable``: SimCore.step's result): (observation, reward, done,
        info). done: the episode's last step (``episode_steps``) or a blow-up, after which the
        observation is the last valid one, the reward 0 and ``info["sim_unstable"]`` True."""
        self._steps += 1
        if not stable:  # MuJoCo has reset the data; the next reset starts clean
            self._unstable = True
            return self.observation, 0.0, True, self._info(None)
        state = self._state()
        errors = task.goal_errors(state, self.goal)  # shared by the reward and Φ
        terms = task.reward_terms_unchecked(state, self.goal, self.asset.mass, imitation.IMPULSE_CAP_PER_KG, errors)
        total, weighted = task.reward_unchecked(terms, self._weights)
        self.observation = self._observe(state, errors)
        done = self.episode_steps is not None and self._steps >= self.episode_steps
        if self.motion:
            if self.phase == "motion" and self._steps > self.config.grasp_steps:
                self._record()
            if done:
                self._metrics = self._episode_metrics()
        return self.observation, total, done, self._info(state, weighted, errors.touching, terms[_CONTACT_TERM])

    # ------------------------------------------------------------------ actions and the motion phase

    def _targets(self, a: np.ndarray) -> np.ndarray:
        """(51,) PD targets: residuals on the current joints, the wrist position biased by wrist
        guidance (the label wrist carried by the current object pose) when enabled; in the motion
        phase the wrist's from the motion module."""
        if self.phase == "motion" and not self.flat:
            return self._motion_targets(a)
        if self._hold is not None:
            return self._hold.copy()
        wrist = None
        if self.wrist_guidance:
            wrist = task.wrist_guidance_target_unchecked(self.goal.wrist_pos, self._object_xpos, self._object_xmat)
        # the checks of task.pd_targets are before_step's
        return task.pd_targets_unchecked(a, task.action_base_unchecked(self._views.qpos[self._joints], wrist),
                                         self._lower, self._upper, task.ACTION_SCALE, self.action_bound)

    def _motion_targets(self, a: np.ndarray) -> np.ndarray:
        """(51,) PD targets of the motion phase: the wrist's T_pd = T_h + β ΔT_o (rate-limited Euler
        angles), the fingers' residuals (or the hold pose, or the frozen grasp)."""
        v, palm, body = self._views, self._hand.palm_body, self._body
        q = v.qpos[self._joints]
        wrist = task.motion_wrist_targets(v.xpos[palm], v.xquat[palm], v.xpos[body], v.xquat[body], self.goal_pos,
                                          self.goal_quat, self._steps - self.config.grasp_steps, q[3:6])
        targets = (self._hold.copy() if self._hold is not None
                   else task.pd_targets_unchecked(a, task.action_base_unchecked(q, wrist), self._lower, self._upper,
                                                  task.ACTION_SCALE, self.action_bound))
        targets[:6] = np.clip(wrist, self.limits[:6, 0], self.limits[:6, 1])  # the module, not the policy
        if self._frozen is not None:
            targets[6:] = self._frozen
        return targets

    def _start_motion(self) -> None:
        """The phase switch: the table drops away (as in the thesis evaluation) and the track
        starts; the wrist gets the motion gain and the feed-forward lift (not with Flat-RL);
        static_grasp freezes the fingers where they are."""
        model, data, hand = self.scene.model, self.scene.data, self._hand
        self.phase = "motion"
        self.scene.remove_table()
        self._record()
        if not self.flat:
            kp, wrist = self.config.motion_wrist_kp, hand.actuators[:3]
            self.sim.keep("actuator_gainprm", wrist)
            self.sim.keep("actuator_biasprm", wrist)
            set_pd_gains(model, wrist, kp, critical_damping(model, hand, kp))
            data.xfrc_applied[hand.palm_body, 2] = task.FEED_FORWARD_PER_KG * self.asset.mass
        if self.config.static_grasp:
            self._frozen = data.qpos[hand.qpos[6:]].copy()

    def _record(self) -> None:
        """Add the object's position in the palm frame and its height to the track."""
        v, palm, body = self._views, self._hand.palm_body, self._body
        self._track.append(frames.to_local(v.xpos[body], v.xpos[palm], v.xquat[palm]))
        self._heights.append(float(v.xpos[body, 2]))
        if self._held and len(self._track) > 1:  # a step fails on its own against the first: test the new one
            first_and_new = np.array([self._track[0], self._track[-1]])
            self._held = metrics.failure_step(first_and_new, np.array([self._heights[0], self._heights[-1]])) is None

    def _episode_metrics(self) -> dict[str, float]:
        """The motion episode's success, SimDist [mm/s], MPE [m] and geodesic error [rad]."""
        track, heights, dt, window = np.array(self._track), np.array(self._heights), self.sim.dt, self.config.window_s
        pos, quat = self._views.xpos[self._body], self._views.xquat[self._body]
        return {"success": float(metrics.success(track, dt, heights, window)),
                "sim_dist": metrics.sim_dist(track, dt, heights, window),
                "mpe": metrics.mpe(pos, self.goal_pos), "geodesic": metrics.geodesic(quat, self.goal_quat)}

    # ------------------------------------------------------------------ state, observation, info

    def _state(self) -> task.DGraspState:
        """The current simulation state (:meth:`HandReader.state`: fresh copies, unchecked)."""
        return self._reader.state()

    def _observe(self, state: task.DGraspState, errors: task.GoalErrors | None = None) -> np.ndarray:
        """float32 (observation_size,): Φ (goal blocks zeroed without the goal space) or the raw
        state, and Flat-RL's goal."""
        if self.config.features == "raw":
            obs = task.raw_features(state)
        else:
            obs = task.dgrasp_features_unchecked(state, self.goal, self._object_start, self.scene.table.top_z,
                                                 errors or task.goal_errors(state, self.goal))
            if not self.config.goal_space:
                obs[_GOAL_FEATURES] = 0.0
        if self.flat:
            obs = np.concatenate([obs, task.flat_goal_features(state, self.goal_pos, self.goal_quat)])
        return obs

    def _info(self, state: task.DGraspState | None, weighted: dict | None = None,
              achieved: np.ndarray | None = None, ratio: float | None = None) -> dict:
        """The step's ``info`` (``state`` None after a blow-up). ``achieved`` (the links touching
        the object) and ``ratio`` (matched / target contacts, the unweighted r_c): this step's, if
        already known. With motion: the phase, the goal and, at the last step, the metrics."""
        target = self.goal.target_contacts
        if achieved is None:
            achieved = np.zeros(N_CONTACT_LINKS, bool) if state is None else state.link_forces > 0
        if ratio is None:
            ratio = imitation.contact_reward(target, achieved.astype(float))
        info = {
            **(weighted or {f"reward_{name}": 0.0 for name in task.REWARD_TERMS}),
            "achieved_contacts": achieved, "target_contacts": target.copy(), "contact_ratio": ratio,
            # grasp phase: the thumb and at least half of the target links touch the object
            "is_success": task.grasp_success(achieved, ratio),
            "phase": self.phase, "object_name": self.asset.name, "sim_unstable": self._unstable,
        }
        if self.motion:
            info["goal_pos"], info["goal_quat"] = self.goal_pos.copy(), self.goal_quat.copy()
            info.update(self._metrics)
            if self.phase == "motion":  # held so far; at the end, the window's success
                info["is_success"] = bool(self._metrics["success"] == 1.0) if self._metrics else self._held
        return info

    # ------------------------------------------------------------------ read-only accessors

    @property
    def hand(self) -> HandIndex:
        """The hand's index arrays in the current model (qpos / dof addresses, actuators, sites)."""
        return self._hand

    @property
    def object_body(self) -> int:
        """Body id of the episode's object in the current model."""
        return self._body

    @property
    def steps(self) -> int:
        """Control steps since the last reset."""
        return self._steps

    def hand_qpos(self) -> np.ndarray:
        """(51,) the hand's joint vector now (wrist position, wrist XYZ Euler angles, fingers)."""
        return self._views.qpos[self._joints].copy()

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's world position (3,) and wxyz quaternion (4,) now."""
        return self._views.xpos[self._body].copy(), self._views.xquat[self._body].copy()

    def state(self) -> task.DGraspState:
        """The simulation state the features and rewards are computed from (copies)."""
        return self._state()

    @property
    def object_track(self) -> np.ndarray:
        """(T, 3) the object's position in the palm frame at each control step since the table was
        removed (the removal instant first), what success and SimDist are computed from."""
        return np.array(self._track).reshape(-1, 3)
