"""Synthesis on the simulator: handover plans from generated grasps (the grasp generator and label
correction move here from ``hoi_gym.grasps``)."""
