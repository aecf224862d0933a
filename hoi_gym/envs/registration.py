"""The registration table of every hoi-gym Gymnasium environment id (bump -vN when dynamics or reward
change). The PettingZoo env is a module: :mod:`hoi_gym.envs.artigrasp_v0`."""

import gymnasium as gym

ENVIRONMENTS = {
    # the TimeLimit ends the episodes (also at gym.make's max_episode_steps): the env's own limit is off
    "HOI/DGrasp-v0": dict(entry_point="hoi_gym.envs.dgrasp:DGraspEnv", max_episode_steps=195,
                          kwargs={"episode_steps": None}),
    # grasp steps + the 5 s stability window at the default kwargs (60 + 174); the env also ends its
    # episodes there itself, with the metrics. Other grasp_steps / window_s / frame_skip change that
    # length: pass gym.make(..., max_episode_steps=-1) (no TimeLimit; the env still ends them)
    "HOI/DGraspMotion-v0": dict(entry_point="hoi_gym.envs.dgrasp_motion:DGraspMotionEnv", max_episode_steps=234),
    # ArtiGrasp's one-hand curriculum stages (stage=1 right, 2 left); the TimeLimit ends the episodes
    "HOI/ArtiGraspHand-v0": dict(entry_point="hoi_gym.envs.artigrasp_hand:ArtiGraspHandEnv", max_episode_steps=300,
                                 kwargs={"episode_steps": None}),
    # the env ends its episodes itself (the 13 s timeout is one of HandoverSim's statuses, and a grasp
    # phase spans many seconds in one step): no TimeLimit
    "HOI/Handover-v0": dict(entry_point="hoi_gym.envs.handover:HandoverEnv"),
}


def register_all() -> None:
    """Register every id once (idempotent)."""
    for env_id, kwargs in ENVIRONMENTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **kwargs)
