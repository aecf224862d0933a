"""``artigrasp_v0``: ArtiGrasp's two hands (SPEC §2, curriculum stage 3) as a PettingZoo ParallelEnv.

    from hoi_gym.envs import artigrasp_v0
    env = artigrasp_v0.parallel_env(render_mode="rgb_array")
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

Agents ``left_hand`` and ``right_hand``, one articulated object on the table with a free base. Each
hand has a role per episode (:class:`~hoi_gym.tasks.artigrasp.Role`; default: the right hand
articulates the top to ω̄ ~ U(0.5, 1.5) rad, the left grasps the base, as the reference's stage 3)
and a reference of its role's kind, drawn from the references of the episode's object. Per agent:
actions residual PD targets (51, in [-1, 1]), observation Φ = (H, O, G) with I_art (276, float32),
reward r_im + r_task by role clipped ±10 with every weighted term in ``info["reward_*"]``.
:meth:`ArtiGraspParallelEnv.state` (``state_space``: both observations, left then right, 552) is
for centralized critics (MAPPO). Both hands share one physics step; each is a
:class:`~hoi_gym.envs.artigrasp_core.ArtiGraspCore`, both stepped at once by one
:class:`~hoi_gym.envs.artigrasp_hands.ArtiGraspHands`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import fields

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from hoi_gym import checks
from hoi_gym.envs.artigrasp_config import FRAME_SKIP, TIMESTEP, ArtiGraspConfig
from hoi_gym.envs.artigrasp_core import ROLE_KINDS, ArticulationReader, ArtiGraspCore, reset_articulated_scene
from hoi_gym.envs.artigrasp_episodes import ReferencePool, episode_start
from hoi_gym.envs.artigrasp_hands import ArtiGraspHands
from hoi_gym.envs.artigrasp_hand import feature_space, render_view
from hoi_gym.envs.base import RENDER_MODES, SimCore, SimEnv
from hoi_gym.envs.hand_state import check_action
from hoi_gym.grasps import GraspReference
from hoi_gym.hand import HAND_DOF
from hoi_gym.sim import hand_articulated_scene, hands_penetration
from hoi_gym.tasks import artigrasp as task

AGENT_SIDES = {"left_hand": "left", "right_hand": "right"}
DEFAULT_ROLES = {"left_hand": "grasp", "right_hand": "articulate"}  # the reference's stage 3: right top, left base
_ROLE_NAMES = tuple(role.value for role in task.Role)
# references drawn for the two hands are drawn again (up to PAIR_DRAWS times in all) while the hands
# start more than HANDS_OVERLAP [m] inside each other: the references are of one hand each
PAIR_DRAWS, HANDS_OVERLAP = 10, 0.002


def parallel_env(**kwargs) -> ArtiGraspParallelEnv:
    """The ArtiGrasp parallel env (PettingZoo's ``<name>_v<N>.parallel_env`` convention); kwargs as
    :class:`ArtiGraspParallelEnv`."""
    return ArtiGraspParallelEnv(**kwargs)


class ArtiGraspParallelEnv(SimEnv, ParallelEnv, EzPickle):
    """ArtiGrasp stage 3. See the module docstring.

    kwargs: the fields of :class:`ArtiGraspConfig` (but ``articulation_prob``: the roles say what
    each hand does), ``roles`` (agent -> role name, default :data:`DEFAULT_ROLES`; agents left out
    keep theirs), ``fixed_base`` (weld the base, as stages 1–2; default False), ``references`` (a
    list of GraspReference on ``objects`` instead of the bundled set) and ``render_mode``. Checked at
    construction (ValueError / TypeError naming them).
    """

    KWARGS = tuple(f.name for f in fields(ArtiGraspConfig) if f.name != "articulation_prob")
    RESET_OPTIONS = ("object", "roles", "references", "angle", "start_qpos", "motion_goal")
    metadata = {"name": "artigrasp_v0", "render_modes": list(RENDER_MODES),
                "render_fps": round(1.0 / (TIMESTEP * FRAME_SKIP)), "is_parallelizable": True}

    def __init__(self, *, roles: Mapping[str, str] | None = None, fixed_base: bool = False,
                 references: list[GraspReference] | None = None, render_mode: str | None = None, **kwargs):
        EzPickle.__init__(self, roles=roles, fixed_base=fixed_base, references=references, render_mode=render_mode,
                          **kwargs)
        checks.check_keywords(type(self).__name__, kwargs, self.KWARGS)
        self.possible_agents = list(AGENT_SIDES)
        self.config = config = ArtiGraspConfig(**kwargs)
        config.validate()
        self.fixed_base = checks.check_bool("fixed_base", fixed_base)
        self.roles = self._roles("roles", roles, DEFAULT_ROLES)
        # every kind for both hands: a reset may give any role
        self.pool = ReferencePool(config.objects, {side: set(ROLE_KINDS.values()) for side in AGENT_SIDES.values()},
                                  references, config.split)
        self.sim = SimCore(config.frame_skip, render_mode, (config.width, config.height))  # checks render_mode
        self.cores = {agent: ArtiGraspCore(config, self.sim, side) for agent, side in AGENT_SIDES.items()}
        self.hands = ArtiGraspHands([self.cores[agent] for agent in self.possible_agents])
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / (config.timestep * config.frame_skip))}
        size = task.FEATURE_DIM
        self._observation_spaces = {agent: feature_space(size) for agent in self.possible_agents}
        self._action_spaces = {agent: spaces.Box(-config.action_bound, config.action_bound, (HAND_DOF,), np.float32)
                               for agent in self.possible_agents}
        self.state_space = feature_space(size * len(self.possible_agents))
        self.agents: list[str] = []
        self.np_random, _ = seeding.np_random()
        self._load(config.objects[0], {agent: self.pool.draw(np.random.default_rng(0), config.objects[0],
                                                             AGENT_SIDES[agent], ROLE_KINDS[task.Role(role)])
                                       for agent, role in self.roles.items()}, self.roles)

    def _roles(self, name: str, roles: Mapping[str, str] | None, base: Mapping[str, str]) -> dict[str, str]:
        """``base`` updated by ``roles`` (agent -> role name), checked (ValueError naming ``name``)."""
        if roles is None:
            return dict(base)
        if not isinstance(roles, Mapping):
            raise TypeError(f"{name} must be a dict agent -> role, got {type(roles).__name__}")
        for agent, role in roles.items():
            checks.check_choice(f"{name} key", agent, self.possible_agents)
            checks.check_choice(f"{name}[{agent!r}]", role, _ROLE_NAMES)
        return {**base, **roles}

    def _load(self, name: str, refs: dict[str, GraspReference], roles: dict[str, str]) -> None:
        """Make the scene of object ``name`` current (built once, then reused) and load the episode."""
        asset = self.pool.assets[name]
        self.sim.use(name, asset, lambda: hand_articulated_scene(asset, hands=tuple(AGENT_SIDES.values()),
                                                                  fixed_base=self.fixed_base,
                                                                  timestep=self.config.timestep))
        self._articulation = ArticulationReader(self.sim.scene, asset)
        for agent, core in self.cores.items():
            core.load(asset, refs[agent], roles[agent])

    # ------------------------------------------------------------------ PettingZoo API

    def observation_space(self, agent: str) -> spaces.Box:
        """Φ of ``agent`` (the same object every call)."""
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The PD-target residuals of ``agent`` (the same object every call)."""
        return self._action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        """options: 'object' (one of ``objects``), 'roles' (agent -> role for this episode),
        'references' (agent -> GraspReference or index into that hand's references of its role's
        kind on the object), 'angle' (ω̄ [rad] of an articulating hand, within the hinge limits),
        'start_qpos' (agent -> (51,): that hand's start, no noise), 'motion_goal' ((pos (3,), quat
        (4,)) WORLD: the base's goal of a motion hand). References are drawn per hand, again while the
        two hands start inside each other (:data:`PAIR_DRAWS`). Bad values raise ValueError / TypeError
        before anything changes; an unknown key is warned about and ignored (PettingZoo's
        ``parallel_api_test`` passes one)."""
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict (or None), got {type(options).__name__}")
        options = dict(options or {})
        unknown = sorted(set(options) - set(self.RESET_OPTIONS))
        if unknown:
            warnings.warn(f"reset: ignoring unknown options {unknown}; valid: {list(self.RESET_OPTIONS)}", stacklevel=2)
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        roles = self._roles("options['roles']", options.get("roles"), self.roles)
        given = self._per_agent(options, "references", lambda key, v: v)
        name = self._object(options, given)
        refs = self._references(name, given, roles)
        asset = self.pool.assets[name]
        angle = options.get("angle")
        if angle is not None:
            angle = checks.check_in_range("options['angle']", angle, *asset.limits)
        starts = self._per_agent(options, "start_qpos", lambda key, v: checks.check_array(key, v, (HAND_DOF,)))
        goal = self._motion_goal(options.get("motion_goal"))
        start = episode_start(asset, [refs[agent] for agent in self.possible_agents])  # checks given references
        for draw in range(PAIR_DRAWS):
            if draw:  # the hands started inside each other: draw the drawn references and the noise again
                refs = self._references(name, given, roles)
                start = episode_start(asset, [refs[agent] for agent in self.possible_agents])
            self._load(name, refs, roles)
            reset_articulated_scene(self.sim, asset, *start)
            for agent, core in self.cores.items():
                core.reset(self.np_random, starts.get(agent), angle if roles[agent] == "articulate" else None, goal)
            if len(given) == len(self.possible_agents) or not self._hands_overlap():
                break
        self.agents = list(self.possible_agents)
        observations, infos = self.hands.observe()
        self._show()
        return dict(zip(self.agents, observations)), dict(zip(self.agents, infos))

    def _per_agent(self, options: dict, key: str, check) -> dict:
        """``options[key]`` (agent -> value), each value checked by ``check(label, value)``."""
        values = options.get(key) or {}
        if not isinstance(values, Mapping):
            raise TypeError(f"options[{key!r}] must be a dict agent -> value, got {type(values).__name__}")
        for agent in values:
            checks.check_choice(f"options[{key!r}] key", agent, self.possible_agents)
        return {agent: check(f"options[{key!r}][{agent!r}]", value) for agent, value in values.items()}

    @staticmethod
    def _motion_goal(goal) -> tuple[np.ndarray, np.ndarray] | None:
        """``options['motion_goal']`` checked: None or (pos (3,), unit quat (4,))."""
        if goal is None:
            return None
        if not isinstance(goal, (tuple, list)) or len(goal) != 2:
            raise ValueError("options['motion_goal'] must be (pos (3,), quat (4,))")
        return (checks.check_array("options['motion_goal'][0]", goal[0], (3,)),
                checks.check_unit_quat("options['motion_goal'][1]", goal[1]))

    def _hands_overlap(self) -> bool:
        """Whether the two hands are more than :data:`HANDS_OVERLAP` inside each other now."""
        hands = self.scene.hands
        return hands_penetration(self.sim.model, self.sim.data, hands["left"], hands["right"]) > HANDS_OVERLAP

    def _object(self, options: dict, given: dict) -> str:
        """The episode's object: ``options['object']``, else that of a given reference, else drawn."""
        name = options.get("object")
        if name is not None:
            return checks.check_choice("options['object']", name, tuple(self.pool.assets))
        named = sorted({ref.object_name for ref in given.values() if isinstance(ref, GraspReference)})
        return named[0] if named else self.config.objects[int(self.np_random.integers(len(self.config.objects)))]

    def _references(self, name: str, given: dict, roles: dict[str, str]) -> dict[str, GraspReference]:
        """Each hand's reference on object ``name``: ``given[agent]`` (GraspReference or index into
        the hand's references of its role's kind), else drawn."""
        refs = {}
        for agent in self.possible_agents:
            side, kind, ref = AGENT_SIDES[agent], ROLE_KINDS[task.Role(roles[agent])], given.get(agent)
            label = f"options['references'][{agent!r}]"
            if isinstance(ref, GraspReference):
                if ref.side != side or ref.object_name != name or ref.part is None:
                    raise ValueError(f"{label}: a reference of the {ref.side} hand on {ref.object_name!r} "
                                     f"(part {ref.part}); the episode needs the {side} hand's on {name!r}")
                refs[agent] = ref
            elif ref is None:
                refs[agent] = self.pool.draw(self.np_random, name, side, kind)
            else:
                pool = self.pool.references(name, side, kind)
                refs[agent] = pool[checks.check_index(label, ref, len(pool), "a GraspReference")]
        return refs

    def step(self, actions: Mapping[str, np.ndarray]):
        """One control step of both hands: (observations, rewards, terminations (always False),
        truncations, infos), each a dict over the agents. Both are truncated at ``episode_steps``
        (if not None) or a physics blow-up (``info["sim_unstable"]``, reward 0), and leave
        ``agents``. ValueError naming the agent for a missing, extra, wrong-shaped or non-finite
        action, before anything changes."""
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        if not isinstance(actions, Mapping) or set(actions) != set(self.agents):
            keys = sorted(actions) if isinstance(actions, Mapping) else type(actions).__name__
            raise ValueError(f"actions: expected one per agent {self.agents}, got {keys}")
        agents = self.agents  # every action checked before any hand's targets change
        self.hands.set_targets(self._checked(actions, agents))
        stable = self.sim.step()
        observations, rewards, done, infos = self.hands.after_step(stable)
        if done:
            self.agents = []
        self._show()
        return (dict(zip(agents, observations)), dict(zip(agents, rewards)), dict.fromkeys(agents, False),
                dict.fromkeys(agents, done), dict(zip(agents, infos)))

    @staticmethod
    def _checked(actions: Mapping[str, np.ndarray], agents: list[str]) -> np.ndarray:
        """The agents' actions as one float64 (n, 51) array, checked as :func:`check_action` (ValueError
        naming the agent); one conversion and finiteness test for all, each agent's own on a problem."""
        try:
            stacked = np.array([actions[agent] for agent in agents], dtype=np.float64)
        except (TypeError, ValueError):
            stacked = None
        if stacked is None or stacked.shape != (len(agents), HAND_DOF) or not np.isfinite(stacked).all():
            stacked = np.array([check_action(actions[agent], f"actions[{agent!r}]") for agent in agents])
        return stacked

    def state(self) -> np.ndarray:
        """float32 (552,): both hands' observations, left then right (``state_space``)."""
        if self.cores["left_hand"].observation is None:
            raise RuntimeError("state() before the first reset(): call reset() first")
        return np.concatenate([self.cores[agent].observation for agent in self.possible_agents])

    # ------------------------------------------------------------------ accessors, rendering

    def set_reference(self, agent: str, reference: GraspReference, role: str, angle: float = 0.0,
                      guided: bool | None = None) -> None:
        """Mid-episode, switch ``agent`` to ``reference`` (a GraspReference of its hand on this
        episode's object) in ``role`` ('grasp' or 'articulate') with ω̄ ``angle`` [rad] (within the
        hinge limits) from the next step on (:meth:`ArtiGraspCore.set_reference
        <hoi_gym.envs.artigrasp_core.ArtiGraspCore.set_reference>`); e.g. a sequence's hand going
        from the grasp it released to an articulation reference. ``guided`` False: no wrist guidance for
        this 'grasp' (a scripted phase moves the wrist; default the env's ``wrist_guidance``).
        ValueError / TypeError naming the problem before anything changes."""
        if not self.agents:
            raise RuntimeError("set_reference() outside an episode: call reset() first")
        checks.check_choice("agent", agent, self.possible_agents)
        checks.check_choice("role", role, ("grasp", "articulate"))
        core = self.cores[agent]
        if not isinstance(reference, GraspReference):
            raise TypeError(f"reference must be a GraspReference, got {type(reference).__name__}")
        if reference.side != core.side or reference.object_name != core.asset.name or reference.part is None:
            raise ValueError(f"reference: a reference of the {reference.side} hand on {reference.object_name!r} "
                             f"(part {reference.part}); {agent} needs the {core.side} hand's on {core.asset.name!r}")
        if guided is not None:
            checks.check_bool("guided", guided)
        core.set_reference(reference, role, checks.check_in_range("angle", angle, *core.asset.limits), guided)

    def articulation_state(self) -> task.ArticulationState:
        """The articulated object now (WORLD)."""
        return self._articulation.state()

    def render(self):
        """rgb_array: (height, width, 3) uint8; human: update the viewer window; None without a mode."""
        return self.sim.render(**render_view(self.sim.scene, self._articulation.asset))
