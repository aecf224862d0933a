"""Simulated humans for the handover: scenes of a hand handing an object over (per-step replay
files), synthetic subjects (motion styles), kinematic handover motions and the scene splits."""

from hoi_gym.human.motion import HandoverPlan, expand, minimum_jerk
from hoi_gym.human.scene import FORMAT_VERSION, HandoverScene, load_scene, save_scene
from hoi_gym.human.subjects import Subject, make_subjects

__all__ = ["FORMAT_VERSION", "HandoverPlan", "HandoverScene", "Subject", "expand", "load_scene", "make_subjects",
           "minimum_jerk", "save_scene"]
