"""Gymnasium environments of hoi-gym (registered under the ``HOI/`` namespace on ``import hoi_gym``)."""

from hoi_gym.envs.dgrasp import DGraspConfig, DGraspEnv
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat, render_points

__all__ = ["DGraspConfig", "DGraspEnv", "DGraspMotionEnv", "HandoverEnv", "grasp_and_retreat", "render_points"]
