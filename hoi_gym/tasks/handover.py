"""Handover (SPEC §3) rules as pure functions: the object's release and the episode status, exactly as
HandoverSim (NVlabs/handover-sim ``handover_env.py``, ``benchmark_wrapper.py``), on per-step facts an
environment reads from its simulation.

Release: the human lets go once, for ``RELEASE_TIME`` in a row, either both Panda fingers touch the
object inside their pad regions (active), or the robot touches the object with neither finger
inside its pad region (passive: the robot pushes the object). Status, each step (several may be
set at once, as HandoverSim's bit flags): CONTACT on any robot–human-hand contact, at any time;
after the release, DROP (sticky) once the object is not held by both fingers and touches the table
or another object or is below the table top; SUCCESS once both fingers hold it and the Panda hand
link is within the goal sphere for ``SUCCESS_TIME`` in a row; TIMEOUT at ``MAX_TIME`` unless
SUCCESS. Forces count when > 0 (HandoverSim's thresholds are 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntFlag

import numpy as np

from hoi_gym.robot.layout import GOAL_CENTER, GOAL_RADIUS, TABLE_TOP_Z

PAD_REGION = ((-0.011, 0.011), (-0.009, 0.009), (0.0, 0.055))  # x, y, z ranges in a finger link's frame [m]
RELEASE_TIME = 0.1  # [s]
SUCCESS_TIME = 0.1  # [s]
MAX_TIME = 13.0  # [s]
N_POINTS = 1024
N_OBJECT_POINTS = 896  # of N_POINTS when the hand is seen too
GRASP_STANDOFF = 0.08  # [m] along the gripper's approach axis (the hand frame's z)
GRASP_WAYPOINTS = 4
CLOSE_TIME = 0.5  # [s]
RETREAT_STEP = 0.03  # [m]


class Status(IntFlag):
    """HandoverSim's episode status bits; 0 (``RUNNING``) while none is set."""

    RUNNING = 0
    SUCCESS = 1
    CONTACT = 2
    DROP = 4
    TIMEOUT = 8


def status_name(status: Status) -> str:
    """'running', 'success', or the failures joined by '+' ('contact', 'drop', 'timeout', 'contact+drop')."""
    if status == Status.RUNNING:
        return "running"
    return "+".join(s.name.lower() for s in (Status.SUCCESS, Status.CONTACT, Status.DROP, Status.TIMEOUT) if s in status)


def in_pad_region(points: np.ndarray) -> np.ndarray:
    """(k,) bool: which contact points (k, 3), in a finger link's frame, lie strictly inside its pad region."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    inside = np.ones(len(p), bool)
    for axis, (lo, hi) in enumerate(PAD_REGION):
        inside &= (p[:, axis] > lo) & (p[:, axis] < hi)
    return inside


@dataclass(frozen=True)
class ReleaseCounters:
    """Consecutive steps of the active (both pads) and passive (pushed) release conditions."""

    active: int = 0
    passive: int = 0


def release_step(counters: ReleaseCounters, pads_touched: tuple[bool, bool], robot_touches_object: bool,
                 steps_needed: int) -> tuple[ReleaseCounters, bool]:
    """One step of the release rule: ``pads_touched`` (left, right): each finger touches the object
    inside its pad region; ``robot_touches_object``: any robot link does. Returns the updated
    counters and whether the object is released now (either counter reached ``steps_needed``)."""
    active = counters.active + 1 if all(pads_touched) else 0
    passive = counters.passive + 1 if robot_touches_object and not any(pads_touched) else 0
    return ReleaseCounters(active, passive), active >= steps_needed or passive >= steps_needed


@dataclass(frozen=True)
class StatusState:
    """What the status rule remembers between steps: the object has dropped (sticky), and the
    consecutive steps held inside the goal."""

    dropped: bool = False
    success_steps: int = 0


def status_step(state: StatusState, *, human_contact: bool, released: bool, fingers_hold: bool,
                object_touches_table_or_other: bool, object_z: float, hand_pos: np.ndarray, steps: int,
                success_steps_needed: int, max_steps: int, table_z: float = TABLE_TOP_Z,
                goal_center=GOAL_CENTER, goal_radius: float = GOAL_RADIUS) -> tuple[StatusState, Status]:
    """One step of HandoverSim's status (module docstring), after ``steps`` steps since the reset.
    ``fingers_hold``: both finger links touch the object (anywhere); ``object_z``: the object's
    height [m]; ``hand_pos`` (3,): the Panda hand link's world position."""
    status = Status.CONTACT if human_contact else Status.RUNNING
    if released:
        dropped = state.dropped or (not fingers_hold and (object_touches_table_or_other or object_z < table_z))
        state = StatusState(dropped, state.success_steps)
        if dropped:
            status |= Status.DROP
        elif status == Status.RUNNING:  # a failure ends the episode: the goal counter stays as it was
            inside = fingers_hold and np.linalg.norm(np.asarray(hand_pos, dtype=np.float64) - goal_center) < goal_radius
            state = StatusState(False, state.success_steps + 1 if inside else 0)
            if state.success_steps >= success_steps_needed:
                status = Status.SUCCESS
    if steps >= max_steps and status != Status.SUCCESS:
        status |= Status.TIMEOUT
    return state, status


