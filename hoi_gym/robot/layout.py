"""HandoverSim's scene layout and timing (SPEC §3; NVlabs/handover-sim ``handover/config.py``).

World frame: z up, metres; quaternions wxyz. The table is HandoverSim's (pybullet_data's table
resized): a top box 1.77 x 0.73 x 0.04 m whose upper face is at z 0.92.
"""

from __future__ import annotations

import numpy as np

TABLE_TOP_Z = 0.92
TABLE_CENTER_XY = (0.61, 0.28)
TABLE_TOP_HALF_SIZE = (0.885, 0.365, 0.02)  # half extents of the table-top box [m]

PANDA_BASE_POS = (0.61, -0.50, 0.875)
PANDA_BASE_QUAT = (np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5))  # +90 deg about z: the arm's x axis is the world's +y
HOME_JOINTS = (0.0, -1.285, 0.0, -2.356, 0.0, 1.571, 0.785)  # arm joints 1-7 [rad], Franka's convention
FINGER_OPEN = 0.04  # each finger's opening at home [m]

GOAL_CENTER = (0.61, -0.20, 1.25)  # success: the Panda hand link within GOAL_RADIUS of it
GOAL_RADIUS = 0.15

TIMESTEP = 0.001  # HandoverSim's sim step [s]
ACTION_PERIOD = 0.15  # one policy action every 0.15 s (150 sim steps)
