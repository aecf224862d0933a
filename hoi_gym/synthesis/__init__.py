"""Synthesis on the simulator: the SynH2R-style grasp reference generator (``generator``), its
grasp and articulation references on articulated objects (``articulated``), label correction
(``correction``, the Label+IK baseline), and handover plans from generated grasps (``handover``)."""

from hoi_gym.synthesis.articulated import generate_articulated
from hoi_gym.synthesis.correction import correct_reference
from hoi_gym.synthesis.generator import GeneratorConfig, ShortfallWarning, complete_references, generate

__all__ = ["GeneratorConfig", "ShortfallWarning", "complete_references", "correct_reference", "generate",
           "generate_articulated"]
