"""The Franka Emika Panda of the handover task: the MjSpec part, HandoverSim's layout, IK control."""

from hoi_gym.robot.ik import PandaController, action_to_delta, action_to_target, gripper_targets, target_to_action
from hoi_gym.robot.panda import PandaIndex, add_panda, reset_panda

__all__ = ["PandaController", "PandaIndex", "action_to_delta", "action_to_target", "add_panda", "gripper_targets",
           "reset_panda", "target_to_action"]