def resample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) rows of ``points`` (k, d), k >= 1 (GA-DDPG's ``regularize_pc_point_count``): a random
    n of them without repeats if k >= n, else all k in order followed by n - k random repeats."""
    k = len(points)
    if k >= n:
        return points[rng.choice(k, size=n, replace=False)]
    return np.concatenate([points, points[rng.integers(k, size=n - k)]])


def merge_clouds(object_points: np.ndarray, hand_points: np.ndarray, rng: np.random.Generator,
                 n: int = N_POINTS, object_share: int = N_OBJECT_POINTS) -> np.ndarray:
    """(n, 5) float32 observation cloud: xyz, then one-hot (object, hand). From the object (k, 3)
    and hand (m, 3) points: ``object_share`` of the object and the rest of the hand when both have
    points, all n of the one that has (the reference: all object when no hand is seen), n zero rows
    (no class) when neither has."""
    parts = [(p, c) for c, p in enumerate((object_points, hand_points)) if len(p)]
    out = np.zeros((n, 5), dtype=np.float32)
    counts = [n] if len(parts) == 1 else [object_share, n - object_share] if parts else []
    row = 0
    for (points, cls), count in zip(parts, counts):
        out[row:row + count, :3] = resample(points, count, rng)
        out[row:row + count, 3 + cls] = 1.0
        row += count
    return out


def grasp_fires(probability: float, threshold: float) -> bool:
    """Whether a grasp predictor's ``probability`` starts the grasp phase: above ``threshold`` (SPEC:
    "probability > 0.9")."""
    return float(probability) > threshold


def approach_waypoints(pos: np.ndarray, rot: np.ndarray, standoff: float = GRASP_STANDOFF,
                       n: int = GRASP_WAYPOINTS) -> np.ndarray:
    """(n, 3) world positions of the end-effector moving ``standoff`` along its approach axis (the
    third column of its world rotation ``rot`` (3, 3)) from ``pos`` (3,), evenly, the start left out."""
    pos = np.asarray(pos, dtype=np.float64)
    return pos + np.outer(np.arange(1, n + 1) / n, standoff * np.asarray(rot)[:, 2])


def retreat_waypoints(pos: np.ndarray, goal=GOAL_CENTER, step: float = RETREAT_STEP) -> np.ndarray:
    """(k, 3) world positions from ``pos`` (3,) towards ``goal`` in steps of ``step`` [m], k =
    ceil(distance / step): the last one at the goal or up to one step past it (the reference's)."""
    pos, goal = np.asarray(pos, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    distance = float(np.linalg.norm(goal - pos))
    if distance == 0.0:
        return pos[None].copy()
    k = int(np.ceil(distance / step))
    return pos + np.outer(np.arange(1, k + 1) * step, (goal - pos) / distance)
