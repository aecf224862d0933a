"""``HOI/DGrasp-v0``: the grasping phase of D-Grasp (SPEC §1) as a Gymnasium environment.

One hand (right by default) and one rigid object resting on the table. Each episode picks a grasp
reference (label) and starts the hand a fixed distance behind the label's wrist pose, fingers open,
with reset noise. The policy outputs residual PD targets (51, in [-action_bound, action_bound],
default [-1, 1], scaled per SPEC) on the current joint angles; with wrist guidance the wrist-position
bias is the label wrist position carried by the current object pose. Observation: the feature layer Φ (279, float32) or the raw state.
Reward: w_x r_x + w_q r_q + w_c r_c + w_i r_i + regularisers, each term in ``info`` as ``reward_*``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from hoi_gym import frames
from hoi_gym import checks
from hoi_gym.grasps import GraspReference, generate, load_reference_set, pregrasp
from hoi_gym.hand import HAND_DOF, SIDES, joint_limits, open_pose
from hoi_gym.objects import ObjectAsset, load_object
from hoi_gym.sim import TIMESTEP, HumanViewer, SceneRenderer, has_display, build_scene, contact_pair_links, link_contacts
from hoi_gym.sim.objects import OBJECT_INERTIAS
from hoi_gym.sim.scene import TABLE_HEIGHT
from hoi_gym.tasks import dgrasp as task

FRAME_SKIP = 13  # control every 13 sim steps, about 30 ms (34.6 Hz)
EPISODE_STEPS = 195
# Collision bits of the table when a label has no notion of support: it keeps colliding with
# objects (bit 0) but not with either hand (hands are contype 2 / 4, see hoi_gym.hand.builder).
TABLE_NO_HAND = (8, 1)
TABLE_DEFAULT = (1, 1)
START_POSES = ("pregrasp", "open")
RESET_LIFT = 0.01  # the reference runner's constant +1 cm on the start wrist z [m]


# MuJoCo's warnings for NaN / huge qpos, qvel and qacc (consecutive in mjtWarning)
_BAD = slice(int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQACC) + 1)
assert _BAD.stop - _BAD.start == 3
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
    bad_warnings: np.ndarray  # how often MuJoCo flagged each of the _BAD warnings

    @classmethod
    def of(cls, data: mujoco.MjData) -> _DataViews:
        return cls(data.qpos, data.qvel, data.ctrl, data.xpos, data.xquat, data.xmat, data.site_xpos,
                   data.warning.number[_BAD])


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as the equal slice when its ids are consecutive (indexing with it makes a view,
    far cheaper than the array's copy), else ``index`` itself."""
    start = int(index[0]) if len(index) else 0
    stop = start + len(index)
    return slice(start, stop) if np.array_equal(index, np.arange(start, stop)) else index


def _check_kwargs(side, features, goal_space, contact_reward, wrist_guidance, reward_weights, start_distance,
                  reset_noise_pos, reset_noise_rot, frame_skip, width, height, label_start_prob, action_bound,
                  episode_steps) -> None:
    """The domain checks of DGraspEnv's kwargs (render_mode, collection / split and references
    are checked where they are used)."""
    checks.check_choice("side", side, SIDES)
    checks.check_choice("features", features, ("dgrasp", "raw"))
    for name, flag in (("goal_space", goal_space), ("contact_reward", contact_reward),
                       ("wrist_guidance", wrist_guidance)):
        checks.check_bool(name, flag)
    if reward_weights is not None:
        if not isinstance(reward_weights, task.RewardWeights):
            raise TypeError(f"reward_weights must be a hoi_gym.tasks.dgrasp.RewardWeights, e.g. "
                            f"RewardWeights(position=2.0), got {type(reward_weights).__name__}")
        for name, weight in vars(reward_weights).items():  # the terms carry their signs (penalties <= 0)
            checks.check_non_negative(f"reward_weights.{name}", weight)
    checks.check_non_negative("start_distance", start_distance)
    checks.check_non_negative("reset_noise_pos", reset_noise_pos)
    checks.check_non_negative("reset_noise_rot", reset_noise_rot)
    checks.check_int("frame_skip", frame_skip, 1)
    checks.check_int("width", width, 1)
    checks.check_int("height", height, 1)
    checks.check_in_range("label_start_prob", label_start_prob, 0.0, 1.0)
    checks.check_positive("action_bound", action_bound)
    if episode_steps is not None:
        checks.check_int("episode_steps", episode_steps, 1)


