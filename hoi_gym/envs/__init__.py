"""Gymnasium environments of hoi-gym (registered under the ``HOI/`` namespace on ``import hoi_gym``) and
the PettingZoo parallel env ``artigrasp_v0`` (``artigrasp_v0.parallel_env()``)."""

from hoi_gym.envs import artigrasp_v0
from hoi_gym.envs.artigrasp_config import ArtiGraspConfig
from hoi_gym.envs.artigrasp_hand import ArtiGraspHandEnv
from hoi_gym.envs.dgrasp import DGraspConfig, DGraspEnv
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat, render_points

__all__ = ["ArtiGraspConfig", "ArtiGraspHandEnv", "DGraspConfig", "DGraspEnv", "DGraspMotionEnv", "HandoverEnv",
           "artigrasp_v0", "grasp_and_retreat", "render_points"]
