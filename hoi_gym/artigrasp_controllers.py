"""Scripted per-hand controllers of ArtiGrasp episodes: the thesis' baselines (SPEC §2) PD+IK and
D-Grasp-adapted, for :mod:`hoi_gym.artigrasp_evaluation`.

Interface: a per-hand policy is a callable ``policy(hand, obs) -> action`` (51,) with ``hand`` a
:class:`HandView` (one hand of an ``artigrasp_v0`` episode, read-only) and ``obs`` that hand's Φ
(276,); a learned policy reads ``obs`` only. The controllers here keep their episode state (the
grasp they carry) and clear it at each episode's step 0 (``hand.steps == 0``), as
:class:`~hoi_gym.approach_close.ApproachClosePolicy` does.

Both controllers command PD targets through the residual action, ``a = (q_ref − q) / scale``
(:func:`target_action`, the env's ``action_scale``), so they need an env whose ``action_bound``
times its scale lets a target lead the joints (:data:`ACTION_BOUND` at D-Grasp's scale; for
D-Grasp-adapted, whose leads are :data:`ADAPTED_LEADS`, also :data:`UNIT_SCALE` at bound 1; the
reference's actions are unbounded) and ``wrist_guidance=False`` (they aim the wrist themselves).
Phases, by ``hand.steps`` and ``hand.grasp_steps``:

- grasp (steps < grasp_steps): the wrist's targets are its reference pose carried by its part's
  current pose (the reference's wrist in the part frame: what D-Grasp's wrist guidance aims at, here
  with the rotation too);
- turn (an ARTICULATE hand, from grasp_steps): the wrist's targets are a grasp pose fixed in the top
  frame, carried by the top at a commanded angle ω_c ramped linearly from the angle at the switch to
  ω̄ over ``turn_steps`` (the thesis: "gradually increase the angle of the articulated joint and
  calculate the target 6D wrist pose with inverse kinematics by assuming that the wrist is fixed to
  the articulated part"); the hand's floating wrist makes that IK closed-form: the pose's position
  and its XYZ Euler angles nearest the current ones (:func:`wrist_targets`);
- motion (a hand the runner switched to MOTION): the env's motion synthesis drives the wrist, the
  controller the fingers only.

:class:`PDIKController` (PD+IK: "the hand reference poses set as targets to the PD controller", the
articulation wrist as D-Grasp's): fingers PD to the reference's finger pose throughout; in the turn,
the wrist fixed to the top at the *reference's* grasp. :class:`DGraspAdaptedController`: fingers by
D-Grasp's scripted approach+close (:class:`~hoi_gym.approach_close.ApproachClosePolicy`, the
stand-in for a D-Grasp policy); in the turn, the wrist rigidly attached to the top at the grasp
*achieved* at the switch.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from hoi_gym import frames
from hoi_gym.approach_close import ApproachClosePolicy, bounded_action
from hoi_gym.hand.builder import KP
from hoi_gym.synthesis.generator import GeneratorConfig
from hoi_gym.tasks import artigrasp as task
from hoi_gym.tasks import dgrasp

ACTION_BOUND = 100.0  # env action bound for target-commanding controllers: leads up to 0.1 m, 1 rad, 1.5 rad
TURN_STEPS = 100  # control steps of the commanded angle's ramp to ω̄ (1 s at 10 ms)
SCRIPTED_ENV = dict(action_bound=ACTION_BOUND, wrist_guidance=False)  # the env kwargs these controllers need
# the D-Grasp-adapted controller's largest PD-target leads: wrist position [m] (ACTION_BOUND's), wrist
# rotation [rad] (rate-limited), fingers [rad] (approach+close's torque cap over KP)
ADAPTED_LEADS = (ACTION_BOUND * dgrasp.ACTION_SCALE_GROUPS[0], dgrasp.MAX_WRIST_TURN,
                 GeneratorConfig().hold_torque / KP)
# an action scale that puts those leads within ±1: the scale PPO's KL target and initial std assume
# (not the reference's, whose actions are unbounded); with it D-Grasp-adapted runs at action_bound 1
UNIT_SCALE = (ADAPTED_LEADS[0], ADAPTED_LEADS[1], dgrasp.ACTION_SCALE_GROUPS[2])


class HandView:
    """One hand (``agent``) of an ``artigrasp_v0`` parallel env episode, as a per-hand policy sees it.

    ``grasp_steps``: the episode's grasp phase length (the protocol's). Attributes and methods read
    the env now: ``steps``, ``reference``, ``role``, ``target_angle`` (ω̄), ``action_bound``,
    ``action_scale`` (51,),
    :meth:`hand_qpos`, :meth:`wrist_pose`, :meth:`part_pose`, :meth:`articulation`.
    """

    def __init__(self, env, agent: str, grasp_steps: int):
        self.env, self.agent, self.grasp_steps = env, agent, grasp_steps
        self.core = env.cores[agent]
        self.action_bound = env.config.action_bound
        self.action_scale = env.hands.action_scale

    @property
    def steps(self) -> int:
        return self.core.steps

    @property
    def reference(self):
        return self.core.reference

    @property
    def role(self) -> task.Role:
        return self.core.role

    @property
    def target_angle(self) -> float:
        return self.core.goal.angle

    def hand_qpos(self) -> np.ndarray:
        """(51,) the joint vector now."""
        return self.core.hand_qpos()

    def wrist_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrist's WORLD pose now (pos (3,), quat (4,)), from the joints (the palm frame)."""
        q = self.hand_qpos()
        return q[:3], frames.quat_from_euler_xyz(q[3:6])

    def articulation(self) -> task.ArticulationState:
        return self.env.articulation_state()

    def part_pose(self, angle: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """WORLD pose (pos (3,), quat (4,)) of the hand's part now, or at hinge ``angle`` [rad] on the
        base's current pose."""
        obj = self.articulation()
        return task.part_pose(self.reference.part, obj.base_pos, obj.base_quat, obj.axis, obj.anchor,
                              obj.angle if angle is None else angle)


def compose(pos: np.ndarray, quat: np.ndarray, rel_pos: np.ndarray, rel_quat: np.ndarray) -> tuple[np.ndarray,
                                                                                                      np.ndarray]:
    """The WORLD pose of a frame given in the frame (``pos`` (3,), ``quat`` (4,)) as (``rel_pos``, ``rel_quat``)."""
    rot = frames.matrix(quat)
    return pos + rot @ rel_pos, frames.quat_from_matrix(rot @ frames.matrix(rel_quat))


def relative(pos: np.ndarray, quat: np.ndarray, of_pos: np.ndarray, of_quat: np.ndarray) -> tuple[np.ndarray,
                                                                                                   np.ndarray]:
    """The pose (``of_pos``, ``of_quat``) WORLD expressed in the frame (``pos``, ``quat``): :func:`compose`'s inverse."""
    rot = frames.matrix(quat)
    return rot.T @ (of_pos - pos), frames.quat_from_matrix(rot.T @ frames.matrix(of_quat))


def wrist_targets(pos: np.ndarray, quat: np.ndarray, qpos: np.ndarray) -> np.ndarray:
    """(6,) wrist joint targets of the WORLD wrist pose (``pos`` (3,), ``quat`` (4,)): the position and
    the XYZ Euler angles nearest the joints' now (``qpos`` (51,)), rate-limited as the motion module's
    (:func:`~hoi_gym.tasks.dgrasp.rate_limited_euler`)."""
    euler = qpos[3:6]
    return np.concatenate([pos, dgrasp.rate_limited_euler(euler, dgrasp.euler_xyz_near(quat, euler))])


def target_action(hand: HandView, targets: np.ndarray) -> np.ndarray:
    """The residual action (51,) that sets the PD targets ``targets`` (51,) from the joints now,
    within ``±hand.action_bound``, at the env's scale ``hand.action_scale``."""
    return bounded_action(hand, (targets - hand.hand_qpos()) / hand.action_scale)


def commanded_angle(start: float, target: float, steps_in_turn: int, turn_steps: int = TURN_STEPS) -> float:
    """ω_c [rad]: ``start`` ramped linearly to ``target`` over ``turn_steps`` control steps."""
    return start + (target - start) * min(1.0, steps_in_turn / turn_steps)


class _WristController(ABC):
    """The wrist of both baselines by phase (module docstring); subclasses choose the fingers
    (:meth:`_fingers`) and the grasp carried in the turn (:meth:`_carried`)."""

    def __init__(self, turn_steps: int = TURN_STEPS):
        self.turn_steps = turn_steps
        self._carry: tuple[np.ndarray, np.ndarray] | None = None  # the wrist pose in the top frame
        self._turn_from = 0.0

    def __call__(self, hand: HandView, obs: np.ndarray | None = None) -> np.ndarray:
        if hand.steps == 0:
            self._carry = None
        q = hand.hand_qpos()
        targets = q.copy()
        targets[6:] = self._fingers(hand, q)
        if hand.role is task.Role.ARTICULATE and hand.steps >= hand.grasp_steps:
            if self._carry is None:  # the switch: fix the grasp to the top, ramp from the angle now
                self._carry = self._carried(hand)
                self._turn_from = hand.articulation().angle
            angle = commanded_angle(self._turn_from, hand.target_angle, hand.steps - hand.grasp_steps,
                                    self.turn_steps)
            targets[:6] = wrist_targets(*compose(*hand.part_pose(angle), *self._carry), q)
        elif hand.role is not task.Role.MOTION:  # MOTION: the env's motion module has the wrist
            goal = hand.core.goal.grasp  # the reference in its part's frame
            targets[:6] = wrist_targets(*compose(*hand.part_pose(), goal.wrist_pos, goal.wrist_quat), q)
        return target_action(hand, targets)

    @abstractmethod
    def _fingers(self, hand: HandView, q: np.ndarray) -> np.ndarray:
        """(45,) the fingers' PD targets now."""

    @abstractmethod
    def _carried(self, hand: HandView) -> tuple[np.ndarray, np.ndarray]:
        """The wrist pose (pos (3,), quat (4,)) in the top frame that the turn carries."""


class PDIKController(_WristController):
    """PD+IK: the fingers' PD targets the reference's finger pose; in the turn the reference's wrist
    pose fixed to the top. ``policy(hand, obs) -> action`` (module docstring)."""

    def _fingers(self, hand: HandView, q: np.ndarray) -> np.ndarray:
        return hand.reference.finger_pose

    def _carried(self, hand: HandView) -> tuple[np.ndarray, np.ndarray]:
        goal = hand.core.goal.grasp
        return goal.wrist_pos, goal.wrist_quat


class DGraspAdaptedController(_WristController):
    """D-Grasp-adapted: the fingers of :class:`~hoi_gym.approach_close.ApproachClosePolicy` (approach
    compliant, then close under its torque cap); in the turn the wrist rigidly attached to the top at
    the grasp achieved at the switch. ``approach``: ApproachClosePolicy's kwargs."""

    def __init__(self, turn_steps: int = TURN_STEPS, **approach):
        super().__init__(turn_steps)
        self._approach = ApproachClosePolicy(**approach)

    def _fingers(self, hand: HandView, q: np.ndarray) -> np.ndarray:
        a = self._approach(hand)  # its wrist is replaced by ours; its fingers are residuals on q
        return q[6:] + dgrasp.ACTION_SCALE[6:] * a[6:]

    def _carried(self, hand: HandView) -> tuple[np.ndarray, np.ndarray]:
        return relative(*hand.part_pose(), *hand.wrist_pose())


CONTROLLERS = {"PD+IK": PDIKController, "D-Grasp-adapted": DGraspAdaptedController}  # table row -> class
