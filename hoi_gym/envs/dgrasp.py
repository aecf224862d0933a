"""``HOI/DGrasp-v0``: the grasping phase of D-Grasp (SPEC §1) as a Gymnasium environment.

One hand (right by default) and one rigid object resting on the table. Each episode picks a grasp
reference (label) and starts the hand a fixed distance behind the label's wrist pose, fingers open,
with reset noise. The policy outputs residual PD targets (51, in [-action_bound, action_bound],
default [-1, 1], scaled per SPEC) on the current joint angles; with wrist guidance the wrist-position
bias is the label wrist position carried by the current object pose. Observation: the feature layer Φ (279, float32) or the raw state.
Reward: w_x r_x + w_q r_q + w_c r_c + w_i r_i + regularisers, each term in ``info`` as ``reward_*``.

The env is a thin Gymnasium adapter (spaces, seeding, reset options, the scene per object,
rendering) over the task core :class:`~hoi_gym.envs.dgrasp_core.DGraspCore`, which runs the episode.
"""

from __future__ import annotations

from dataclasses import fields

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from hoi_gym import checks
from hoi_gym.envs.base import RENDER_MODES, SimCore, SimEnv
from hoi_gym.envs.dgrasp_config import EPISODE_STEPS, FRAME_SKIP, GRASP_STEPS, MOTION_KWARGS, DGraspConfig
from hoi_gym.envs.dgrasp_core import DGraspCore, reset_scene
from hoi_gym.grasps import GraspReference, load_reference_set
from hoi_gym.hand import HAND_DOF
from hoi_gym.objects import ObjectAsset, load_object
from hoi_gym.sim import TIMESTEP, HandIndex, hand_object_scene
from hoi_gym.sim.parts import TABLE_HEIGHT
from hoi_gym.synthesis import generate
from hoi_gym.tasks import dgrasp as task

# the config and its constants, importable from here as before dgrasp_config held them
__all__ = ["EPISODE_STEPS", "FRAME_SKIP", "GRASP_STEPS", "MOTION_KWARGS", "DGraspConfig", "DGraspEnv"]


