"""``HOI/DGrasp-v0``: the grasping phase of D-Grasp (SPEC §1) as a Gymnasium environment.

One hand (right by default) and one rigid object resting on the table. Each episode picks a grasp
reference (label) and starts the hand a fixed distance behind the label's wrist pose, fingers open,
with reset noise. The policy outputs residual PD targets (51, in [-action_bound, action_bound],
default [-1, 1], scaled per SPEC) on the current joint angles; with wrist guidance the wrist-position
bias is the label wrist position carried by the current object pose. Observation: the feature layer Φ (279, float32) or the raw state.
Reward: w_x r_x + w_q r_q + w_c r_c + w_i r_i + regularisers, each term in ``info`` as ``reward_*``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from hoi_gym import checks, frames, metrics
from hoi_gym.grasps import GraspReference, load_reference_set
from hoi_gym.synthesis import generate
from hoi_gym.hand import HAND_DOF, N_CONTACT_LINKS, SIDES, joint_limits
from hoi_gym.objects import ObjectAsset, load_object
from hoi_gym.envs.base import RENDER_MODES, SimCore
from hoi_gym.sim import TIMESTEP, HandIndex, contact_pair_links, hand_object_scene, link_contacts
from hoi_gym.sim import collision
from hoi_gym.sim.objects import OBJECT_INERTIAS
from hoi_gym.sim.parts import TABLE_HEIGHT
from hoi_gym.tasks import dgrasp as task
from hoi_gym.tasks import imitation

FRAME_SKIP = 13  # control every 13 sim steps, about 30 ms (34.6 Hz)
EPISODE_STEPS = 195
GRASP_STEPS = 60  # the motion env's grasping phase: the table drops away at step 61 (SPEC §1)

_LINEAR_FIRST = np.array([3, 4, 5, 0, 1, 2])  # mj_objectVelocity's (angular, linear) -> (linear, angular)
_CONTACT_TERM = task.REWARD_TERMS.index("contact")  # r_c's place in the reward terms
# the feature-layer entries the "w/o goal space" ablation zeroes: the goals G and what depends on them
_GOAL_FEATURES = np.concatenate([np.arange(task.FEATURE_LAYOUT[b].start, task.FEATURE_LAYOUT[b].stop) for b in
                                 ("keypoint_goal", "pose_goal", "target_contacts", "matched_contacts")])


class _DataViews(NamedTuple):
    """Views into one MjData's buffers, fetched once (each MjData attribute access makes a new
    array; the buffers live as long as the MjData)."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    xpos: np.ndarray
    xquat: np.ndarray
    xmat: np.ndarray
    site_xpos: np.ndarray

    @classmethod
    def of(cls, data: mujoco.MjData) -> _DataViews:
        return cls(data.qpos, data.qvel, data.ctrl, data.xpos, data.xquat, data.xmat, data.site_xpos)


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as the equal slice when its ids are consecutive (indexing with it makes a view,
    far cheaper than the array's copy), else ``index`` itself."""
    start = int(index[0]) if len(index) else 0
    stop = start + len(index)
    return slice(start, stop) if np.array_equal(index, np.arange(start, stop)) else index


@dataclass(frozen=True)
class DGraspConfig:
    """Every option of the D-Grasp envs with its SPEC default: the family's one typed config.

    ``HOI/DGrasp-v0`` (:class:`DGraspEnv`) takes the fields but the motion env's (those from
    ``grasp_steps`` on); ``HOI/DGraspMotion-v0`` (:class:`~hoi_gym.envs.dgrasp_motion.DGraspMotionEnv`)
    takes all but ``episode_steps``. Either env takes them as kwargs (``gym.make(id, side="left")``)
    or from a config (``DGraspEnv.from_config(cfg)``) and checks them once, with :meth:`validate`.

    start_pose 'pregrasp' starts at the reference's ``start_qpos`` (D-Grasp's ``qpos_reset``; a
    reference without one gets :func:`hoi_gym.grasps.pregrasp.median_pregrasp`) with the reference's
    reset noise: wrist x, y ±reset_noise_pos, z +reset_lift, ±reset_noise_rot on all 48 angles,
    fingers included; 'open', the earlier start, the open hand start_distance behind the label wrist
    (along object -> wrist), noise on the wrist x, y and Euler angles only. label_start_prob is
    reference state initialization, a training curriculum not in the reference. action_bound: the
    reference does not bound the network output (only the PD targets are clipped to the joint
    limits); the default 1 keeps Gymnasium's normalized convention, which caps a residual at one
    scale unit per step (the wrist at 1 mm from its guidance target, a finger at 0.015 rad past its
    current angle). episode_steps: ``gym.make("HOI/DGrasp-v0")`` passes None, so that its TimeLimit
    (195, or gym.make's ``max_episode_steps``) ends the episodes.
    """

    side: str = "right"                    # hand: 'right' or 'left'
    collection: str = "ycb"                # bundled reference set the episodes draw from (unless references are given)
    split: str = "train"                   # its split: 'train', 'test' or 'all'
    features: str = "dgrasp"               # observation: 'dgrasp' (Φ, 279) or 'raw' (the state, 138: w/o feature layer)
    goal_space: bool = True                # goal blocks of Φ (false: zeroed, the w/o goal-space ablation)
    contact_reward: bool = True            # contact reward r_c and the impulse term (false: dropped, the ablation)
    wrist_guidance: bool = True            # wrist PD target biased toward the label (false: the ablation)
    reward_weights: task.RewardWeights = task.RewardWeights()  # weights of the reward terms
    start_pose: str = "pregrasp"           # episode start: the reference's pre-grasp ('pregrasp') or the open hand ('open')
    start_distance: float = 0.1            # 'open' start: the hand this far behind the label wrist [m]
    reset_noise_pos: float = 0.02          # reset noise on the wrist x, y: uniform in ± this [m]
    reset_noise_rot: float = 0.05          # reset noise on the angles (pregrasp: all 48; open: the wrist's): ± this [rad]
    reset_lift: float = task.RESET_LIFT    # 'pregrasp' start: the wrist this much higher [m]
    label_start_prob: float = 0.0          # curriculum: fraction of episodes starting at the label, no noise (0: reference)
    action_bound: float = 1.0              # action space [-b, b]^51; the reference leaves the network output unbounded
    object_inertia: str = "real"           # object inertia: the mesh's ('real') or the reference's identity ('unit')
    frame_skip: int = FRAME_SKIP           # simulation steps per control step (13: about 30 ms)
    episode_steps: int | None = EPISODE_STEPS  # grasp env: truncate after this many steps (none: no limit of its own)
    width: int = 480                       # rgb_array frame width [px]
    height: int = 360                      # rgb_array frame height [px]
    grasp_steps: int = GRASP_STEPS         # motion env: control steps of the grasping phase before the table drops
    window_s: float = metrics.WINDOW_S     # motion env: the object must be held this long after the table drops [s]
    goal_range: str = "easy"               # motion env: the SPEC's random goal set, 'easy' or 'hard'
    flat: bool = False                     # motion env: Flat-RL, the policy drives the wrist throughout (no motion module)
    static_grasp: bool = False             # motion env: fingers frozen at the phase switch
    motion_wrist_kp: float = task.MOTION_WRIST_KP  # motion env: wrist translation gain during motion synthesis

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """Raise ValueError / TypeError naming the first field outside its domain as ``spell(field)``
        (default: the field's name; the ``hoi`` CLI passes its flag). collection and split are
        checked where the references are loaded (not at all when the env is given references)."""
        checks.check_choice(spell("side"), self.side, SIDES)
        checks.check_choice(spell("features"), self.features, ("dgrasp", "raw"))
        for name in ("goal_space", "contact_reward", "wrist_guidance", "flat", "static_grasp"):
            checks.check_bool(spell(name), getattr(self, name))
        if not isinstance(self.reward_weights, task.RewardWeights):
            raise TypeError(f"{spell('reward_weights')} must be a hoi_gym.tasks.dgrasp.RewardWeights, e.g. "
                            f"RewardWeights(position=2.0), got {type(self.reward_weights).__name__}")
        for name, weight in vars(self.reward_weights).items():  # the terms carry their signs (penalties <= 0)
            checks.check_non_negative(spell(f"reward_weights.{name}"), weight)
        checks.check_choice(spell("start_pose"), self.start_pose, task.START_POSES)
        for name in ("start_distance", "reset_noise_pos", "reset_noise_rot", "reset_lift"):
            checks.check_non_negative(spell(name), getattr(self, name))
        checks.check_in_range(spell("label_start_prob"), self.label_start_prob, 0.0, 1.0)
        checks.check_positive(spell("action_bound"), self.action_bound)
        checks.check_choice(spell("object_inertia"), self.object_inertia, OBJECT_INERTIAS)
        for name in ("frame_skip", "width", "height"):
            checks.check_int(spell(name), getattr(self, name), 1)
        if self.episode_steps is not None:
            checks.check_int(spell("episode_steps"), self.episode_steps, 1)
        checks.check_int(spell("grasp_steps"), self.grasp_steps, 0)
        checks.check_positive(spell("window_s"), self.window_s)
        checks.check_choice(spell("goal_range"), self.goal_range, tuple(task.GOAL_RANGES))
        checks.check_positive(spell("motion_wrist_kp"), self.motion_wrist_kp)
        if self.flat and self.static_grasp:
            raise ValueError(f"{spell('flat')}=True has no motion synthesis phase to freeze the fingers in "
                             f"({spell('static_grasp')}=True)")

    def policy_kwargs(self) -> dict:
        """The options a policy trained with this config depends on (what it observes, what its
        actions do, the physics it acts in): an evaluation of the policy keeps them. The others are
        the episode protocol (start, noise, length, goals) and the reward, the evaluation's own."""
        return {name: getattr(self, name) for name in _POLICY_KWARGS}


MOTION_KWARGS = ("grasp_steps", "window_s", "goal_range", "flat", "static_grasp", "motion_wrist_kp")  # motion env only
_POLICY_KWARGS = ("features", "goal_space", "wrist_guidance", "action_bound", "object_inertia", "frame_skip")


class DGraspEnv(gym.Env, EzPickle):
    """D-Grasp grasping phase. See the module docstring.

    kwargs: the fields of :class:`DGraspConfig` but the motion env's (``KWARGS``), checked at
    construction (ValueError / TypeError naming them), plus ``references`` (a list of
    GraspReference, instead of the bundled set of collection / split) and ``render_mode``.
    """

    KWARGS = tuple(f.name for f in fields(DGraspConfig) if f.name not in MOTION_KWARGS)  # the config fields it takes
    RESET_OPTIONS = ("reference", "object", "start_qpos", "hold_pose")  # the keys reset() accepts

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / (TIMESTEP * FRAME_SKIP))}

    def __init__(self, *, references: list[GraspReference] | None = None, render_mode: str | None = None,
                 **kwargs):
        EzPickle.__init__(self, references=references, render_mode=render_mode, **kwargs)
        self.config = config = self._config(kwargs)
        self.start_pose, self.reset_lift, self.object_inertia = (
            config.start_pose, float(config.reset_lift), config.object_inertia)
        if references is not None:
            references = checks.check_instances("references", references, GraspReference)
        self.label_start_prob, self.action_bound = config.label_start_prob, float(config.action_bound)
        self.episode_steps = config.episode_steps
        self.sim = SimCore(config.frame_skip, render_mode, (config.width, config.height))  # checks render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (TIMESTEP * config.frame_skip))}
        self.side, self.features, self.goal_space = config.side, config.features, config.goal_space
        self.wrist_guidance, self.frame_skip = config.wrist_guidance, config.frame_skip
        self.start_distance, self.reset_noise_pos, self.reset_noise_rot = (
            config.start_distance, config.reset_noise_pos, config.reset_noise_rot)
        weights = config.reward_weights
        if not config.contact_reward:
            weights = task.RewardWeights(**{**vars(weights), "contact": 0.0, "impulse": 0.0})
        self.reward_weights, self._weights = weights, task.weight_values(weights)
        self.references = (list(references) if references is not None
                           else load_reference_set(config.collection, config.side, config.split))
        if not self.references:
            raise ValueError("DGraspEnv: no grasp references to draw episodes from")
        for ref in self.references:
            self._check_side(ref)
        self.render_mode = render_mode
        self._assets: dict[str, ObjectAsset] = {}
        self._limits = joint_limits(config.side)
        self._lower, self._upper = self._limits.T.copy()
        dim = task.FEATURE_DIM if config.features == "dgrasp" else task.RAW_DIM
        big = np.finfo(np.float32).max  # every finite float32: Φ is unnormalized (SPEC), but never inf
        self.observation_space = spaces.Box(-big, big, (dim,), np.float32)
        self.action_space = spaces.Box(-self.action_bound, self.action_bound, (HAND_DOF,), np.float32)
        self._load(self.references[0], self.references[0].object_name)
        for name, size, buffer in (("width", config.width, self.model.vis.global_.offwidth),
                                   ("height", config.height, self.model.vis.global_.offheight)):
            if size > buffer:
                raise ValueError(f"{name} must be <= {buffer} (the scene's offscreen buffer), got {size}")

    @classmethod
    def _config(cls, kwargs: dict) -> DGraspConfig:
        """``kwargs`` as a checked DGraspConfig (TypeError for one this env does not take)."""
        checks.check_keywords(cls.__name__, kwargs, ("references", "render_mode", *cls.KWARGS))
        config = DGraspConfig(**kwargs)
        config.validate()
        return config

    @classmethod
    def config_kwargs(cls, config: DGraspConfig) -> dict:
        """The kwargs of this env that ``config`` sets (its fields in ``KWARGS``), e.g. for gym.make."""
        if not isinstance(config, DGraspConfig):
            raise TypeError(f"config must be a DGraspConfig, got {type(config).__name__}")
        return {name: getattr(config, name) for name in cls.KWARGS}

    @classmethod
    def from_config(cls, config: DGraspConfig, *, references: list[GraspReference] | None = None,
                    render_mode: str | None = None):
        """The env ``config`` describes (the same as passing its fields as kwargs)."""
        return cls(references=references, render_mode=render_mode, **cls.config_kwargs(config))

    # ------------------------------------------------------------------ scene handling

    def _check_side(self, ref: GraspReference) -> None:
        if ref.side != self.side:
            raise ValueError(f"grasp reference for the {ref.side} hand given to a {self.side}-hand env")

    def _asset(self, obj: str | ObjectAsset) -> ObjectAsset:
        if isinstance(obj, ObjectAsset):
            self._assets[obj.name] = obj
            return obj
        if obj not in self._assets:
            self._assets[obj] = load_object(obj)
        return self._assets[obj]

    def _load(self, ref: GraspReference, obj: str | ObjectAsset) -> None:
        """Make the scene of ``ref``'s object current (built once per object, then reused)."""
        asset = self._asset(obj)
        # a new asset under a known name gets its own scene
        scene = self.sim.use(asset.name, asset, lambda: hand_object_scene(
            hands=(self.side,), objects=[asset], table_height=TABLE_HEIGHT,
            object_poses=[(ref.object_pos, ref.object_quat)], timestep=TIMESTEP, object_inertia=self.object_inertia))
        self.scene, self.asset, self.reference = scene, asset, ref
        self.model, self.data = scene.model, scene.data
        self._opt, self._views = self.model.opt, _DataViews.of(self.data)
        self._hand = scene.hands[self.side]
        self._body = scene.object_body_id(asset.name)
        # live views of the object's position and rotation matrix (MuJoCo's xmat: mju_quat2Mat of xquat)
        self._object_xpos = self._views.xpos[self._body]
        self._object_xmat = self._views.xmat[self._body].reshape(3, 3)
        self._frame_bodies = np.array([self._hand.palm_body, self._body])  # palm, object
        self._joints, self._finger_dof, self._actuators = (
            _as_slice(self._hand.qpos), _as_slice(self._hand.dof[6:]), _as_slice(self._hand.actuators))
        self._velocity = np.empty((2, 6))  # mj_objectVelocity's output for the palm and the object
        self._velocity_rows = tuple(zip(self._velocity, self._frame_bodies.tolist()))
        self._pair_links = contact_pair_links(self.model, self._hand, self._body)
        self._table_geom = scene.table.geom
        self._free_qpos = self.model.jnt_qposadr[self.model.body_jntadr[self._body]]
        self.goal = task.DGraspGoal.from_reference(ref)

    @property
    def dt(self) -> float:
        return self.sim.dt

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

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """options: 'reference' (GraspReference or index into the env's references), 'object'
        (name or ObjectAsset; with no reference, one is drawn from the references of that object or
        synthesized), 'start_qpos' (51,) to start the hand there (no noise), 'hold_pose' (51,): PD
        targets fixed there and actions ignored (the Label+PD baseline holds the label this way).
        Another key, a bool or out-of-range index, a non-finite or wrong-shaped pose raise
        ValueError / TypeError before anything changes."""
        options = self._check_options(options)
        super().reset(seed=seed)
        self.sim.restore()  # model fields the last episode changed
        ref, obj = self._choose(options)
        self._load(ref, obj)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._free_qpos:self._free_qpos + 7] = np.concatenate([ref.object_pos, ref.object_quat])
        if ref.quality.get("table", 1.0) == 0:  # a label without support: the table carries the object, not the hand
            self.sim.keep("geom_contype", self._table_geom)
            self.sim.keep("geom_conaffinity", self._table_geom)
            collision.set_bits(m, self._table_geom, collision.TABLE_WITHOUT_HANDS)
        start = options.get("start_qpos")
        # the draw only when the curriculum is on, so label_start_prob=0 keeps the reference's RNG stream
        if start is None and self.label_start_prob > 0 and self.np_random.uniform() < self.label_start_prob:
            start = ref.qpos
        start = self._start_pose(ref) if start is None else np.asarray(start, dtype=np.float64)
        self.scene.set_hand_qpos(self.side, start)
        self._object_start = d.xpos[self._body].copy()
        self._unstable, self._steps = False, 0
        hold = options.get("hold_pose")
        self._hold = None if hold is None else np.clip(np.asarray(hold, dtype=np.float64), *self._limits.T)
        if self._hold is not None and self._hold.shape != (HAND_DOF,):
            raise ValueError(f"options['hold_pose']: expected shape ({HAND_DOF},), got {self._hold.shape}")
        state = self._state()
        self._last_obs = self._observe(state)
        self._show()
        return self._last_obs, self._info(state)

    def _check_options(self, options) -> dict:
        """``options`` of reset(), checked (see reset), as a new dict."""
        options = checks.check_options("options", options, self.RESET_OPTIONS)
        ref = options.get("reference")
        if ref is not None and not isinstance(ref, GraspReference):
            options["reference"] = checks.check_index("options['reference']", ref, len(self.references),
                                                      "a GraspReference")
        if options.get("object") is not None:
            options["object"] = checks.check_object("options['object']", options["object"], ObjectAsset)
        for key in ("start_qpos", "hold_pose"):
            if options.get(key) is not None:
                options[key] = checks.check_array(f"options[{key!r}]", options[key], (HAND_DOF,))
        return options

    def _choose(self, options: dict) -> tuple[GraspReference, str | ObjectAsset]:
        ref, obj = options.get("reference"), options.get("object")
        if isinstance(ref, (int, np.integer)):
            if not 0 <= ref < len(self.references):
                raise ValueError(f"reference index {ref} out of range [0, {len(self.references)})")
            ref = self.references[int(ref)]
        if ref is not None and not isinstance(ref, GraspReference):
            raise ValueError(f"options['reference'] must be a GraspReference or an index, got {type(ref).__name__}")
        name = obj.name if isinstance(obj, ObjectAsset) else obj
        if ref is not None:
            self._check_side(ref)
            if name is not None and ref.object_name != name:
                raise ValueError(f"grasp reference is for {ref.object_name!r}, not for the chosen object {name!r}")
            return ref, obj if obj is not None else ref.object_name
        pool = [r for r in self.references if name is None or r.object_name == name]
        if not pool:  # an object without references: synthesize one, kept for later episodes
            seed = int(self.np_random.integers(2**31))
            pool = generate(self._asset(obj), side=self.side, n=1, seed=seed)
            if not pool:  # the generator's ShortfallWarning has said why
                raise RuntimeError(f"no grasp reference on {name!r}: the generator found none on the table; "
                                   "pass options['reference'] (e.g. one of generate(obj, config=GeneratorConfig(table=False)))")
            self.references += pool
        ref = pool[int(self.np_random.integers(len(pool)))]
        return ref, obj if obj is not None else ref.object_name

    def _start_pose(self, ref: GraspReference) -> np.ndarray:
        """The episode's start (see ``start_pose`` in the class docstring), with its reset noise."""
        centre = ref.object_pos + frames.rotation(ref.object_quat).apply(self.asset.visual.bounds.mean(axis=0))
        return task.start_pose(self.start_pose, ref, centre, self._limits, self.np_random, self.reset_noise_pos,
                               self.reset_noise_rot, self.reset_lift, self.start_distance)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (HAND_DOF,):
            raise ValueError(f"action: expected shape ({HAND_DOF},), got {a.shape}")
        if not task.all_finite(a):
            raise ValueError("action: contains NaN or inf")
        self._before_step()
        self._views.ctrl[self._actuators] = self._targets(a)
        stable = self.sim.step()
        self._steps += 1
        if not stable:
            # physics blew up (MuJoCo resets the data when it does): end the episode, keep the
            # last valid observation; the next reset() starts clean
            self._unstable = True
            info = self._info(None)
            self._after_step(None, info)
            self._show()
            return self._last_obs, 0.0, False, True, info
        state = self._state()
        errors = task.goal_errors(state, self.goal)  # shared by the reward and Φ
        terms = task.reward_terms_unchecked(state, self.goal, self.asset.mass, imitation.IMPULSE_CAP_PER_KG, errors)
        total, weighted = task.reward_unchecked(terms, self._weights)
        self._last_obs = self._observe(state, errors)
        info = self._info(state, weighted, errors.touching, terms[_CONTACT_TERM])
        truncated = self._after_step(state, info)
        self._show()
        return self._last_obs, total, False, truncated, info

    def _after_step(self, state: task.DGraspState | None, info: dict) -> bool:
        """Hook after every step (``state`` None after a blow-up); may add to ``info``; returns
        whether to truncate (here: after ``episode_steps``)."""
        return self.episode_steps is not None and self._steps >= self.episode_steps

    def _before_step(self) -> None:
        """Hook before the PD targets are set (phase switches in subclasses)."""

    def _targets(self, a: np.ndarray) -> np.ndarray:
        """(51,) PD targets: residuals on the current joints, the wrist position biased by wrist
        guidance (the label wrist carried by the current object pose) when enabled."""
        if self._hold is not None:
            return self._hold.copy()
        wrist = None
        if self.wrist_guidance:
            wrist = task.wrist_guidance_target_unchecked(self.goal.wrist_pos, self._object_xpos, self._object_xmat)
        # the checks of task.pd_targets are step()'s
        return task.pd_targets_unchecked(a, task.action_base_unchecked(self._views.qpos[self._joints], wrist), self._lower,
                                self._upper, task.ACTION_SCALE, self.action_bound)

    # ------------------------------------------------------------------ state, observation, info

    def _state(self) -> task.DGraspState:
        """The current simulation state; every array a fresh copy (``take``: numpy's cheaper path
        for rows), none checked."""
        m, d, v, bodies = self.model, self.data, self._views, self._frame_bodies
        for row, body in self._velocity_rows:  # world-oriented velocity at the body frame origin
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, row, 0)
        vel = self._velocity.take(_LINEAR_FIRST, axis=1)
        pos, quat = v.xpos.take(bodies, axis=0), v.xquat.take(bodies, axis=0)
        rot = v.xmat.take(bodies, axis=0).reshape(2, 3, 3)  # mju_quat2Mat of xquat
        _, forces = link_contacts(m, d, self._pair_links)
        return task.DGraspState.trusted(
            qpos=v.qpos[self._joints].copy(), wrist_vel=vel[0], finger_vel=v.qvel[self._finger_dof].copy(),
            wrist_pos=pos[0], wrist_quat=quat[0], object_pos=pos[1], object_quat=quat[1], object_vel=vel[1],
            wrist_rot=rot[0], object_rot=rot[1],
            # RaiSim reports contact impulses: force x sim step, so the cap lambda m_o keeps its scale
            link_forces=forces * self._opt.timestep,
            keypoints=v.site_xpos.take(self._hand.keypoint_sites, axis=0),
        )

    def _observe(self, state: task.DGraspState, errors: task.GoalErrors | None = None) -> np.ndarray:
        if self.features == "raw":
            return task.raw_features(state)
        obs = task.dgrasp_features_unchecked(state, self.goal, self._object_start, self.scene.table.top_z,
                                    errors or task.goal_errors(state, self.goal))
        if not self.goal_space:
            obs[_GOAL_FEATURES] = 0.0
        return obs

    def _info(self, state: task.DGraspState | None, weighted: dict | None = None,
              achieved: np.ndarray | None = None, ratio: float | None = None) -> dict:
        """``achieved`` (the links touching the object) and ``ratio`` (matched / target contacts,
        the unweighted r_c): this step's, if already known."""
        target = self.goal.target_contacts
        if achieved is None:
            achieved = np.zeros(N_CONTACT_LINKS, bool) if state is None else state.link_forces > 0
        if ratio is None:
            ratio = imitation.contact_reward(target, achieved.astype(float))
        return {
            **(weighted or {f"reward_{name}": 0.0 for name in task.REWARD_TERMS}),
            "achieved_contacts": achieved, "target_contacts": target.copy(), "contact_ratio": ratio,
            # grasp phase: the thumb and at least half of the target links touch the object
            "is_success": task.grasp_success(achieved, ratio),
            "phase": "grasp", "object_name": self.asset.name, "sim_unstable": self._unstable,
        }

    # ------------------------------------------------------------------ rendering

    def render(self):
        """rgb_array: (height, width, 3) uint8 of the current state; human: update the viewer window
        (done after every reset and step, as Gymnasium's human mode does); None without a mode."""
        centre = self.data.xpos[self._body] + np.array([0.0, 0.0, self.asset.height / 2])
        return self.sim.render(lookat=centre, distance=0.55, azimuth=150.0, elevation=-25.0)

    def _show(self) -> None:
        if self.render_mode == "human":
            self.render()

    def close(self):
        if hasattr(self, "sim"):  # a constructor that failed early has none
            self.sim.close()
