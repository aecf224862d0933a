"""Grasp references (labels): the data type and its files, the SynH2R-style generator, the D-Grasp
label importer, noisy variants and the bundled reference sets."""

from hoi_gym.grasps.dgrasp_format import load_dgrasp_labels
from hoi_gym.grasps.generator import GeneratorConfig, ShortfallWarning, generate
from hoi_gym.grasps.perturb import perturb
from hoi_gym.grasps.reference import GraspReference, load_references, save_references
from hoi_gym.grasps.reference_sets import load_reference_set

__all__ = [
    "GeneratorConfig", "GraspReference", "ShortfallWarning", "generate", "load_dgrasp_labels", "load_reference_set",
    "load_references", "perturb", "save_references",
]
