"""The registration table of every hoi-gym environment id (bump -vN when dynamics or reward change)."""

import gymnasium as gym

ENVIRONMENTS = {
    "HOI/DGrasp-v0": dict(entry_point="hoi_gym.envs.dgrasp:DGraspEnv", max_episode_steps=195),
    # grasp steps + the 5 s stability window (234 steps by default); the env ends episodes itself
    "HOI/DGraspMotion-v0": dict(entry_point="hoi_gym.envs.dgrasp_motion:DGraspMotionEnv"),
}


def register_all() -> None:
    """Register every id once (idempotent)."""
    for env_id, kwargs in ENVIRONMENTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **kwargs)
