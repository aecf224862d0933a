"""Pure task logic per system: the equations of SPEC.md as small functions over arrays.

``imitation``: the imitation reward terms D-Grasp and ArtiGrasp share. ``dgrasp``: D-Grasp (SPEC §1)
feature layer, reward terms, residual actions, wrist guidance and motion synthesis. ``artigrasp``:
ArtiGrasp (SPEC §2) hinge geometry, per-hand features, reward terms by hand role, evaluation
targets, on dgrasp's state and goal types. Evaluation metrics live in :mod:`hoi_gym.metrics`. Nothing here reads or steps a
simulation (no MjModel / MjData): envs read theirs into arrays and call these functions, which may
use MuJoCo's pure math helpers (``mujoco.mju_*`` quaternion functions) on those arrays.
"""
