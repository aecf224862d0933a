"""TorchRL environments for training: the Gymnasium env of a task config behind ``GymWrapper``, or
its PettingZoo parallel env behind ``PettingZooWrapper``.

A task config (``TrainConfig.env``, e.g. ``hoi_agents.config.DGraspTask``) names its env with
``env_id()`` and ``env_kwargs()``; ``gymnasium.make`` makes it (without the env checker, as
TorchRL's ``GymEnv`` does) and ``GymWrapper`` wraps it: ``GymEnv`` would take kwargs such as
``frame_skip`` as its own and repeat each action instead. A multi-agent task config makes its
PettingZoo env with ``parallel_env()`` (``make_parallel_env``: its agents in one TorchRL group, the
env's ``state()`` as "state"). Each collector worker holds ``envs_per_worker`` copies: a single-agent
task's in one Gymnasium ``SyncVectorEnv`` behind one ``GymWrapper`` (``make_vector_env``: TorchRL
converts one batch per step instead of one env at a time: 1.2x the training frames/s of a ``SerialEnv`` of 24
wrapped envs), a multi-agent task's in a ``SerialEnv`` (``serial_env``); a ``RewardSum`` transform
adds the running episode return (``episode_reward``) for logging, an ``InitTracker`` (on request) the
``is_init`` flag of each episode's first step (what resets TorchRL's Ornstein-Uhlenbeck noise).
"""

from __future__ import annotations

import functools
import warnings
from typing import Callable

import gymnasium
import numpy as np
import torch
from torchrl.data import Composite, Unbounded
from torchrl.envs import Compose, EnvBase, GymWrapper, InitTracker, RewardSum, SerialEnv, StepCounter, TransformedEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper
from torchrl.envs.gym_like import BaseInfoDictReader
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

GROUP = "hands"  # the TorchRL group of a multi-agent task's agents (keys ("hands", "observation"), ...)


def gym_env(cfg, index: int | None = None) -> gymnasium.Env:
    """The Gymnasium env ``index`` of the task config ``cfg`` (``cfg.env_kwargs(index)``), without
    the env checker."""
    return gymnasium.make(cfg.env_id(), disable_env_checker=True, **cfg.env_kwargs(index))


def make_env(cfg, index: int | None = None, info_keys: tuple[str, ...] = ()) -> EnvBase:
    """One TorchRL env of the task config ``cfg`` (float32 observation and action, reward,
    done/terminated/truncated); ``index``: its place among the run's envs (``cfg.env_kwargs``);
    ``info_keys``: scalar entries of the env's ``info`` copied into each step as float32."""
    env = GymWrapper(gym_env(cfg, index))
    if info_keys:
        env.set_info_dict_reader(ScalarInfoReader(info_keys))
    return TransformedEnv(env, StepCounter())


class ScalarInfoReader(BaseInfoDictReader):
    """TorchRL info reader: the scalar ``info[key]`` (Python or numpy number or bool) of each of
    ``keys`` as a float32 entry of the step; ``batch``: the env's batch shape, for a vector env's
    info (each value an array of that shape; TorchRL's default reader needs numpy values)."""

    def __init__(self, keys: tuple[str, ...], batch: tuple[int, ...] = ()):
        self.keys = tuple(keys)
        self._spec = Composite({key: Unbounded(batch, dtype=torch.float32) for key in self.keys}, shape=batch)

    def __call__(self, info_dict: dict, tensordict):
        for key in self.keys:
            tensordict.set(key, torch.as_tensor(np.asarray(info_dict[key], dtype=np.float32)))
        return tensordict

    @property
    def info_spec(self) -> Composite:
        return self._spec


