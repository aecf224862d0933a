"""Scripted experts: planners on the simulator's state that demonstrate a task and serve as baselines."""

from hoi_gym.experts.handover import ExpertConfig, HandoverExpert, dart_perturb

__all__ = ["ExpertConfig", "HandoverExpert", "dart_perturb"]
