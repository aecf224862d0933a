"""The scripted approach+close controller of D-Grasp episodes (:class:`ApproachClosePolicy`): the
acceptance test of references and physics, the "Scripted approach+close" baseline, and the base
controller under a learned residual (``DGraspConfig.base_controller``).

It reads an episode through the attributes that both the envs (``HOI/DGrasp-v0``,
``HOI/DGraspMotion-v0``) and their task core (:class:`~hoi_gym.envs.dgrasp_core.DGraspCore`) have:
``hand_qpos()``, ``steps``, ``reference`` and ``action_bound``.
"""

from __future__ import annotations

import numpy as np

from hoi_gym.grasps import synthesis_poses
from hoi_gym.hand import HAND_DOF
from hoi_gym.hand.builder import KP
from hoi_gym.synthesis.generator import GeneratorConfig
from hoi_gym.tasks import dgrasp as task

_CLOSED, _PINCH = synthesis_poses.closed(), synthesis_poses.pinch()


class ApproachClosePolicy:
    """Scripted approach+close from a pre-grasp start (:mod:`hoi_gym.grasps.pregrasp`).

    Approach: wrist guidance brings the wrist to the label (no residual on it), the wrist rotation
    heads for the label's, the fingers stay compliant (zero residual: PD on the current angles, so a
    link that meets the object yields instead of pushing it). Close: once the wrist is within
    ``arrive`` [m] of the label's wrist position (or at step ``latest``), every finger joint heads
    for :func:`hoi_gym.grasps.synthesis_poses.closed` (:func:`~hoi_gym.grasps.synthesis_poses.pinch`
    for the generator's pinch references, ``quality["pinch"]``) with gain ``finger_kp`` [N m/rad] under a
    torque cap ``torque`` [N m], through the residual (torque = kp · scale · a), as the generator's
    closing and hold test do (defaults: theirs); the fingers stop where the object stops them and
    press with at most the cap. Works within the default action space [-1, 1] (cap 0.4).
    ``margin`` m < 1 closes towards the label instead, m of the way on from the label's finger angles
    to that pose (a squeeze margin; on the mustard set 0.3 holds as often as 1, 0.1 less:
    ``benchmarks/scripted_outcomes.py``).

    ``policy(episode, obs) -> action`` (51,) float32 within ``±episode.action_bound``; ``obs`` is not
    read. The closing step is the controller's state, cleared at each episode's step 0."""

    def __init__(self, arrive: float = 0.003, latest: int = 15, finger_kp: float | None = None,
                 torque: float | None = None, margin: float = 1.0):
        cfg = GeneratorConfig()
        self.arrive, self.latest, self.margin = arrive, latest, margin
        scale = KP * task.ACTION_SCALE[6:]  # torque per unit of finger action [N m]
        self._gain = (cfg.finger_kp if finger_kp is None else finger_kp) / scale
        self._cap = (cfg.hold_torque if torque is None else torque) / scale
        self._closing_from: int | None = None

    def __call__(self, episode, obs: np.ndarray | None = None) -> np.ndarray:
        q, t, label = episode.hand_qpos(), episode.steps, episode.reference.qpos
        if t == 0:
            self._closing_from = None
        a = np.zeros(HAND_DOF)
        a[3:6] = (label[3:6] - q[3:6]) / task.ACTION_SCALE[3:6]
        if self._closing_from is None and (np.linalg.norm(q[:3] - label[:3]) < self.arrive or t >= self.latest):
            self._closing_from = t
        if self._closing_from is not None:
            target = _PINCH if episode.reference.quality.get("pinch", 0.0) > 0 else _CLOSED
            if self.margin != 1.0:
                target = label[6:] + self.margin * (target - label[6:])
            a[6:] = np.clip(self._gain * (target - q[6:]), -self._cap, self._cap)
        return bounded_action(episode, a)


def bounded_action(episode, a: np.ndarray) -> np.ndarray:
    """Action ``a`` (51,) clipped into the episode's action space ``±episode.action_bound``, as float32."""
    return np.clip(a, -episode.action_bound, episode.action_bound).astype(np.float32)


BASE_CONTROLLERS = {"approach_close": ApproachClosePolicy}  # DGraspConfig.base_controller's choices but 'none'
