"""Pure task logic per system: the equations of SPEC.md as small functions over arrays.

``dgrasp``: D-Grasp (SPEC §1) feature layer, reward terms, residual actions, wrist guidance and
motion synthesis. Evaluation metrics live in :mod:`hoi_gym.metrics`. Nothing here reads or steps a
simulation (no MjModel / MjData): envs read theirs into arrays and call these functions, which may
use MuJoCo's pure math helpers (``mujoco.mju_*`` quaternion functions) on those arrays.
"""
