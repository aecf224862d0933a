"""TorchRL environments for training: the Gymnasium env of a task config behind ``GymWrapper``.

A task config (``TrainConfig.env``, e.g. ``hoi_agents.config.DGraspTask``) names its env with
``env_id()`` and ``env_kwargs()``; ``gymnasium.make`` makes it (without the env checker, as
TorchRL's ``GymEnv`` does) and ``GymWrapper`` wraps it: ``GymEnv`` would take kwargs such as
``frame_skip`` as its own and repeat each action instead. Each collector worker holds a
``SerialEnv`` of ``envs_per_worker`` copies; a ``RewardSum`` transform adds the running episode
return (``episode_reward``) for logging, an ``InitTracker`` (on request) the ``is_init`` flag of
each episode's first step (what resets TorchRL's Ornstein-Uhlenbeck noise).
"""

from __future__ import annotations

import functools

import gymnasium
from torchrl.envs import Compose, EnvBase, GymWrapper, InitTracker, RewardSum, SerialEnv, StepCounter, TransformedEnv


def make_env(cfg, index: int | None = None) -> EnvBase:
    """One TorchRL env of the task config ``cfg`` (float32 observation and action, reward,
    done/terminated/truncated); ``index``: its place among the run's envs (``cfg.env_kwargs``)."""
    env = gymnasium.make(cfg.env_id(), disable_env_checker=True, **cfg.env_kwargs(index))
    return TransformedEnv(GymWrapper(env), StepCounter())


def make_batched_env(cfg, num_envs: int, first: int = 0, init_tracker: bool = False) -> EnvBase:
    """``num_envs`` envs stepped in one process, the run's envs ``first`` ... ``first + num_envs - 1``,
    with the episode return tracked (and ``is_init`` with ``init_tracker``)."""
    makers = [functools.partial(make_env, cfg, first + i) for i in range(num_envs)]
    transform = Compose(RewardSum(), InitTracker()) if init_tracker else RewardSum()
    return TransformedEnv(SerialEnv(num_envs, makers), transform)