def make_vector_env(cfg, num_envs: int, first: int = 0, info_keys: tuple[str, ...] = ()) -> EnvBase:
    """The run's envs ``first`` ... ``first + num_envs - 1`` of the task config ``cfg`` (env i
    :func:`gym_env` ``(cfg, i)``) in one Gymnasium ``SyncVectorEnv`` behind
    one ``GymWrapper``, batch size (num_envs,). Autoreset is off (``AutoresetMode.DISABLED``): TorchRL
    resets the finished envs by mask, as it does a ``SerialEnv``'s. Seeding with s seeds env i with
    s + i."""
    makers = [functools.partial(gym_env, cfg, first + i) for i in range(num_envs)]
    vector = gymnasium.vector.SyncVectorEnv(makers, autoreset_mode=gymnasium.vector.AutoresetMode.DISABLED)
    env = GymWrapper(vector)
    if info_keys:
        env.set_info_dict_reader(ScalarInfoReader(info_keys, (num_envs,)))
    return TransformedEnv(env, StepCounter())


def serial_env(make: Callable[..., EnvBase], cfg, num_envs: int, first: int = 0) -> EnvBase:
    """A ``SerialEnv`` of ``make(cfg, first + i)`` for i < ``num_envs`` (one TorchRL env each)."""
    return SerialEnv(num_envs, [functools.partial(make, cfg, first + i) for i in range(num_envs)])


def make_parallel_env(cfg, index: int | None = None, info_keys: tuple[str, ...] | None = None) -> EnvBase:
    """One TorchRL env of the multi-agent task config ``cfg``: ``cfg.parallel_env()`` behind
    ``PettingZooWrapper``, every agent in the group :data:`GROUP` (in ``possible_agents`` order),
    each agent's ``info`` under ``(GROUP, "info")`` (only ``info_keys`` of it if given), the env's
    ``state()`` as "state"; ``index`` unused (every env of a run is alike)."""
    env = cfg.parallel_env()
    if info_keys is not None:
        env = InfoSubset(env, info_keys)
    with warnings.catch_warnings():  # TorchRL names the PettingZoo version it was tested with
        warnings.filterwarnings("ignore", "PettingZoo in TorchRL is tested using version")
        wrapped = _PettingZooWrapper(env, return_state=True, group_map={GROUP: list(env.possible_agents)})
    return TransformedEnv(wrapped, StepCounter())


class InfoSubset(BaseParallelWrapper):
    """A PettingZoo parallel env whose per-agent ``info`` holds only ``keys`` (TorchRL's wrapper
    copies and converts every entry of every agent at every step; the ArtiGrasp env has 19)."""

    def __init__(self, env, keys: tuple[str, ...]):
        super().__init__(env)
        self.keys = tuple(keys)

    def _subset(self, infos: dict) -> dict:
        return {agent: {k: info[k] for k in self.keys} for agent, info in infos.items()}

    def reset(self, seed=None, options=None):
        observations, infos = self.env.reset(seed=seed, options=options)
        return observations, self._subset(infos)

    def step(self, actions):
        *out, infos = self.env.step(actions)
        return (*out, self._subset(infos))

    def state(self):
        return self.env.state()


class _PettingZooWrapper(PettingZooWrapper):
    """TorchRL's PettingZooWrapper with the env's ``agents`` and ``state()`` read from it directly:
    its attribute fallback (``EnvBase.__getattr__``) calls ``dir()`` for each, 1.5 ms of a step here."""

    @property
    def agents(self):
        return self._env.agents

    def state(self):
        return self._env.state()


def make_batched_env(cfg, num_envs: int, first: int = 0, init_tracker: bool = False,
                     make: Callable[..., EnvBase] = make_vector_env, reward_key: str | tuple = "reward") -> EnvBase:
    """The run's envs ``first`` ... ``first + num_envs - 1`` stepped in one process, ``make(cfg,
    num_envs, first)`` (:func:`make_vector_env`, or a ``functools.partial`` of :func:`serial_env`),
    with the episode return of ``reward_key`` tracked beside it (and ``is_init`` with ``init_tracker``)."""
    episode = (*reward_key[:-1], "episode_reward") if isinstance(reward_key, tuple) else "episode_reward"
    returns = RewardSum(in_keys=[reward_key], out_keys=[episode])
    transform = Compose(returns, InitTracker()) if init_tracker else returns
    env = make(cfg, num_envs, first)
    return env.append_transform(transform) if isinstance(env, TransformedEnv) else TransformedEnv(env, transform)
