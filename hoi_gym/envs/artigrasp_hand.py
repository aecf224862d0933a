"""``HOI/ArtiGraspHand-v0``: ArtiGrasp's curriculum stages 1 and 2 (SPEC §2) as a Gymnasium env.

One hand (stage 1: right, stage 2: left) and one articulated object whose base is welded to the
table. Each episode draws the object, then an articulation reference (with ``articulation_prob``,
default half the episodes: the hand turns the top to ω̄ ~ U(0.5, 1.5) rad, its wrist learned) or a
grasp reference (the hand grasps its part, ω̄ = 0), and starts the hand at the reference's pre-grasp
with reset noise. Actions: residual PD targets (51, in [-1, 1], scaled as D-Grasp).
Observation: Φ = (H, O, G) with I_art (276, float32). Reward: r_im + r_task by role, clipped ±10,
each weighted term in ``info`` as ``reward_*``.

A thin adapter (spaces, seeding, reset options, the scene per object, rendering) over the task core
:class:`~hoi_gym.envs.artigrasp_core.ArtiGraspCore`, stepped by an
:class:`~hoi_gym.envs.artigrasp_hands.ArtiGraspHands` of that one hand.
"""

from __future__ import annotations

from dataclasses import fields

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from hoi_gym import checks
from hoi_gym.envs.artigrasp_config import FRAME_SKIP, TIMESTEP, ArtiGraspConfig
from hoi_gym.envs.artigrasp_core import ArticulationReader, ArtiGraspCore, reset_articulated_scene
from hoi_gym.envs.artigrasp_episodes import ReferencePool, episode_start
from hoi_gym.envs.artigrasp_hands import ArtiGraspHands
from hoi_gym.envs.base import RENDER_MODES, SimCore, SimEnv
from hoi_gym.envs.hand_state import check_action
from hoi_gym.grasps import GraspReference
from hoi_gym.grasps.reference import KINDS
from hoi_gym.hand import HAND_DOF
from hoi_gym.objects import ArticulatedAsset
from hoi_gym.sim import Scene, hand_articulated_scene
from hoi_gym.tasks import artigrasp as task

STAGE_SIDES = {1: "right", 2: "left"}  # the curriculum's one-hand stages
_KIND_ROLES = {"grasp": task.Role.GRASP, "articulate": task.Role.ARTICULATE}


def feature_space(size: int) -> spaces.Box:
    """float32 (size,) over every finite float32: Φ is not normalised (SPEC), but never inf."""
    big = np.finfo(np.float32).max
    return spaces.Box(-big, big, (size,), np.float32)


def episode_kinds(config: ArtiGraspConfig) -> list[str]:
    """The reference kinds the one-hand env's episodes draw (those with a share of ``articulation_prob``)."""
    return [kind for kind, share in (("articulate", config.articulation_prob),
                                     ("grasp", 1.0 - config.articulation_prob)) if share > 0]


def stage_references(*, stage: int, **kwargs) -> list[GraspReference]:
    """The bundled references the episodes of ``ArtiGraspHandEnv(stage=stage, **kwargs)`` draw from
    (its ``kwargs``: ArtiGraspConfig fields): the stage's hand's of each kind it draws, on each object,
    in the order of ``objects`` then :func:`episode_kinds`."""
    config = ArtiGraspConfig(**kwargs)
    config.validate()
    side, kinds = STAGE_SIDES[checks.check_choice("stage", stage, tuple(STAGE_SIDES))], episode_kinds(config)
    pool = ReferencePool(config.objects, {side: kinds}, None, config.split)
    return [r for name in config.objects for kind in kinds for r in pool.references(name, side, kind)]


def render_view(scene: Scene, asset: ArticulatedAsset) -> dict:
    """The free camera on the articulated object ``asset`` of ``scene``: SimCore.render's view kwargs."""
    base = scene.data.xpos[scene.parts[asset.name].base]
    return dict(lookat=base + np.array([0.0, 0.0, 0.08]), distance=0.8, azimuth=150.0, elevation=-25.0)


