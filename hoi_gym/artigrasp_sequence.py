"""ArtiGrasp sequences (SPEC §2 "Sequence generation"; the thesis' §Sequence Generation and its long
sequence over several objects; the reference's ``compose_eval/compose_eval.py``): per object, grasp
until stable → relocate with D-Grasp's motion synthesis → release → interpolate to a pre-grasp of the
articulation reference → articulate to ω̄; a scripted planner chains objects in a given order.

Phases of one object (:data:`PHASES`; every pose WORLD; "stable for N" = for ``stable_steps``
consecutive control steps):

- ``grasp``: the grasping hands (``ObjectPlan.grasp``) run their per-hand policies on their grasp
  references (role GRASP); done when the grasp is stable (:func:`grasp_stable`: every grasping hand
  touches with its thumb and at least half of its reference's target links, ``info["is_success"]``
  (:func:`hoi_gym.tasks.dgrasp.grasp_success`), the base slower than ``stable_speed`` and the hinge
  than ``stable_hinge_speed``) for N;
- ``lift`` and ``place``: the relocation, in two legs of :meth:`ArtiGraspCore.start_motion
  <hoi_gym.envs.artigrasp_core.ArtiGraspCore.start_motion>` (the policies keep the fingers): to
  the placement raised by ``lift_height``, then down to the placement on the table, so that the
  release leaves the object standing (the reference's compose runner lifts and sets down the same
  way); the placement is the start pose shifted by ``ObjectPlan.move`` (x, y [m] and a yaw [rad]
  about the world z); each leg done when the base is within ``pose_tolerance`` of its goal
  (:func:`pose_reached`);
- ``release``: each grasping hand, scripted (role GRASP again, no motion): the fingers open to its
  reference's pre-grasp finger pose over ``open_steps``, then the wrist backs off ``back_off`` [m]
  along object centre → wrist over ``back_off_steps`` (:func:`release_targets`); done when every
  such wrist is within ``pose_tolerance[0]`` of its backed-off point and touches nothing;
- ``approach``: the articulating hand switches to its articulation reference (role ARTICULATE,
  ω̄ = ``ObjectPlan.angle``; :meth:`ArtiGraspParallelEnv.set_reference
  <hoi_gym.envs.artigrasp_v0.ArtiGraspParallelEnv.set_reference>`) and its wrist is interpolated to
  the reference's pre-grasp (:func:`pregrasp_pose`: the reference wrist carried by its part now,
  moved ``pregrasp_offset`` [m] further along object centre → wrist; the fingers to the pre-grasp
  finger pose), linear in position, slerp in rotation (:func:`interpolate_pose`), over
  ``approach_steps``; done when the wrist is within ``pose_tolerance`` of the pre-grasp;
- ``articulate``: its policy from the pre-grasp, seeing the phase's own clock (grasp for
  ``articulation_grasp_steps``, then the turn, as the scripted controllers do); done when
  |ω̄ − ω| < ``angle_tolerance`` for N.

The episode starts at the hinge angle of the grasp references (the env's ``episode_start``); the
articulation reference, made at its own angle, is carried by its part at the angle there is.

Each phase runs at least its scripted length and at most ``max_steps`` [its name]; a phase that hits
its cap has not reached its condition (:class:`PhaseResult`), and the sequence goes on. A hand not
in a phase holds the pose it has (scripted PD targets); a hand in no phase at all starts and stays
HOLD_STATIC (the thesis: "we simply fix the other hand").

Chaining (:func:`run_chain`): the objects one after the other, each in its own episode of one
parallel env (a fresh reset, the hands at their new references' pre-grasps), the tracks concatenated
with the object index per step and one clock. Why not one scene with all the objects: the scene
(:func:`~hoi_gym.sim.scene.hand_articulated_scene`), the object reader, the rewards and Φ of
``artigrasp_v0`` hold one articulated object; several would change all of them, for a planner whose
hand moves between objects (the thesis' "mean pose at a pre-defined distance away", then the next
pre-grasp) is scripted anyway.

Per-hand policies: ``policy(hand, obs) -> action`` (51,), ``hand`` a :class:`PhaseView` (a
:class:`~hoi_gym.artigrasp_controllers.HandView` whose ``steps`` count from the phase's start, so
the scripted controllers clear their state at each phase), ``obs`` the hand's Φ; the default is one
scripted controller per hand (:data:`~hoi_gym.artigrasp_controllers.CONTROLLERS`). The env needs
the kwargs of :data:`SEQUENCE_ENV`.

The track (:class:`Track`, written by :func:`save_track`, read by :func:`load_track`): per control
step from each reset, both hands' 51 joints, the base pose (pos 3, quat 4), the hinge angle, the
phase id (index into :data:`PHASES`), the object id (index into ``objects``) and the time [s].
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hoi_gym import checks, frames, metrics
from hoi_gym.artigrasp_controllers import (CONTROLLERS, SCRIPTED_ENV, HandView, compose, target_action,
                                           wrist_targets)
from hoi_gym.artigrasp_evaluation import ARTICULATION_GRASP_STEPS, EVAL_ENV, episode_pool
from hoi_gym.envs import artigrasp_v0
from hoi_gym.envs.hand_state import check_action
from hoi_gym.grasps import GraspReference
from hoi_gym.io import read_npz, save_npz_atomic
from hoi_gym.tasks import dgrasp

AGENTS = tuple(artigrasp_v0.AGENT_SIDES)
PHASES = ("grasp", "lift", "place", "release", "approach", "articulate")
# no reset noise, no step limit; the scripted controllers' bound; the train references (whose plans are tuned)
SEQUENCE_ENV = {**EVAL_ENV, **SCRIPTED_ENV, "split": "train"}
FORMAT = "hoi-gym/artigrasp-4d"  # the track file's ``format`` entry
VERSION = 1

Policy = Callable[[HandView, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SequenceConfig:
    """The phases' parameters (module docstring); checked by :meth:`validate`."""

    stable_steps: int = 20             # N: control steps a condition must hold
    stable_speed: float = 0.05         # grasp stable: base linear speed below this [m/s]
    stable_hinge_speed: float = 0.5    # ... and hinge speed below this [rad/s]
    lift_height: float = 0.15          # the first relocation leg's goal above the placement [m] (the reference's)
    pose_tolerance: tuple[float, float] = (metrics.TASK_PE_M, metrics.TASK_AE_RAD)  # reached: within [m], [rad]
    open_steps: int = 20               # release: control steps of the fingers' opening
    back_off: float = 0.10             # release: the wrist's back-off along object centre -> wrist [m]
    back_off_steps: int = 50           # release: control steps of the back-off
    pregrasp_offset: float = 0.05      # approach: the pre-grasp's offset from the reference wrist [m]
    approach_steps: int = 100          # approach: K, control steps of the interpolation
    approach_tolerance: tuple[float, float] = (0.01, 0.1)  # approach reached: wrist within [m], [rad]
    articulation_grasp_steps: int = ARTICULATION_GRASP_STEPS  # articulate: the policy's grasp before the turn
    angle_tolerance: float = 0.1       # articulate reached: |ω̄ − ω| below this [rad] for N
    max_steps: tuple[int, ...] = (300, 300, 300, 120, 160, 400)  # each phase's cap, in PHASES' order

    def validate(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "max_steps":
                if not isinstance(value, tuple) or len(value) != len(PHASES):
                    raise ValueError(f"max_steps: expected one cap per phase {PHASES}, got {value!r}")
                for phase, cap in zip(PHASES, value):
                    checks.check_int(f"max_steps[{phase}]", cap, 1)
            elif f.name.endswith("tolerance") and isinstance(value, tuple):
                if len(value) != 2:
                    raise ValueError(f"{f.name}: expected (metres, radians), got {value!r}")
                for v in value:
                    checks.check_positive(f.name, v)
            elif f.name.endswith("steps"):
                checks.check_int(f.name, value, 1)
            else:
                checks.check_positive(f.name, value)
        scripted = {"release": self.open_steps + self.back_off_steps, "approach": self.approach_steps}
        for phase, length in scripted.items():
            if self.cap(phase) < length:
                raise ValueError(f"max_steps[{phase}] = {self.cap(phase)} is shorter than the phase's scripted "
                                 f"{length} steps")

    def cap(self, phase: str) -> int:
        return self.max_steps[PHASES.index(phase)]


@dataclass(frozen=True)
class ObjectPlan:
    """One object's part of a sequence: ``grasp`` (agent -> index into that hand's grasp
    references on ``object``: the hands that grasp and relocate it), ``articulate`` ((agent, index
    into that hand's articulation references)), ω̄ ``angle`` [rad] and the relocation ``move``
    (dx, dy [m], yaw [rad] about the world z) of the base on the table. Checked against the
    references by :func:`check_plan`."""

    object: str
    grasp: Mapping[str, int]
    articulate: tuple[str, int]
    angle: float
    move: tuple[float, float, float] = (0.05, 0.05, 0.3)


@dataclass(frozen=True)
class PhaseResult:
    """One phase of one object: ``reached`` its condition (else it hit its cap), its control steps."""

    object: str
    phase: str
    reached: bool
    steps: int


@dataclass
class Track:
    """The 4D sequence, per control step t (T steps): ``left`` and ``right`` (T, 51) joint vectors,
    ``base_pos`` (T, 3), ``base_quat`` (T, 4) wxyz, ``angle`` (T,) [rad], ``phase`` (T,) index into
    :data:`PHASES`, ``object`` (T,) index into ``objects``, ``time`` (T,) [s], all WORLD."""

    objects: list[str]
    left: np.ndarray
    right: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    angle: np.ndarray
    phase: np.ndarray
    object: np.ndarray
    time: np.ndarray

    def __len__(self) -> int:
        return len(self.time)


# ----------------------------------------------------------------------------- pure phase logic

def count_held(count: int, ok: bool) -> int:
    """Consecutive steps a condition has held: ``count`` + 1 if ``ok``, else 0."""
    return count + 1 if ok else 0


def grasp_stable(hands_hold: Sequence[bool], base_speed: float, hinge_speed: float, max_speed: float,
                 max_hinge_speed: float) -> bool:
    """This step's grasp condition: every grasping hand holds (``hands_hold``: the thumb and half
    of its target links in contact), the base's linear speed [m/s] below ``max_speed`` and the
    hinge's |ω̇| [rad/s] below ``max_hinge_speed``."""
    return bool(len(hands_hold) and all(hands_hold) and base_speed < max_speed and abs(hinge_speed) < max_hinge_speed)


def pose_reached(pos: np.ndarray, quat: np.ndarray, goal_pos: np.ndarray, goal_quat: np.ndarray,
                 tolerance: tuple[float, float]) -> bool:
    """Whether the pose (pos (3,), quat (4,)) is within ``tolerance`` (metres, radians: geodesic)
    of the goal pose."""
    return bool(np.linalg.norm(np.asarray(pos) - goal_pos) < tolerance[0]
                and frames.geodesic_angle(quat, goal_quat) < tolerance[1])


def placement(base_pos: np.ndarray, base_quat: np.ndarray, move: Sequence[float],
              lift: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The base's goal (pos (3,), quat (4,)): its pose shifted by ``move`` = (dx, dy, yaw) — x, y [m]
    and a turn [rad] about the world z — and raised ``lift`` [m]."""
    dx, dy, yaw = move
    pos = np.asarray(base_pos, dtype=np.float64) + [dx, dy, lift]
    return pos, frames.quat_of(Rotation.from_euler("z", yaw) * frames.rotation(base_quat))


def away_direction(wrist_pos: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(3,) the unit vector object ``centre`` → ``wrist_pos``."""
    away = np.asarray(wrist_pos, dtype=np.float64) - centre
    norm = np.linalg.norm(away)
    if not norm > 1e-9:
        raise ValueError("the wrist is at the object's centre: no direction to move away along")
    return away / norm


def release_targets(start: np.ndarray, open_fingers: np.ndarray, away_pos: np.ndarray, k: int, open_steps: int,
                    back_off_steps: int) -> np.ndarray:
    """(51,) PD targets of a releasing hand at phase step ``k``: from its joints at the release's
    start (``start`` (51,)), the fingers linearly to ``open_fingers`` (45,) over ``open_steps``,
    then the wrist position linearly to ``away_pos`` (3,) over ``back_off_steps``; the wrist's
    rotation held."""
    targets = np.array(start, dtype=np.float64)
    s = min(1.0, k / open_steps)
    targets[6:] = start[6:] + s * (open_fingers - start[6:])
    b = min(1.0, max(0, k - open_steps) / back_off_steps)
    targets[:3] = start[:3] + b * (away_pos - start[:3])
    return targets


def pregrasp_pose(wrist_pos: np.ndarray, wrist_quat: np.ndarray, centre: np.ndarray,
                  offset: float) -> tuple[np.ndarray, np.ndarray]:
    """A reference's pre-grasp wrist pose: its wrist (pos (3,), quat (4,)) moved ``offset`` [m]
    further along object ``centre`` → wrist (the thesis: "a linear translation in global space"),
    the rotation kept."""
    return wrist_pos + offset * away_direction(wrist_pos, centre), np.asarray(wrist_quat, dtype=np.float64)


def interpolate_pose(pos0: np.ndarray, quat0: np.ndarray, pos1: np.ndarray, quat1: np.ndarray,
                     s: float) -> tuple[np.ndarray, np.ndarray]:
    """The pose a fraction ``s`` (clipped to [0, 1]) of the way from (pos0, quat0) to (pos1, quat1):
    linear in position, slerp in rotation."""
    s = float(np.clip(s, 0.0, 1.0))
    turn = Slerp([0.0, 1.0], Rotation.concatenate([frames.rotation(quat0), frames.rotation(quat1)]))
    return (1 - s) * np.asarray(pos0, dtype=np.float64) + s * np.asarray(pos1), frames.quat_of(turn(s))


# ----------------------------------------------------------------------------------- plans

def check_plan(plan: ObjectPlan, pool) -> ObjectPlan:
    """``plan`` checked against the references of ``pool`` (an
    :class:`~hoi_gym.envs.artigrasp_episodes.ReferencePool` holding ``plan.object``): known
    agents, reference indices in range, ω̄ within the hinge limits, a finite move (ValueError
    naming the object and the field)."""
    if not isinstance(plan, ObjectPlan):
        raise TypeError(f"plan: expected an ObjectPlan, got {type(plan).__name__}")
    name = plan.object
    if name not in pool.assets:
        raise ValueError(f"plan: unknown object {name!r}; the pool holds {sorted(pool.assets)}")
    if not isinstance(plan.grasp, Mapping) or not plan.grasp:
        raise ValueError(f"{name}: grasp must map at least one agent to a grasp reference index")
    for agent, index in plan.grasp.items():
        checks.check_choice(f"{name}: grasp agent", agent, AGENTS)
        refs = pool.references(name, artigrasp_v0.AGENT_SIDES[agent], "grasp")
        checks.check_index(f"{name}: grasp reference of {agent}", index, len(refs))
    if not isinstance(plan.articulate, (tuple, list)) or len(plan.articulate) != 2:
        raise ValueError(f"{name}: articulate must be (agent, reference index), got {plan.articulate!r}")
    agent, index = plan.articulate
    checks.check_choice(f"{name}: articulate agent", agent, AGENTS)
    refs = pool.references(name, artigrasp_v0.AGENT_SIDES[agent], "articulate")
    checks.check_index(f"{name}: articulation reference of {agent}", index, len(refs))
    checks.check_in_range(f"{name}: angle", plan.angle, *pool.assets[name].limits)
    if len(plan.move) != 3:
        raise ValueError(f"{name}: move must be (dx, dy, yaw), got {plan.move!r}")
    for v in plan.move:
        checks.check_finite(f"{name}: move", v)
    return plan


def default_policies(controller: str = "PD+IK") -> dict[str, Policy]:
    """One scripted controller (a name of :data:`~hoi_gym.artigrasp_controllers.CONTROLLERS`) per hand."""
    cls = CONTROLLERS[checks.check_choice("controller", controller, tuple(CONTROLLERS))]
    return {agent: cls() for agent in AGENTS}


# ------------------------------------------------------------------------------------ runner

class PhaseView(HandView):
    """A :class:`~hoi_gym.artigrasp_controllers.HandView` whose ``steps`` count from the control
    step ``start`` of the hand's episode (a phase's start): a policy sees each phase as from step 0."""

    def __init__(self, env, agent: str, grasp_steps: int, start: int):
        super().__init__(env, agent, grasp_steps)
        self.start = start

    @property
    def steps(self) -> int:
        return self.core.steps - self.start


class _Sequence:
    """One object's sequence in ``env`` (reset by :meth:`run`), recording every control step."""

    def __init__(self, env, policies: Mapping[str, Policy], config: SequenceConfig, object_id: int, clock: float,
                 on_step: Callable[[str], None] | None):
        self.env, self.policies, self.cfg = env, policies, config
        self.object_id, self.clock, self.on_step = object_id, clock, on_step
        self.dt = env.config.timestep * env.config.frame_skip
        self.rows: list[tuple] = []
        self.results: list[PhaseResult] = []
        self.unstable = False
        self.holding: dict[str, np.ndarray] = {}  # agent -> the PD targets a hand not in the phase holds

    # ---------------------------------------------------------------- plumbing

    def _centre(self) -> np.ndarray:
        """The object's centre of mass now (WORLD (3,))."""
        scene = self.env.sim.scene
        return scene.data.subtree_com[scene.parts[self.plan.object].base].copy()

    def _record(self, phase: str) -> None:
        obj = self.env.articulation_state()
        q = {agent: self.env.cores[agent].hand_qpos() for agent in AGENTS}
        self.rows.append((q["left_hand"], q["right_hand"], obj.base_pos.copy(), obj.base_quat.copy(), obj.angle,
                          PHASES.index(phase), self.object_id, self.clock + len(self.rows) * self.dt))
        if self.on_step is not None:
            self.on_step(phase)

    def _step(self, phase: str, actions: dict[str, np.ndarray]) -> dict | None:
        """One control step with ``actions`` for some agents (the others hold); the infos, or None
        after a blow-up."""
        full = {}
        for agent in AGENTS:
            if agent in actions:
                full[agent] = check_action(actions[agent], f"the action of {agent!r}")
            elif agent in self.holding:
                full[agent] = target_action(HandView(self.env, agent, 0), self.holding[agent])
            else:  # HOLD_STATIC: the env ignores it
                full[agent] = np.zeros(self.env.action_space(agent).shape, np.float32)
        self.obs, _, _, _, infos = self.env.step(full)
        if infos[AGENTS[0]]["sim_unstable"]:
            self.unstable = True
            return None
        self._record(phase)
        return infos

    def _phase(self, phase: str, acting: Sequence[str], act: Callable[[int], dict], done: Callable[[int, dict], bool],
               minimum: int = 0) -> bool:
        """Run ``phase``: at its step k, ``act(k)`` gives the acting agents' actions, ``done(k,
        infos)`` (after at least ``minimum`` steps) ends it; the others hold their poses."""
        for agent in acting:
            self.holding.pop(agent, None)
        reached, k = False, 0
        if not self.unstable:
            while k < self.cfg.cap(phase):
                infos = self._step(phase, act(k))
                k += 1
                if infos is None:
                    break
                if k >= minimum and done(k, infos):
                    reached = True
                    break
        for agent in acting:  # from now on held where the phase left them
            if self.env.cores[agent].role.value != "hold_static":
                self.holding[agent] = self.env.cores[agent].hand_qpos()
        self.results.append(PhaseResult(self.plan.object, phase, reached, k))
        return reached

    def _policy_actions(self, views: Mapping[str, PhaseView]) -> dict[str, np.ndarray]:
        return {agent: self.policies[agent](view, self.obs[agent]) for agent, view in views.items()}

    # ---------------------------------------------------------------- phases

    def run(self, plan: ObjectPlan, pool, seed: int) -> None:
        self.plan = plan
        env, cfg = self.env, self.cfg
        grasping = list(plan.grasp)
        art_agent, art_index = plan.articulate
        roles = {agent: ("grasp" if agent in plan.grasp else "hold_static") for agent in AGENTS}
        refs = {agent: int(plan.grasp.get(agent, 0)) for agent in AGENTS}
        self.obs, _ = env.reset(seed=seed, options={"object": plan.object, "roles": roles, "references": refs})
        self._record("grasp")
        start = env.articulation_state()

        views = {agent: PhaseView(env, agent, cfg.cap("grasp"), env.cores[agent].steps) for agent in grasping}
        held = [0]

        def grasp_done(k, infos):
            obj = env.articulation_state()
            ok = grasp_stable([infos[a]["is_success"] for a in grasping], float(np.linalg.norm(obj.base_vel[:3])),
                              obj.angle_velocity, cfg.stable_speed, cfg.stable_hinge_speed)
            held[0] = count_held(held[0], ok)
            return held[0] >= cfg.stable_steps

        self._phase("grasp", grasping, lambda k: self._policy_actions(views), grasp_done)

        goal = placement(start.base_pos, start.base_quat, plan.move)
        for phase, target in (("lift", placement(start.base_pos, start.base_quat, plan.move, cfg.lift_height)),
                              ("place", goal)):
            if not self.unstable:
                for agent in grasping:
                    env.cores[agent].start_motion(target)
                views = {agent: PhaseView(env, agent, cfg.cap("grasp"), env.cores[agent].steps) for agent in grasping}
                self._phase(phase, grasping, lambda k: self._policy_actions(views),
                            lambda k, infos, target=target: pose_reached(*self._base_pose(), *target, cfg.pose_tolerance))

        self._release(grasping)
        self._approach(art_agent, pool.references(plan.object, artigrasp_v0.AGENT_SIDES[art_agent], "articulate")[art_index])
        view = {art_agent: PhaseView(env, art_agent, cfg.articulation_grasp_steps, env.cores[art_agent].steps)}
        held[0] = 0

        def turned(k, infos):
            held[0] = count_held(held[0], abs(plan.angle - env.articulation_state().angle) < cfg.angle_tolerance)
            return held[0] >= cfg.stable_steps

        self._phase("articulate", [art_agent], lambda k: self._policy_actions(view), turned)

    def _base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        obj = self.env.articulation_state()
        return obj.base_pos, obj.base_quat

    def _release(self, grasping: list[str]) -> None:
        env, cfg = self.env, self.cfg
        plan = {}
        if not self.unstable:
            centre = self._centre()
            for agent in grasping:
                core = env.cores[agent]
                # the motion module lets go of the wrist, and guidance does not hold it: the release moves it
                env.set_reference(agent, core.reference, "grasp", guided=False)
                q = core.hand_qpos()
                away = q[:3] + cfg.back_off * away_direction(q[:3], centre)
                plan[agent] = (q, pregrasp_fingers(core.reference, core.limits), away)
        views = {agent: HandView(env, agent, 0) for agent in grasping}

        def act(k):
            return {agent: target_action(views[agent], release_targets(q, fingers, away, k, cfg.open_steps,
                                                                       cfg.back_off_steps))
                    for agent, (q, fingers, away) in plan.items()}

        def done(k, infos):
            return all(np.linalg.norm(env.cores[agent].hand_qpos()[:3] - away) < cfg.pose_tolerance[0]
                       and not np.any(infos[agent]["achieved_contacts"]) for agent, (_, _, away) in plan.items())

        self._phase("release", grasping, act, done, cfg.open_steps + cfg.back_off_steps)

    def _approach(self, agent: str, reference: GraspReference) -> None:
        env, cfg = self.env, self.cfg
        core = env.cores[agent]
        if not self.unstable:
            env.set_reference(agent, reference, "articulate", self.plan.angle)
            goal = core.goal.grasp  # the reference in its part's frame
            wrist = compose(*HandView(env, agent, 0).part_pose(), goal.wrist_pos, goal.wrist_quat)
            pre_pos, pre_quat = pregrasp_pose(*wrist, self._centre(), cfg.pregrasp_offset)
            q0 = core.hand_qpos()
            pos0, quat0 = q0[:3], frames.quat_from_euler_xyz(q0[3:6])
            fingers = pregrasp_fingers(reference, core.limits)
        view = HandView(env, agent, 0)

        def act(k):
            s = (k + 1) / cfg.approach_steps
            pos, quat = interpolate_pose(pos0, quat0, pre_pos, pre_quat, s)
            q = core.hand_qpos()
            targets = np.concatenate([wrist_targets(pos, quat, q), q0[6:] + min(1.0, s) * (fingers - q0[6:])])
            return {agent: target_action(view, targets)}

        def done(k, infos):
            q = core.hand_qpos()
            return pose_reached(q[:3], frames.quat_from_euler_xyz(q[3:6]), pre_pos, pre_quat, cfg.approach_tolerance)

        self._phase("approach", [agent], act, done, cfg.approach_steps)


def pregrasp_fingers(reference: GraspReference, limits: np.ndarray) -> np.ndarray:
    """(45,) the pre-grasp finger pose of ``reference``: that of its start (D-Grasp's ``qpos_reset``,
    else the median pre-grasp; :func:`hoi_gym.tasks.dgrasp.start_pose` without noise)."""
    rng = np.random.default_rng(0)  # unused: no noise
    return dgrasp.start_pose("pregrasp", reference, reference.object_pos, limits, rng, 0.0, 0.0, 0.0)[6:]


@dataclass
class Rollout:
    """A chained sequence: its :class:`Track`, the :class:`PhaseResult` of every phase, whether the
    physics blew up, the final angle and base displacement [m] per object, and ω̄ per object."""

    track: Track
    phases: list[PhaseResult]
    unstable: bool
    finals: list[dict] = field(default_factory=list)


def run_chain(plans: Sequence[ObjectPlan], policies: Mapping[str, Policy] | None = None,
              config: SequenceConfig = SequenceConfig(), seed: int = 0, env=None,
              on_step: Callable[[object, str], None] | None = None) -> Rollout:
    """The planner: the objects of ``plans`` (each checked by :func:`check_plan`) in order, each
    one object's sequence in ``env`` (default: a parallel env on the plans' objects with
    :data:`SEQUENCE_ENV`), its episode seeded ``seed`` + its index; ``policies``: agent -> per-hand
    policy (default :func:`default_policies`); ``on_step(env, phase)`` after the reset and every
    step (e.g. to render). Stops after a blow-up."""
    if isinstance(plans, ObjectPlan) or not plans:
        raise ValueError("plans: expected a non-empty list of ObjectPlan")
    config.validate()
    objects = list(dict.fromkeys(p.object for p in plans))  # the env's; the track names one per plan
    pool = episode_pool(objects, SEQUENCE_ENV["split"] if env is None else env.config.split)  # the env's references
    for plan in plans:
        check_plan(plan, pool)
    policies = default_policies() if policies is None else dict(policies)
    if set(policies) != set(AGENTS) or not all(callable(p) for p in policies.values()):
        raise ValueError(f"policies: expected a callable per agent {list(AGENTS)}")
    own = env is None
    if own:
        env = artigrasp_v0.parallel_env(objects=tuple(objects), **SEQUENCE_ENV)
    rows, phases, finals, unstable, clock = [], [], [], False, 0.0
    try:
        for i, plan in enumerate(plans):
            seq = _Sequence(env, policies, config, i, clock, None if on_step is None else (lambda ph: on_step(env, ph)))
            seq.run(plan, pool, seed + i)
            rows += seq.rows
            phases += seq.results
            clock = rows[-1][-1] + seq.dt
            obj = np.array([r[2] for r in seq.rows])
            finals.append({"object": plan.object, "target_angle": plan.angle, "final_angle": seq.rows[-1][4],
                           "start_angle": seq.rows[0][4],
                           "base_displacement": float(np.linalg.norm(obj[-1] - obj[0]))})
            if seq.unstable:
                unstable = True
                break
    finally:
        if own:
            env.close()
    columns = list(zip(*rows))
    track = Track([p.object for p in plans], *(np.array(c, np.float64) for c in columns[:5]),
                  np.array(columns[5], np.int64), np.array(columns[6], np.int64), np.array(columns[7], np.float64))
    return Rollout(track, phases, unstable, finals)


# --------------------------------------------------------------------------------- the 4D file

_SHAPES = {"left": (None, 51), "right": (None, 51), "base_pos": (None, 3), "base_quat": (None, 4), "angle": (None,),
           "phase": (None,), "object": (None,), "time": (None,)}


def save_track(path: str | Path, track: Track) -> None:
    """Write ``track`` to ``path`` (.npz, atomically): the arrays of :class:`Track`, ``objects``
    and ``phases`` (the names the ids index), ``format`` and ``version``."""
    check_track(track, "track")
    arrays = {name: getattr(track, name) for name in _SHAPES}
    save_npz_atomic(path, {**arrays, "objects": np.array(track.objects, dtype=str), "phases": np.array(PHASES),
                           "format": np.array(FORMAT), "version": np.array(VERSION)})


def load_track(path: str | Path) -> Track:
    """The :class:`Track` of a file :func:`save_track` wrote; ValueError naming the file and the
    problem for anything else (not an .npz, another format or version, a missing or extra entry,
    a wrong shape, dtype or length, non-finite values, non-unit quaternions, ids out of range,
    time going back)."""
    data = read_npz(Path(path), "4D sequence file")
    fmt = str(data["format"]) if "format" in data and data["format"].shape == () else None
    if fmt != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} file (format entry {fmt!r})")
    if "version" not in data or data["version"].shape != () or int(data["version"]) != VERSION:
        raise ValueError(f"{path}: {FORMAT} version {data.get('version')!r}, this reader reads version {VERSION}")
    expected = set(_SHAPES) | {"objects", "phases", "format", "version"}
    if set(data) != expected:
        raise ValueError(f"{path}: entries {sorted(data)}, expected {sorted(expected)}")
    if tuple(str(p) for p in data["phases"]) != PHASES:
        raise ValueError(f"{path}: phases {data['phases'].tolist()}, this reader's are {list(PHASES)}")
    if data["objects"].dtype.kind != "U" or data["objects"].ndim != 1:
        raise ValueError(f"{path}: objects must be a list of names")
    track = Track([str(o) for o in data["objects"]], *(data[name] for name in _SHAPES))
    check_track(track, str(path))
    return track


def check_track(track: Track, label: str) -> None:
    """ValueError naming ``label`` unless ``track`` is a well-formed :class:`Track`."""
    n = len(track.time)
    if n == 0:
        raise ValueError(f"{label}: an empty track")
    for name, shape in _SHAPES.items():
        value = getattr(track, name)
        if not isinstance(value, np.ndarray) or value.shape != (n, *shape[1:]):
            raise ValueError(f"{label}: {name} must have shape {(n, *shape[1:])}, got "
                             f"{getattr(value, 'shape', type(value).__name__)}")
        integer = name in ("phase", "object")
        if (value.dtype.kind in "iu") != integer or (not integer and value.dtype.kind != "f"):
            raise ValueError(f"{label}: {name} has dtype {value.dtype}, expected {'integers' if integer else 'floats'}")
        if not integer and not np.isfinite(value).all():
            raise ValueError(f"{label}: {name} has non-finite values")
    if np.abs(np.linalg.norm(track.base_quat, axis=1) - 1).max() > checks.QUAT_TOLERANCE:
        raise ValueError(f"{label}: base_quat rows must be unit quaternions")
    for name, count in (("phase", len(PHASES)), ("object", len(track.objects))):
        ids = getattr(track, name)
        if ids.min() < 0 or ids.max() >= count:
            raise ValueError(f"{label}: {name} ids must lie in [0, {count}), got {ids.min()}..{ids.max()}")
    if np.any(np.diff(track.time) <= 0):
        raise ValueError(f"{label}: time must increase step by step")
