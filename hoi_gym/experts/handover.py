"""The handover expert (SPEC §3 stage 1's demonstrator; the thesis: ACRONYM grasps filtered against
the hand + the OMG planner, standoff 0.08 m): pure planning on the simulator's state, no learning.

Each plan, on the object's and the human hand's current poses:
1. grasps: antipodal parallel-jaw grasps of the object's mesh (:func:`hoi_gym.grasps.antipodal.sample_grasps`,
   once per object, object frame), each also as its 180° twin about the approach axis (the
   gripper is symmetric), placed at the object's pose;
2. ranking before collision tests: approach from the robot's side (the approach axis along the
   line from the arm's shoulder to the grasp), little turn from the end-effector's orientation;
3. in that order, batch by batch, the first grasps that pass: the open gripper clear of the object
   at the grasp (``object_clearance``), of the table at the grasp and the standoff, and, hand-aware,
   of the human hand by ``hand_clearance`` at the grasp, at the standoff (the env's ``grasp_standoff`` back
   along the approach) and along the straight path there from the end-effector; within the batch
   the largest hand clearance (capped at ``clearance_cap``) wins;
4. motion: towards the standoff (through a via point farther back along the approach when the straight
   path passes the hand), one delta-pose action per step (:func:`hoi_gym.robot.target_to_action`;
   the env's IK respects joint and velocity limits and self-collision); within ``pos_tolerance``
   and ``rot_tolerance`` of the standoff, or stalled near it, the expert asks for the grasp phase
   (:func:`hoi_gym.envs.handover.grasp_and_retreat`: the env's ``grasp_standoff`` forward, close, retreat).

Settings: sequential, it plans once, when the robot may move (the human has stopped); simultaneous,
it re-plans every step against the moving hand, keeping its grasp while it stays feasible and is
not beaten by ``switch_margin``, and grasps only once the object moves slower than ``grasp_speed``.
``hand_aware=False`` is the "no hand awareness" baseline (no hand test, no hand clearance ranking).

Entry points for imitation learning (SPEC §3 stage 1): :meth:`HandoverExpert.label` (DAgger: the
expert's action for the env's current state, whoever brought it there), ``act(..., drives=False)``
(asked while another policy drives: its grasp decision, without giving up its grasp when that policy
stalls) and :func:`dart_perturb` (DART: noise on the executed action, the clean one stays the label).
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hoi_gym import checks, frames
from hoi_gym.envs.handover import IK_ITERATIONS, IK_LM_DAMPING, HandoverEnv
from hoi_gym.grasps.antipodal import JawGrasps, sample_grasps
from hoi_gym.objects import load_object
from hoi_gym.robot import PandaController, target_to_action
from hoi_gym.robot.ik import ACTION_DIM, MAX_ROTATION, MAX_TRANSLATION
from hoi_gym.robot.layout import ACTION_PERIOD, GOAL_CENTER, PANDA_BASE_POS
from hoi_gym.robot.panda import JOINT_LIMITS
from hoi_gym.sim.clearance import GripperProbe
from hoi_gym.sim.collision import collision_geoms
from hoi_gym.tasks.handover import approach_waypoints

SHOULDER = np.array(PANDA_BASE_POS) + (0.0, 0.0, 0.333)  # joint 2's axis height above the base (Franka's URDF)
_FLIP = np.diag([-1.0, -1.0, 1.0])  # 180° about the approach axis: the gripper's twin


@dataclass(frozen=True)
class ExpertConfig:
    """The expert's settings (module docstring); lengths in m, angles in rad, speeds in m/s."""

    hand_aware: bool = True
    n_points: int = 1024  # surface points drawn for antipodal pairs, per object
    n_approach: int = 8  # approach axes per pair
    max_grasps: int = 1200  # object-frame grasps kept per object (a random subset)
    friction: float = 0.5  # friction-cone coefficient of the antipodal test
    min_alignment: float = 0.2  # least cos between the approach and the shoulder-to-grasp line
    hand_clearance: float = 0.01  # [m] at the standoff, the grasp and the retreat's first ``retreat_checks``
    object_clearance: float = 0.001
    table_clearance: float = 0.01
    clearance_cap: float = 0.05
    retreat_checks: tuple[float, ...] = (0.03, 0.06, 0.1)  # hand-aware: retreat distances tested [m]
    via_distance: float = 0.12  # the via point's distance behind the standoff
    batch: int = 24  # grasps collision-tested per batch, in rank order
    max_batches: int = 40  # batches tested per plan before it gives up (no feasible grasp)
    max_ik_checks: int = 16  # reachability checks per plan
    retry_angle: float = 0.3  # grasps turned less than this from one found unreachable are not checked
    reach_tolerance: float = 0.005  # largest IK position error at the standoff and the grasp [m]; 10x in rad
    limit_margin: float = 0.03  # least distance of every joint from its limits at the grasp [rad]
    pos_tolerance: float = 0.01
    rot_tolerance: float = 0.1
    stall_distance: float = 0.03  # stalled this close to the standoff: grasp anyway; farther: another grasp
    stall_steps: int = 3  # steps of under 2 mm progress that make a stall
    switch_margin: float = 0.2  # simultaneous: the score a new grasp must beat the kept one by
    retry_steps: int = 10  # simultaneous: steps between searches while none finds a grasp
    replan_batches: int = 2  # simultaneous: batches a re-plan tests while a grasp is kept
    grasp_speed: float = 0.05  # simultaneous: grasp only once the object moves slower ...
    wait_distance: float = 0.25  # ... and wait this far behind the standoff while it moves faster
    seed: int = 0  # grasp sampling (per object, with the object's name)

    def __post_init__(self):
        checks.check_bool("hand_aware", self.hand_aware)
        for name in ("n_points", "n_approach", "max_grasps", "batch", "max_batches", "max_ik_checks", "stall_steps",
                     "retry_steps", "replan_batches"):
            checks.check_int(name, getattr(self, name), 1)
        for name in ("friction", "hand_clearance", "table_clearance", "clearance_cap", "via_distance",
                     "pos_tolerance", "rot_tolerance", "stall_distance", "grasp_speed", "switch_margin",
                     "object_clearance", "reach_tolerance", "limit_margin", "retry_angle", "wait_distance"):
            checks.check_non_negative(name, getattr(self, name))
        checks.check_in_range("min_alignment", self.min_alignment, -1.0, 1.0)
        checks.check_int("seed", self.seed, 0)


