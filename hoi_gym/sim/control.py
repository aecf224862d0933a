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
