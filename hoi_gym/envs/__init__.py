"""Gymnasium environments of hoi-gym (registered under the ``HOI/`` namespace on ``import hoi_gym``)."""

from hoi_gym.envs.dgrasp import DGraspEnv

__all__ = ["DGraspEnv"]