class DGraspEnv(SimEnv, gym.Env, EzPickle):
    """D-Grasp grasping phase. See the module docstring.

    kwargs: the fields of :class:`DGraspConfig` but the motion env's (``KWARGS``), checked at
    construction (ValueError / TypeError naming them), plus ``references`` (a list of
    GraspReference, instead of the bundled set of collection / split) and ``render_mode``.
    ``core``: the task core; the options are attributes too (``env.side``, ``env.frame_skip``, ...).
    """

    KWARGS = tuple(f.name for f in fields(DGraspConfig) if f.name not in MOTION_KWARGS)  # the config fields it takes
    RESET_OPTIONS = ("reference", "object", "start_qpos", "hold_pose")  # the keys reset() accepts
    MOTION = False  # the core's episode: the grasp phase only (DGraspCore's motion)

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / (TIMESTEP * FRAME_SKIP))}

    def __init__(self, *, references: list[GraspReference] | None = None, render_mode: str | None = None,
                 **kwargs):
        EzPickle.__init__(self, references=references, render_mode=render_mode, **kwargs)
        self.config = config = self._config(kwargs)
        if references is not None:
            references = checks.check_instances("references", references, GraspReference)
        self.sim = SimCore(config.frame_skip, render_mode, (config.width, config.height))  # checks render_mode
        self.core = core = DGraspCore(config, self.sim, motion=self.MOTION)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (TIMESTEP * config.frame_skip))}
        self.side, self.features, self.goal_space, self.frame_skip = (
            config.side, config.features, config.goal_space, config.frame_skip)
        self.start_pose, self.reset_lift, self.object_inertia = (
            config.start_pose, float(config.reset_lift), config.object_inertia)
        self.start_distance, self.reset_noise_pos, self.reset_noise_rot = (
            config.start_distance, config.reset_noise_pos, config.reset_noise_rot)
        self.label_start_prob = config.label_start_prob
        # the core's own values: Flat-RL's unguided wrist, the ablated weights
        self.wrist_guidance, self.action_bound, self.reward_weights = (
            core.wrist_guidance, core.action_bound, core.reward_weights)
        self.references = (list(references) if references is not None
                           else load_reference_set(config.collection, config.side, config.split))
        if not self.references:
            raise ValueError("DGraspEnv: no grasp references to draw episodes from")
        for ref in self.references:
            self._check_side(ref)
        self.render_mode = render_mode
        self._assets: dict[str, ObjectAsset] = {}
        big = np.finfo(np.float32).max  # every finite float32: Φ is unnormalized (SPEC), but never inf
        self.observation_space = spaces.Box(-big, big, (core.observation_size,), np.float32)
        self.action_space = spaces.Box(-self.action_bound, self.action_bound, (HAND_DOF,), np.float32)
        self._load(self.references[0], self.references[0].object_name)
        self.episode_steps = core.episode_steps  # the motion episode's: known once a scene is loaded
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
        """Make the scene of ``ref``'s object current (built once per object, then reused) and
        load the episode into the core."""
        asset = self._asset(obj)
        # a new asset under a known name gets its own scene
        self.sim.use(asset.name, asset, lambda: hand_object_scene(
            hands=(self.side,), objects=[asset], table_height=TABLE_HEIGHT,
            object_poses=[(ref.object_pos, ref.object_quat)], timestep=TIMESTEP, object_inertia=self.object_inertia))
        self.core.load(asset, ref)

    # ------------------------------------------------------------------ read-only accessors

    @property
    def asset(self) -> ObjectAsset:
        """The episode's object."""
        return self.core.asset

    @property
    def reference(self) -> GraspReference:
        """The episode's grasp reference (label)."""
        return self.core.reference

    @property
    def goal(self) -> task.DGraspGoal:
        """The label as Φ and the reward use it (object frame)."""
        return self.core.goal

    @property
    def hand(self) -> HandIndex:
        """The hand's index arrays in the current model (qpos / dof addresses, actuators, sites)."""
        return self.core.hand

    @property
    def object_body(self) -> int:
        """Body id of the episode's object in the current model."""
        return self.core.object_body

    @property
    def steps(self) -> int:
        """Control steps since the last reset."""
        return self.core.steps

    def hand_qpos(self) -> np.ndarray:
        """(51,) the hand's joint vector now (wrist position, wrist XYZ Euler angles, fingers)."""
        return self.core.hand_qpos()

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's world position (3,) and wxyz quaternion (4,) now."""
        return self.core.object_pose()

    def state(self) -> task.DGraspState:
        """The simulation state the features and rewards are computed from (copies)."""
        return self.core.state()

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
        reset_scene(self.sim, ref)
        obs, info = self.core.reset(self.np_random, options.get("start_qpos"), options.get("hold_pose"),
                                    options.get("goal"))
        self._show()
        return obs, info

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

    def step(self, action):
        """Gymnasium's step: (obs, reward, terminated (always False), truncated, info); truncated
        at the episode's end (``episode_steps``, if not None) or a physics blow-up
        (``info["sim_unstable"]``; the last valid observation, reward 0; the next reset starts clean)."""
        self.core.before_step(action)
        obs, reward, done, info = self.core.after_step(self.sim.step())
        self._show()
        return obs, reward, False, done, info

    # ------------------------------------------------------------------ rendering

    def render(self):
        """rgb_array: (height, width, 3) uint8 of the current state; human: update the viewer window
        (done after every reset and step, as Gymnasium's human mode does); None without a mode."""
        centre = self.core.object_pose()[0] + np.array([0.0, 0.0, self.core.asset.height / 2])
        return self.sim.render(lookat=centre, distance=0.55, azimuth=150.0, elevation=-25.0)