class ArtiGraspHandEnv(SimEnv, gym.Env, EzPickle):
    """ArtiGrasp stage 1 or 2. See the module docstring.

    kwargs: ``stage`` (1: right hand, 2: left), the fields of :class:`ArtiGraspConfig`, checked at
    construction (ValueError / TypeError naming them), ``references`` (a list of GraspReference on
    ``objects``, instead of the bundled set) and ``render_mode`` (None, 'rgb_array', 'human').
    """

    KWARGS = tuple(f.name for f in fields(ArtiGraspConfig))
    RESET_OPTIONS = ("object", "reference", "kind", "angle", "start_qpos")

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / (TIMESTEP * FRAME_SKIP))}

    def __init__(self, *, stage: int = 1, references: list[GraspReference] | None = None,
                 render_mode: str | None = None, **kwargs):
        EzPickle.__init__(self, stage=stage, references=references, render_mode=render_mode, **kwargs)
        checks.check_keywords(type(self).__name__, kwargs, self.KWARGS)
        self.config = config = ArtiGraspConfig(**kwargs)
        config.validate()
        self.stage = checks.check_choice("stage", stage, tuple(STAGE_SIDES))
        self.side = STAGE_SIDES[stage]
        self.agent = f"{self.side}_hand"  # artigrasp_v0's name of this hand
        kinds = episode_kinds(config)
        self.pool = ReferencePool(config.objects, {self.side: kinds}, references, config.split)
        self.sim = SimCore(config.frame_skip, render_mode, (config.width, config.height))  # checks render_mode
        self.core = ArtiGraspCore(config, self.sim, self.side)
        self.hands = ArtiGraspHands([self.core])
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (config.timestep * config.frame_skip))}
        self.observation_space = feature_space(self.core.observation_size)
        self.action_space = spaces.Box(-config.action_bound, config.action_bound, (HAND_DOF,), np.float32)
        name = config.objects[0]
        self._load(name, self.pool.draw(np.random.default_rng(0), name, self.side, kinds[0]))
        for what, size, buffer in (("width", config.width, self.sim.model.vis.global_.offwidth),
                                   ("height", config.height, self.sim.model.vis.global_.offheight)):
            if size > buffer:
                raise ValueError(f"{what} must be <= {buffer} (the scene's offscreen buffer), got {size}")

    def _load(self, name: str, ref: GraspReference) -> None:
        """Make the scene of object ``name`` current (built once, then reused) and load the episode."""
        asset = self.pool.assets[name]
        self.sim.use(name, asset, lambda: hand_articulated_scene(asset, hands=(self.side,), fixed_base=True,
                                                                  timestep=self.config.timestep))
        self._articulation = ArticulationReader(self.sim.scene, asset)
        self.core.load(asset, ref, _KIND_ROLES[ref.kind])

    @property
    def frame_skip(self) -> int:
        return self.config.frame_skip

    @property
    def cores(self) -> dict[str, ArtiGraspCore]:
        """agent -> core of the env's one hand, as ``artigrasp_v0``'s ``cores``: what a per-hand
        policy's :class:`~hoi_gym.artigrasp_controllers.HandView` of ``(env, env.agent)`` reads."""
        return {self.agent: self.core}

    @property
    def reference(self) -> GraspReference:
        """The episode's reference."""
        return self.core.reference

    @property
    def goal(self) -> task.ArtiGraspGoal:
        """The episode's goal (the reference in its part's frame, ω̄)."""
        return self.core.goal

    def articulation_state(self) -> task.ArticulationState:
        """The articulated object now (WORLD)."""
        return self._articulation.state()

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """options: 'object' (one of ``objects``), 'reference' (GraspReference or index into the
        object's references of that kind), 'kind' ('grasp' or 'articulate', else drawn with
        ``articulation_prob``), 'angle' (ω̄ [rad], within the hinge limits), 'start_qpos' (51,): the
        hand's start (no noise). Bad options raise ValueError / TypeError before anything changes."""
        options = checks.check_options("options", options, self.RESET_OPTIONS)
        super().reset(seed=seed)
        ref, name = self._choose(options)
        angle = options.get("angle")
        if angle is not None:
            angle = checks.check_in_range("options['angle']", angle, *self.pool.assets[name].limits)
        start = options.get("start_qpos")
        if start is not None:
            start = checks.check_array("options['start_qpos']", start, (HAND_DOF,))
        self._load(name, ref)
        asset = self.pool.assets[name]
        reset_articulated_scene(self.sim, asset, *episode_start(asset, [ref]))
        self.core.reset(self.np_random, start, angle)
        observations, infos = self.hands.observe()
        self._show()
        return observations[0], infos[0]

    def _choose(self, options: dict) -> tuple[GraspReference, str]:
        """The episode's reference and object name, from ``options`` or drawn (object, then kind, then reference)."""
        ref = options.get("reference")
        if isinstance(ref, GraspReference):
            if ref.side != self.side or ref.object_name not in self.pool.assets or ref.part is None:
                raise ValueError(f"options['reference']: a reference of the {ref.side} hand on {ref.object_name!r} "
                                 f"(part {ref.part}); this env takes the {self.side} hand's on "
                                 f"{list(self.pool.assets)}")
            return ref, ref.object_name
        name = options.get("object")
        if name is not None:
            name = checks.check_choice("options['object']", name, tuple(self.pool.assets))
        else:
            name = self.config.objects[int(self.np_random.integers(len(self.config.objects)))]
        kind = options.get("kind")
        if kind is not None:
            kind = checks.check_choice("options['kind']", kind, KINDS)
        else:
            kind = "articulate" if self.np_random.uniform() < self.config.articulation_prob else "grasp"
        if ref is None:
            return self.pool.draw(self.np_random, name, self.side, kind), name
        refs = self.pool.references(name, self.side, kind)
        return refs[checks.check_index("options['reference']", ref, len(refs), "a GraspReference")], name

    def step(self, action):
        """(obs, reward, terminated (always False), truncated, info); truncated at ``episode_steps``
        (if not None) or a physics blow-up (``info["sim_unstable"]``, reward 0)."""
        self.hands.set_targets(check_action(action)[None])
        stable = self.sim.step()
        observations, rewards, done, infos = self.hands.after_step(stable)
        self._show()
        return observations[0], rewards[0], False, done, infos[0]

    def render(self):
        """rgb_array: (height, width, 3) uint8; human: update the viewer window; None without a mode."""
        return self.sim.render(**render_view(self.sim.scene, self.core.asset))

