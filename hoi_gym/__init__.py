"""hoi-gym: hand-object interaction environments on MuJoCo.

Subpackages: ``hand`` (simulated human hands), ``objects`` (YCB proxies, procedural and user
meshes), ``grasps`` (grasp references), ``sim`` (scene assembly, contacts, rendering).
``hoi_gym`` never imports torch.
"""

import os

__version__ = "0.1.0"

# Headless machines render through EGL; MuJoCo reads this when it is first imported.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

from hoi_gym.envs.registration import register_all  # noqa: E402  (after MUJOCO_GL is set)

register_all()
