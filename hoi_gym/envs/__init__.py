"""Gymnasium environments of hoi-gym (registered under the ``HOI/`` namespace on ``import hoi_gym``)."""

from hoi_gym.envs.dgrasp import DGraspEnv
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat, render_points

__all__ = ["DGraspEnv", "DGraspMotionEnv", "HandoverEnv", "grasp_and_retreat", "render_points"]
