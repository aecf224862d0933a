"""TorchRL environments for training: ``HOI/DGrasp-v0`` (or the Flat-RL motion env) behind ``GymEnv``.

Each collector worker holds a ``SerialEnv`` of ``envs_per_worker`` copies; a ``RewardSum`` transform
adds the running episode return (``episode_reward``) for logging.
"""

from __future__ import annotations

import functools

from torchrl.envs import EnvBase, GymEnv, RewardSum, SerialEnv, StepCounter, TransformedEnv

from hoi_agents.config import EnvConfig


def env_id(cfg: EnvConfig) -> str:
    if cfg.gym_id:
        return cfg.gym_id
    return "HOI/DGraspMotion-v0" if cfg.flat else "HOI/DGrasp-v0"


def env_kwargs(cfg: EnvConfig) -> dict:
    """gym.make kwargs of the env described by ``cfg``; ``objects`` restricts the reference set."""
    import hoi_gym  # noqa: F401  (registers the ids, also inside worker processes)

    if cfg.gym_id:
        return {"max_episode_steps": cfg.max_episode_steps} if cfg.max_episode_steps else {}
    kwargs = dict(side=cfg.side, collection=cfg.collection, split=cfg.split, features=cfg.features,
                  goal_space=cfg.goal_space, contact_reward=cfg.contact_reward, wrist_guidance=cfg.wrist_guidance,
                  label_start_prob=cfg.label_start_prob, action_bound=cfg.action_bound, start_pose=cfg.start_pose,
                  object_inertia=cfg.object_inertia)
    if cfg.flat:
        kwargs["flat"] = True
    if cfg.max_episode_steps:
        kwargs["max_episode_steps"] = cfg.max_episode_steps
    if cfg.objects:
        kwargs["references"] = references(cfg, cfg.split)
    return kwargs


def references(cfg: EnvConfig, split: str) -> list:
    """The bundled references of ``cfg``'s collection and side in ``split``, restricted to
    ``cfg.objects`` when given (an object without references there raises ValueError)."""
    from hoi_gym.grasps import load_reference_set

    refs = load_reference_set(cfg.collection, cfg.side, split)
    if not cfg.objects:
        return refs
    refs = [r for r in refs if r.object_name in cfg.objects]
    missing = set(cfg.objects) - {r.object_name for r in refs}
    if missing:
        raise ValueError(f"no {split} references of {cfg.collection!r} for objects {sorted(missing)}")
    return refs


def make_env(cfg: EnvConfig) -> EnvBase:
    """One TorchRL env (float32 observation and action, reward, done/terminated/truncated)."""
    return TransformedEnv(GymEnv(env_id(cfg), **env_kwargs(cfg)), StepCounter())


def make_batched_env(cfg: EnvConfig, num_envs: int) -> EnvBase:
    """``num_envs`` envs stepped in one process, with the episode return tracked."""
    return TransformedEnv(SerialEnv(num_envs, functools.partial(make_env, cfg)), RewardSum())