class DGraspEnv(gym.Env, EzPickle):
    """D-Grasp grasping phase. See the module docstring; every weight and switch is a kwarg.

    side: 'right' or 'left'. collection / split: the bundled reference set the episodes draw from,
    or ``references`` (a list of GraspReference) to use instead. features: 'dgrasp' (Φ, 279) or
    'raw' (the state, 138: the "w/o feature layer" ablation). goal_space=False zeroes the goal blocks
    of Φ (g_x, g_q, target and matched contacts: the "w/o goal space" ablation). contact_reward=False
    drops r_c and the impulse term. wrist_guidance=False biases the wrist on its current position.
    start_pose: 'pregrasp' (default) starts at the reference's ``start_qpos`` (D-Grasp's
    ``qpos_reset``; a reference without one gets :func:`hoi_gym.grasps.pregrasp.median_pregrasp`),
    with the reference's reset noise: wrist x, y ±reset_noise_pos,
    z +reset_lift, ±reset_noise_rot on all 48 angles, fingers included. 'open' is the earlier start:
    the open hand start_distance [m] behind the label wrist (along object -> wrist), noise on the
    wrist x, y and Euler angles only.
    label_start_prob: fraction of episodes that start at the label itself, no noise (reference state
    initialization, a training curriculum not in the reference; 0 keeps the reference protocol).
    object_inertia: 'real' (default: the mesh's inertia at the object's mass) or 'unit' (the
    reference's identity inertia, 1 kg m², for comparisons with the thesis).
    action_bound: the action space is [-action_bound, action_bound]^51. The reference does not bound
    the network output (only the PD targets are clipped to the joint limits); the default 1 keeps
    Gymnasium's normalized convention, which caps a residual at one scale unit per step (the wrist
    at 1 mm from its guidance target, a finger at 0.015 rad past its current angle).
    episode_steps: the env truncates episodes after this many steps (195, as the registered id);
    None: no limit of its own (``gym.make("HOI/DGrasp-v0")`` passes None: its TimeLimit, 195 or
    gym.make's ``max_episode_steps``, ends the episodes). Every kwarg is checked at construction
    (ValueError / TypeError naming it).
    """

    RESET_OPTIONS = ("reference", "object", "start_qpos", "hold_pose")  # the keys reset() accepts

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": round(1.0 / (TIMESTEP * FRAME_SKIP))}

    def __init__(self, side: str = "right", collection: str = "ycb", split: str = "train",
                 references: list[GraspReference] | None = None, features: str = "dgrasp",
                 goal_space: bool = True, contact_reward: bool = True, wrist_guidance: bool = True,
                 reward_weights: task.RewardWeights | None = None, start_distance: float = 0.1,
                 reset_noise_pos: float = 0.02, reset_noise_rot: float = 0.05,
                 frame_skip: int = FRAME_SKIP, render_mode: str | None = None,
                 width: int = 480, height: int = 360, label_start_prob: float = 0.0,
                 action_bound: float = 1.0, episode_steps: int | None = EPISODE_STEPS,
                 start_pose: str = "pregrasp", reset_lift: float = RESET_LIFT, object_inertia: str = "real"):
        EzPickle.__init__(self, side, collection, split, references, features, goal_space, contact_reward,
                          wrist_guidance, reward_weights, start_distance, reset_noise_pos, reset_noise_rot,
                          frame_skip, render_mode, width, height, label_start_prob, action_bound, episode_steps,
                          start_pose, reset_lift, object_inertia)
        _check_kwargs(side=side, features=features, goal_space=goal_space, contact_reward=contact_reward,
                      wrist_guidance=wrist_guidance, reward_weights=reward_weights, start_distance=start_distance,
                      reset_noise_pos=reset_noise_pos, reset_noise_rot=reset_noise_rot, frame_skip=frame_skip,
                      width=width, height=height, label_start_prob=label_start_prob, action_bound=action_bound,
                      episode_steps=episode_steps)
        checks.check_choice("start_pose", start_pose, START_POSES)
        checks.check_non_negative("reset_lift", reset_lift)
        checks.check_choice("object_inertia", object_inertia, OBJECT_INERTIAS)
        self.start_pose, self.reset_lift, self.object_inertia = start_pose, float(reset_lift), object_inertia
        if references is not None:
            references = checks.check_instances("references", references, GraspReference)
        self.label_start_prob, self.action_bound = label_start_prob, float(action_bound)
        self.episode_steps = episode_steps
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if render_mode == "human" and not has_display():
            raise ValueError("render_mode='human' needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                             "use render_mode='rgb_array' on a headless machine")
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (TIMESTEP * frame_skip))}
        self.side, self.features, self.goal_space = side, features, goal_space
        self.wrist_guidance, self.frame_skip = wrist_guidance, frame_skip
        self.start_distance, self.reset_noise_pos, self.reset_noise_rot = start_distance, reset_noise_pos, reset_noise_rot
        weights = reward_weights or task.RewardWeights()
        if not contact_reward:
            weights = task.RewardWeights(**{**vars(weights), "contact": 0.0, "impulse": 0.0})
        self.reward_weights, self._weights = weights, task.weight_values(weights)
        self.references = list(references) if references is not None else load_reference_set(collection, side, split)
        if not self.references:
            raise ValueError("DGraspEnv: no grasp references to draw episodes from")
        for ref in self.references:
            self._check_side(ref)
        self.render_mode, self._render_size = render_mode, (width, height)
        self._assets: dict[str, ObjectAsset] = {}
        self._scenes: dict[str, Any] = {}
        self._limits = joint_limits(side)
        self._lower, self._upper = self._limits.T.copy()
        dim = task.FEATURE_DIM if features == "dgrasp" else task.RAW_DIM
        big = np.finfo(np.float32).max  # every finite float32: Φ is unnormalized (SPEC), but never inf
        self.observation_space = spaces.Box(-big, big, (dim,), np.float32)
        self.action_space = spaces.Box(-self.action_bound, self.action_bound, (HAND_DOF,), np.float32)
        self._load(self.references[0], self.references[0].object_name)
        for name, size, buffer in (("width", width, self.model.vis.global_.offwidth),
                                   ("height", height, self.model.vis.global_.offheight)):
            if size > buffer:
                raise ValueError(f"{name} must be <= {buffer} (the scene's offscreen buffer), got {size}")
        self._renderer: SceneRenderer | None = None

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
        cached = self._scenes.get(asset.name)
        if cached is None or cached[0] is not asset:  # a new asset under a known name gets its own scene
            scene = build_scene(hands=(self.side,), objects=[asset], table_height=TABLE_HEIGHT,
                                object_poses=[(ref.object_pos, ref.object_quat)], timestep=TIMESTEP,
                                object_inertia=self.object_inertia)
            self._scenes[asset.name] = (asset, scene)
        scene = self._scenes[asset.name][1]
        if getattr(self, "scene", None) is not scene and getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None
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
        self._table_geom = self.model.geom("table_col").id
        self._free_qpos = self.model.jnt_qposadr[self.model.body_jntadr[self._body]]
        self.goal = task.DGraspGoal.from_reference(ref)

    @property
    def dt(self) -> float:
        return self.model.opt.timestep * self.frame_skip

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
        ref, obj = self._choose(options)
        self._load(ref, obj)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._free_qpos:self._free_qpos + 7] = np.concatenate([ref.object_pos, ref.object_quat])
        supported = ref.quality.get("table", 1.0) > 0
        m.geom_contype[self._table_geom], m.geom_conaffinity[self._table_geom] = (
            TABLE_DEFAULT if supported else TABLE_NO_HAND)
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
        if self.start_pose == "pregrasp":
            q = ref.start_qpos.copy() if ref.start_qpos is not None else pregrasp.median_pregrasp(ref.qpos, ref.wrist_quat)
            q[2] += self.reset_lift
        else:
            centre = ref.object_pos + frames.rotation(ref.object_quat).apply(self.asset.visual.bounds.mean(axis=0))
            away = ref.wrist_pos - centre
            away /= max(np.linalg.norm(away), 1e-9)
            q = ref.qpos.copy()
            q[:3] += self.start_distance * away
            q[6:] = open_pose()
        angles = HAND_DOF - 3 if self.start_pose == "pregrasp" else 3  # with the fingers, or the wrist only
        q[:2] += self.np_random.uniform(-self.reset_noise_pos, self.reset_noise_pos, 2)
        q[3:3 + angles] += self.np_random.uniform(-self.reset_noise_rot, self.reset_noise_rot, angles)
        return np.clip(q, self._limits[:, 0], self._limits[:, 1])

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (HAND_DOF,):
            raise ValueError(f"action: expected shape ({HAND_DOF},), got {a.shape}")
        if not task.all_finite(a):
            raise ValueError("action: contains NaN or inf")
        self._before_step()
        views = self._views
        views.ctrl[self._actuators] = self._targets(a)
        warnings_before = sum(views.bad_warnings.tolist())
        try:
            mujoco.mj_step(self.model, self.data, self.frame_skip)
            fatal = False
        except mujoco.FatalError:  # e.g. "rank-deficient sparse Hessian" once the state has diverged
            fatal = True
        self._steps += 1
        if fatal or sum(views.bad_warnings.tolist()) > warnings_before:
            # physics blew up (MuJoCo resets the data when it does): end the episode, keep the
            # last valid observation; the next reset() starts clean
            self._unstable = True
            info = self._info(None)
            self._after_step(None, info)
            self._show()
            return self._last_obs, 0.0, False, True, info
        state = self._state()
        errors = task.goal_errors(state, self.goal)  # shared by the reward and Φ
        terms = task._reward_terms(state, self.goal, self.asset.mass, task.IMPULSE_CAP_PER_KG, errors)
        total, weighted = task._reward(terms, self._weights)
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
            wrist = task._wrist_guidance_target(self.goal.wrist_pos, self._object_xpos, self._object_xmat)
        # the checks of task.pd_targets are step()'s
        return task._pd_targets(a, task._action_base(self._views.qpos[self._joints], wrist), self._lower,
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
        obs = task._dgrasp_features(state, self.goal, self._object_start, TABLE_HEIGHT,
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
            achieved = np.zeros(16, bool) if state is None else state.link_forces > 0
        if ratio is None:
            ratio = task.contact_reward(target, achieved.astype(float))
        return {
            **(weighted or {f"reward_{name}": 0.0 for name in task.REWARD_TERMS}),
            "achieved_contacts": achieved, "target_contacts": target.copy(), "contact_ratio": ratio,
            # grasp phase: the thumb and at least half of the target links touch the object
            "is_success": bool(np.count_nonzero(achieved[13:]) and ratio >= 0.5),
            "phase": "grasp", "object_name": self.asset.name, "sim_unstable": self._unstable,
        }

    # ------------------------------------------------------------------ rendering

    def render(self):
        """rgb_array: (height, width, 3) uint8 of the current state; human: update the viewer window
        (done after every reset and step, as Gymnasium's human mode does); None without a mode."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = (HumanViewer(self.model, self.data) if self.render_mode == "human"
                              else SceneRenderer(self.model, *self._render_size))
        centre = self.data.xpos[self._body] + np.array([0.0, 0.0, self.asset.height / 2])
        return self._renderer.render(self.data, lookat=centre, distance=0.55, azimuth=150.0, elevation=-25.0)

    def _show(self) -> None:
        if self.render_mode == "human":
            self.render()

    def close(self):
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None
