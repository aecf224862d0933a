"""hoi-gym: hand-object interaction environments on MuJoCo.

Subpackages: ``hand`` (simulated human hands), ``objects`` (YCB proxies, procedural and user
meshes), ``grasps`` (grasp references), ``sim`` (scene assembly, contacts, rendering).
``hoi_gym`` never imports torch.
"""

__version__ = "0.1.0"
