"""Grasp references (labels): the data type and its files, the D-Grasp label importer, pre-grasp
start poses, noisy variants and the bundled reference sets. The generator and label correction,
which use the simulator, are in :mod:`hoi_gym.synthesis`."""

from hoi_gym.grasps.dgrasp_format import load_dgrasp_labels
from hoi_gym.grasps.perturb import perturb
from hoi_gym.grasps.reference import GraspReference, append_references, load_references, save_references
from hoi_gym.grasps.reference_sets import load_reference_set

__all__ = ["GraspReference", "append_references", "load_dgrasp_labels", "load_reference_set", "load_references",
           "perturb", "save_references"]
