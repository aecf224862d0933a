"""Synthesis on the simulator: the SynH2R-style grasp reference generator (``generator``), label
correction (``correction``, the Label+IK baseline), and handover plans from generated grasps
(``handover``)."""

from hoi_gym.synthesis.correction import correct_reference
from hoi_gym.synthesis.generator import GeneratorConfig, ShortfallWarning, complete_references, generate

__all__ = ["GeneratorConfig", "ShortfallWarning", "complete_references", "correct_reference", "generate"]