@dataclass(frozen=True)
class Plan:
    """A chosen grasp: its index in the object-frame set (twins: ``n + i``) and, world frame at
    planning, the standoff pose and the waypoints (k, 3) / (k, 4) left to reach it."""

    grasp: int
    score: float
    standoff_pos: np.ndarray
    standoff_quat: np.ndarray
    waypoints_pos: np.ndarray
    waypoints_quat: np.ndarray


class HandoverExpert:
    """The handover expert as a policy: ``reset(env)`` at each episode start, then
    ``act(obs, env) -> (action (6,) float32 in [-1, 1], grasp: bool)``; on ``grasp`` run the grasp phase."""

    def __init__(self, config: ExpertConfig | None = None):
        self.config = config or ExpertConfig()
        if not isinstance(self.config, ExpertConfig):
            raise TypeError(f"config must be an ExpertConfig, got {type(self.config).__name__}")
        self._grasps: dict[str, JawGrasps] = {}
        self._probes: dict[int, tuple[GripperProbe, PandaController]] = {}
        self.plan: Plan | None = None

    @property
    def name(self) -> str:
        return "expert" if self.config.hand_aware else "expert (no hand awareness)"

    def reset(self, env: HandoverEnv) -> None:
        """Forget the last episode's plan; sample the object's grasps the first time it is seen."""
        env = env.unwrapped
        self.plan, self._planned, self._last_ee, self._stalled, self._last_object = None, False, None, 0, None
        self._blocked: list[np.ndarray] = []  # world rotations of grasps the arm got stuck on
        self._wait = 0  # simultaneous: steps until the next search after a failed one
        self._object_grasps(env.human_scene.object_name)

    def act(self, obs: dict, env: HandoverEnv, drives: bool = True) -> tuple[np.ndarray, bool]:
        """The next action and whether to run the grasp phase now (module docstring). Zero action
        while the robot may not move (sequential, before the human stops) or no grasp is feasible.
        ``drives=False``: another policy moves the arm (a learned actor asking for the grasp decision,
        or DAgger); a stall far from the standoff is then that policy's, and the grasp is kept."""
        env = env.unwrapped
        if not env.robot_active:
            return np.zeros(ACTION_DIM, np.float32), False
        c = self.config
        object_pos = env.object_pose()[0]
        moving = self._last_object is not None and np.linalg.norm(object_pos - self._last_object) > \
            c.grasp_speed * ACTION_PERIOD
        ee_pos, ee_quat = env.ee_pose()
        progress = np.inf if self._last_ee is None else np.linalg.norm(ee_pos - self._last_ee)
        self._last_object, self._last_ee = object_pos, ee_pos
        self._stalled = self._stalled + 1 if progress < 0.002 else 0
        if drives and self.plan is not None and self._stalled >= c.stall_steps and \
                np.linalg.norm(self.plan.standoff_pos - ee_pos) >= c.stall_distance:
            # stuck far from the standoff (a joint limit the kinematic check did not foresee): another grasp
            self._blocked.append(frames.matrix(self.plan.standoff_quat))
            self.plan, self._planned, self._stalled = None, False, 0
        if env.setting == "simultaneous":
            self._wait -= 1
            if self.plan is not None or self._wait <= 0:
                self.plan = self._replan(env)
                # no grasp now: search again only every ``retry_steps`` (a failed search tests every candidate)
                self._wait = c.retry_steps if self.plan is None else 0
        elif self.plan is None and not self._planned:
            self.plan, self._planned = self._replan(env), True  # sequential: nothing moves until the robot does
        if self.plan is None:
            return np.zeros(ACTION_DIM, np.float32), False
        plan = self.plan
        error_pos = np.linalg.norm(plan.standoff_pos - ee_pos)
        arrived = (error_pos < c.pos_tolerance and _angle(ee_quat, plan.standoff_quat) < c.rot_tolerance) or \
            (self._stalled >= c.stall_steps and error_pos < c.stall_distance)
        if arrived and not moving:
            return np.zeros(ACTION_DIM, np.float32), True
        if moving:  # the human is still carrying it: wait behind the standoff, out of the hand's way
            back = plan.standoff_pos - c.wait_distance * frames.matrix(plan.standoff_quat)[:, 2]
            return target_to_action(ee_pos, ee_quat, back, plan.standoff_quat).astype(np.float32), False
        return self._towards(ee_pos, ee_quat), False

    def label(self, env: HandoverEnv) -> np.ndarray | None:
        """DAgger's relabelling: the expert's action (6,) from the env's current state towards its
        plan's standoff, the path to it drawn anew from here (through the via point when the straight
        line passes the hand); without a plan, towards a grasp planned from here; None when no grasp
        is feasible. The expert's own plan is left as it was. (Not a full re-plan with a plan: from
        mid-approach states the IK check ends at a joint limit, so it failed on 4 of 5 of them.)"""
        env = env.unwrapped
        kept = self.plan
        try:
            if kept is None:
                self.plan = self._replan(env)
                if self.plan is None:
                    return None
            else:
                ee_pos, ee_quat = env.ee_pose()
                way_pos, way_rot = self._path(env, ee_pos, frames.matrix(ee_quat), kept.standoff_pos,
                                              frames.matrix(kept.standoff_quat))
                self.plan = dataclasses.replace(kept, waypoints_pos=way_pos, waypoints_quat=_quats(way_rot))
            return self._towards(*env.ee_pose())
        finally:
            self.plan = kept

    # ------------------------------------------------------------------ planning

    def _object_grasps(self, name: str) -> JawGrasps:
        if name not in self._grasps:
            c = self.config
            rng = np.random.default_rng([c.seed, zlib.crc32(name.encode())])
            grasps = sample_grasps(load_object(name).visual, rng, c.n_points, c.n_approach, c.friction)
            if len(grasps) > c.max_grasps:
                grasps = grasps.subset(np.sort(rng.choice(len(grasps), c.max_grasps, replace=False)))
            # the twins: the same end-effector position (the approach axis is kept), x and y reversed
            self._grasps[name] = JawGrasps(np.concatenate([grasps.pos, grasps.pos]),
                                           np.concatenate([grasps.rot, grasps.rot @ _FLIP]),
                                           np.concatenate([grasps.center, grasps.center]),
                                           np.concatenate([grasps.width, grasps.width]))
        return self._grasps[name]

    def _tools(self, env: HandoverEnv) -> tuple[GripperProbe, PandaController]:
        """The collision probe and a copy of the env's IK (same iterations and damping) of the env's model."""
        key = id(env.model)
        if key not in self._probes:
            self._probes[key] = (GripperProbe(env.model, env.panda),
                                 PandaController(env.model, env.panda, iterations=IK_ITERATIONS, lm_damping=IK_LM_DAMPING))
        return self._probes[key]

    def _reachable(self, env: HandoverEnv, ik: PandaController, standoff_pos, grasp_pos, rot) -> bool:
        """Whether the env's IK, given one action's worth of target at a time (straight line, slerped
        rotation) from the end-effector to the standoff and then the grasp phase's forward
        waypoints, ends within ``reach_tolerance`` of the grasp with every joint ``limit_margin``
        inside its limits (kinematic: the arm's PD lag is left out)."""
        c = self.config
        ee_pos, ee_quat = env.ee_pose()
        targets = _interpolate(ee_pos, ee_quat, standoff_pos, _quat(rot))
        forward = approach_waypoints(standoff_pos, rot, env.grasp_standoff)
        joints = None
        for pos, quat in [*targets, *((p, targets[-1][1]) for p in forward)]:
            joints = ik.joint_targets(env.data, pos, quat, start=joints)
        error_pos, error_rot = ik.residual()
        if error_pos > c.reach_tolerance or error_rot > 10 * c.reach_tolerance:
            return False
        lo, hi = np.array(JOINT_LIMITS).T
        return bool(((joints - lo) > c.limit_margin).all() and ((hi - joints) > c.limit_margin).all())

    def _replan(self, env: HandoverEnv) -> Plan | None:
        """The best feasible grasp now (module docstring, steps 2-3); hand-aware, where none keeps
        ``hand_clearance`` from the hand, the clearest that does not touch it; None if none."""
        plan = self._search(env, self.config.hand_clearance, self.config.retreat_checks)
        if plan is None and self.config.hand_aware:
            plan = self._search(env, 0.0, ())
        return plan

    def _search(self, env: HandoverEnv, hand_clearance: float, retreat_checks: tuple[float, ...]) -> Plan | None:
        """:meth:`_replan` with the given least hand clearance [m], tested also at the given retreat distances."""
        c, m, d = self.config, env.model, env.data
        object_pos, object_quat = env.object_pose()
        grasps = self._object_grasps(env.human_scene.object_name).transformed(
            object_pos, Rotation.from_quat(object_quat, scalar_first=True).as_matrix())
        ee_pos, ee_quat = env.ee_pose()
        ee_rot = Rotation.from_quat(ee_quat, scalar_first=True).as_matrix()
        line = grasps.center - SHOULDER
        alignment = np.einsum("ki,ki->k", grasps.rot[:, :, 2], line / np.linalg.norm(line, axis=1, keepdims=True))
        turn = np.arccos(np.clip((np.einsum("ij,kij->k", ee_rot, grasps.rot) - 1) / 2, -1.0, 1.0))
        prescore = alignment - 0.3 * turn / np.pi
        standoff = grasps.pos - env.grasp_standoff * grasps.rot[:, :, 2]  # the env's grasp phase: 0.08 m (SPEC)
        away = GOAL_CENTER - grasps.pos
        away /= np.linalg.norm(away, axis=1, keepdims=True)
        retreat = [grasps.pos + t * away for t in retreat_checks]
        approach = [standoff + f * (grasps.pos - standoff) for f in (0.0, 1 / 3, 2 / 3)]
        probe, ik = self._tools(env)
        checks_left, unreachable = c.max_ik_checks, list(self._blocked)
        object_geoms = collision_geoms(m, [env.object_body])
        hand_geoms = collision_geoms(m, env.hand.link_bodies)
        table_geoms = np.array([env.table_geom])
        kept = self.plan.grasp if self.plan is not None else None
        order = [i for i in np.argsort(-prescore) if alignment[i] >= c.min_alignment]
        if kept is not None and kept in order:  # simultaneous: test the kept grasp first
            order.remove(kept)
            order.insert(0, kept)
        best: tuple[float, int, np.ndarray, np.ndarray] | None = None
        # what the last plan tested: why a plan fails
        stats = self.stats = {"candidates": len(order), "tested": 0, "object": 0, "table": 0, "hand": 0, "ik": 0,
                              "reachable": 0}
        batches = c.replan_batches if kept is not None else c.max_batches
        for start in range(0, min(len(order), batches * c.batch), c.batch):
            batch = np.array(order[start:start + c.batch])
            ok = probe.distances(d, grasps.pos[batch], grasps.rot[batch], object_geoms, 0.01) >= c.object_clearance
            stats["tested"] += len(batch)
            stats["object"] += int(ok.sum())
            for pos in (grasps.pos, standoff):
                ok &= probe.distances(d, pos[batch], grasps.rot[batch], table_geoms, 0.02) >= c.table_clearance
            stats["table"] += int(ok.sum())
            score = prescore[batch].copy()
            if c.hand_aware:  # along the approach from the standoff, at the grasp, along the first of the retreat
                clearance = np.min([probe.distances(d, pos[batch], grasps.rot[batch], hand_geoms, c.clearance_cap)
                                    for pos in (*approach, grasps.pos, *retreat)], axis=0)
                for opening in (grasps.width[batch] * 0.75, grasps.width[batch] / 2):  # the fingers closing on it
                    clearance = np.minimum(clearance, probe.distances(d, grasps.pos[batch], grasps.rot[batch],
                                                                      hand_geoms, c.clearance_cap, opening))
                ok &= clearance > hand_clearance
                score += 0.5 * clearance / c.clearance_cap
            stats["hand"] += int(ok.sum())
            score[batch == kept] += c.switch_margin  # simultaneous: keep the grasp unless beaten by the margin
            for k in np.flatnonzero(ok)[np.argsort(-score[ok])]:
                i = int(batch[k])
                if checks_left == 0:
                    break
                # an orientation near one the IK already failed on fails too: spend the checks on others
                if any(_turn(grasps.rot[i], r) < c.retry_angle for r in unreachable):
                    continue
                checks_left -= 1
                stats["ik"] += 1
                if not self._reachable(env, ik, standoff[i], grasps.pos[i], grasps.rot[i]):
                    unreachable.append(grasps.rot[i])
                else:
                    stats["reachable"] += 1
                    best = (float(score[k]), i, *self._path(env, ee_pos, ee_rot, standoff[i], grasps.rot[i]))
                    break
            if best is not None or checks_left == 0:
                break
        if best is None:
            return None
        score, i, way_pos, way_rot = best
        return Plan(i, score, standoff[i], _quat(grasps.rot[i]), way_pos, _quats(way_rot))

    def _path(self, env: HandoverEnv, ee_pos: np.ndarray, ee_rot: np.ndarray, standoff_pos: np.ndarray,
              rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Waypoints (k, 3), rotations (k, 3, 3) to the standoff: the standoff alone when the straight
        path is clear of the hand (or the expert is not hand-aware), else a via point farther back first."""
        if not self.config.hand_aware or self._clear(env, ee_pos, ee_rot, standoff_pos, rot):
            return standoff_pos[None], rot[None]
        via = standoff_pos - self.config.via_distance * rot[:, 2]
        return np.stack([via, standoff_pos]), np.stack([rot, rot])

    def _clear(self, env: HandoverEnv, ee_pos, ee_rot, pos, rot, samples: int = 6) -> bool:
        """Whether the gripper stays ``hand_clearance`` from the hand on the straight path (positions
        linear, rotation slerped) from the end-effector to (pos, rot)."""
        f = np.linspace(0.0, 1.0, samples + 1)[1:]
        rots = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([ee_rot, rot])))(f).as_matrix()
        d = self._tools(env)[0].distances(env.data, ee_pos + f[:, None] * (pos - ee_pos), rots,
                                       collision_geoms(env.model, env.hand.link_bodies), self.config.hand_clearance)
        return bool((d >= self.config.hand_clearance).all())

    def _towards(self, ee_pos: np.ndarray, ee_quat: np.ndarray) -> np.ndarray:
        """The action towards the plan's next waypoint (dropping the via point once it is reached)."""
        plan = self.plan
        if len(plan.waypoints_pos) > 1 and np.linalg.norm(plan.waypoints_pos[0] - ee_pos) < 2 * self.config.pos_tolerance:
            self.plan = plan = Plan(plan.grasp, plan.score, plan.standoff_pos, plan.standoff_quat,
                                    plan.waypoints_pos[1:], plan.waypoints_quat[1:])
        action = target_to_action(ee_pos, ee_quat, plan.waypoints_pos[0], plan.waypoints_quat[0])
        return action.astype(np.float32)


def dart_perturb(action: np.ndarray, rng: np.random.Generator, translation: float = 0.04,
                 rotation: float = 0.2) -> np.ndarray:
    """DART's perturbation of an executed action (6,): uniform noise of up to ``translation`` [m] per
    axis and ``rotation`` [rad] per angle (SPEC §3: ±0.04 m / ±0.2 rad), clipped to [-1, 1]."""
    action = np.asarray(action, dtype=np.float64)
    if action.shape != (ACTION_DIM,):
        raise ValueError(f"action: expected shape ({ACTION_DIM},), got {action.shape}")
    scale = np.repeat([translation / MAX_TRANSLATION, rotation / MAX_ROTATION], 3)
    return np.clip(action + rng.uniform(-scale, scale), -1.0, 1.0).astype(np.float32)


def _interpolate(pos_a, quat_a, pos_b, quat_b) -> list[tuple[np.ndarray, np.ndarray]]:
    """Poses from a (excluded) to b (included) on the straight line and the slerp, spaced so that
    each step fits one action (``MAX_TRANSLATION`` per axis, ``MAX_ROTATION`` of turn)."""
    turn = _angle(quat_a, quat_b)
    n = max(1, int(np.ceil(max(np.abs(pos_b - pos_a).max() / MAX_TRANSLATION, turn / MAX_ROTATION))))
    f = np.arange(1, n + 1) / n
    rots = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([quat_a, quat_b]), scalar_first=True))(f)
    return list(zip(pos_a + f[:, None] * (pos_b - pos_a), rots.as_quat(scalar_first=True)))


def _turn(rot_a: np.ndarray, rot_b: np.ndarray) -> float:
    """The angle [rad] between two rotation matrices (3, 3)."""
    return float(np.arccos(np.clip((np.trace(rot_a.T @ rot_b) - 1) / 2, -1.0, 1.0)))


def _quat(rot: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(rot).as_quat(scalar_first=True)


def _quats(rots: np.ndarray) -> np.ndarray:
    """(k, 4) wxyz quaternions of rotation matrices (k, 3, 3)."""
    return np.array([_quat(r) for r in rots])


def _angle(quat_a: np.ndarray, quat_b: np.ndarray) -> float:
    return float(2 * np.arccos(min(1.0, abs(float(np.dot(quat_a, quat_b))))))
