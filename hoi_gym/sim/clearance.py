"""Clearance of a Panda gripper placed at candidate poses: signed distances from its collision geoms
(hand and open fingers, as :func:`hoi_gym.robot.add_panda` builds them) to chosen geoms of a scene,
without moving the robot (the grasp planner's collision test; SPEC §3 expert).

A scratch ``MjData`` of the scene's model holds the obstacles' current geom poses (copied from the
scene's data) and, for each candidate, the gripper geoms set rigidly from the end-effector pose;
``mujoco.mj_geomDistance`` measures each pair whose bounding spheres come within the cap (the others
are farther than the cap by construction).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hoi_gym.robot import PandaIndex
from hoi_gym.robot.layout import FINGER_OPEN


class GripperProbe:
    """Signed distances [m] from the Panda gripper of ``panda`` (a compiled scene's) at end-effector
    poses to obstacle geoms. The gripper geoms are the collision geoms of the hand and both fingers,
    fingers open."""

    def __init__(self, model: mujoco.MjModel, panda: PandaIndex):
        self.model, self.scratch = model, mujoco.MjData(model)
        bodies = [panda.hand_body, *panda.finger_bodies.tolist()]
        self.geoms = panda.collision_geoms[np.isin(model.geom_bodyid[panda.collision_geoms], bodies)]
        d = self.scratch
        d.qpos[panda.finger_qpos] = FINGER_OPEN
        mujoco.mj_kinematics(model, d)
        hand_pos, hand_rot = d.xpos[panda.hand_body], d.xmat[panda.hand_body].reshape(3, 3)
        # each gripper geom's pose in the end-effector frame: position (g, 3), rotation (g, 3, 3)
        self.local_pos = (d.geom_xpos[self.geoms] - hand_pos) @ hand_rot
        self.local_rot = hand_rot.T @ d.geom_xmat[self.geoms].reshape(-1, 3, 3)
        self.rbound = model.geom_rbound[self.geoms]
        # which way each geom moves as its finger opens, along the end-effector's y: left +1, right -1, hand 0
        body = model.geom_bodyid[self.geoms]
        self.opens = (body == panda.finger_bodies[0]).astype(float) - (body == panda.finger_bodies[1])

    def distances(self, data: mujoco.MjData, pos: np.ndarray, rot: np.ndarray, obstacles: np.ndarray,
                  cap: float = 0.05, opening: np.ndarray | float = FINGER_OPEN) -> np.ndarray:
        """(k,) smallest signed distance between the gripper at each end-effector pose (pos (k, 3),
        rot (k, 3, 3), world), each finger ``opening`` (scalar or (k,)) [m] from closed, and the
        ``obstacles`` geoms (ids) at their poses in ``data``; negative is penetration; ``cap`` where
        nothing is nearer than ``cap``."""
        pos, rot = np.asarray(pos, dtype=np.float64).reshape(-1, 3), np.asarray(rot, dtype=np.float64).reshape(-1, 3, 3)
        obstacles = np.asarray(obstacles, dtype=int)
        out = np.full(len(pos), cap)
        if len(obstacles) == 0 or len(pos) == 0:
            return out
        m, d = self.model, self.scratch
        d.geom_xpos[obstacles] = data.geom_xpos[obstacles]
        d.geom_xmat[obstacles] = data.geom_xmat[obstacles]
        shut = np.broadcast_to(FINGER_OPEN - np.asarray(opening, dtype=np.float64), (len(pos),))
        local = self.local_pos[None] - shut[:, None, None] * self.opens[None, :, None] * [0.0, 1.0, 0.0]
        centers = pos[:, None] + np.einsum("kij,kgj->kgi", rot, local)  # (k, g, 3)
        gap = (np.linalg.norm(centers[:, :, None] - data.geom_xpos[obstacles][None, None], axis=3)
               - self.rbound[None, :, None] - m.geom_rbound[obstacles][None, None])  # (k, g, o) lower bounds
        for k in np.flatnonzero((gap < cap).any(axis=(1, 2))):
            mats = rot[k] @ self.local_rot  # (g, 3, 3)
            d.geom_xpos[self.geoms] = centers[k]
            d.geom_xmat[self.geoms] = mats.reshape(-1, 9)
            near = np.argwhere(gap[k] < cap)
            out[k] = min(mujoco.mj_geomDistance(m, d, int(self.geoms[g]), int(obstacles[o]), cap, None)
                         for g, o in near)
        return out
