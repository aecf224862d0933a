"""hoi-gym: hand-object interaction environments on MuJoCo.

Subpackages: ``hand`` (simulated human hands), ``objects`` (YCB proxies, procedural and user
meshes), ``grasps`` (grasp references), ``sim`` (scene assembly, contacts, rendering), ``tasks``
(the systems' equations), ``envs`` (Gymnasium environments). ``hoi_gym`` never imports torch.

Rendering on a machine without a display needs ``MUJOCO_GL=egl`` (or ``osmesa``) in the environment
before mujoco is first imported; the project's scripts and the ``hoi`` command set it.
"""

__version__ = "0.1.0"

from hoi_gym.envs.registration import register_all  # noqa: E402

register_all()
