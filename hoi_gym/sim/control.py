"""PD gains of position actuators, changed at run time (e.g. the stiffer wrist of D-Grasp's motion
synthesis, kp 500; ArtiGrasp's static hand, kp 500)."""

from __future__ import annotations

import mujoco
import numpy as np


def set_pd_gains(model: mujoco.MjModel, actuators: np.ndarray, kp: float, kd: float) -> None:
    """Make the position actuators ``actuators`` apply tau = kp (q_ref - q) - kd qdot."""
    ids = np.asarray(actuators)
    model.actuator_gainprm[ids, 0] = kp
    model.actuator_biasprm[ids, 1] = -kp
    model.actuator_biasprm[ids, 2] = -kd


def critical_damping(model: mujoco.MjModel, hand, kp: float) -> float:
    """kd = 2 sqrt(kp m) of the wrist translation of ``hand`` (a HandIndex), m the hand's mass."""
    return 2.0 * float(np.sqrt(kp * model.body_subtreemass[hand.palm_body]))


def lagging_gains(inertia: np.ndarray, lag: float) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) of a critically damped PD per axis of ``inertia`` (masses [kg] or moments of inertia
    [kg m²]) that follows a target moving at constant speed ``lag`` seconds behind it:
    omega = 2 / lag, kp = I omega², kd = 2 I omega (the steady error of x'' = omega² e - 2 omega x'
    is 2 v / omega)."""
    omega = 2.0 / lag
    inertia = np.asarray(inertia, dtype=np.float64)
    return inertia * omega ** 2, 2.0 * inertia * omega
