"""What the D-Grasp trainers (PPO, TD3) share: their collectors and the success evaluation.

Collection: ``Collector`` in the learner's process (``workers`` 1) or ``MultiSyncCollector`` with
``workers`` processes (weights synced atomically through shared memory), each holding
``envs_per_worker`` envs (``hoi_agents.envs.make_batched_env``: one vector env of them, or a
``SerialEnv`` for a multi-agent task); a batch is ``steps_per_env`` frames
per env, collected after re-seeding the envs and the sampling RNG from (seed, iteration) and
resetting them, so that a resumed run collects what the uninterrupted one did.

Success evaluation: every ``eval_every`` iterations and at the last, the current policy's
deterministic action through the D-Grasp evaluation protocol on a fixed held-out slice.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import EnvBase
from torchrl.weight_update import SharedMemWeightSyncScheme

from hoi_agents.config import DGraspTask
from hoi_agents.envs import make_batched_env, make_vector_env
from hoi_agents.models import OBS
from hoi_agents.run_folder import RunFolder


def iteration_seed(seed: int, iteration: int) -> int:
    return (seed * 1_000_003 + iteration * 7_919) % 2**31


def probe_env(env_cfg, make: Callable[..., EnvBase] = make_vector_env,
              obs_key: str | tuple = OBS) -> tuple[int, object]:
    """(observation size, action spec of one env) of a batch of one, ``make(env_cfg, 1)``, of the task
    config ``env_cfg``, made and reset in this process (bad env settings fail here, before any worker
    starts)."""
    probe = make(env_cfg, 1)
    try:
        probe.reset()
        return probe.observation_spec[obs_key].shape[-1], probe.full_action_spec[probe.action_key][0]
    finally:
        probe.close()


def evenly_spread(items: list, n: int) -> list:
    """``n`` of ``items`` evenly spread over it, first and last included (all of them if fewer): an
    evaluation's fixed slice."""
    n = min(n, len(items))
    return [items[i] for i in np.linspace(0, len(items) - 1, n).round().astype(int)] if n else []


class EnvFactory:
    """Picklable ``() -> env`` for collector worker ``worker`` of run config ``cfg``: its
    ``envs_per_worker`` envs (with ``is_init`` when ``init_tracker``), ``make(env_cfg, n, first)``
    (``env_cfg``: default ``cfg.env``), their returns of ``reward_key`` tracked."""

    def __init__(self, cfg, worker: int = 0, init_tracker: bool = False, env_cfg=None,
                 make: Callable[..., EnvBase] = make_vector_env, reward_key: str | tuple = "reward"):
        self.env_cfg, self.n, self.worker, self.init_tracker = env_cfg or cfg.env, cfg.envs_per_worker, worker, init_tracker
        self.make, self.reward_key = make, reward_key

    def __call__(self):
        return make_batched_env(self.env_cfg, self.n, first=self.worker * self.n, init_tracker=self.init_tracker,
                                make=self.make, reward_key=self.reward_key)


class DGraspTrainer(RunFolder):
    """Base of a trainer that collects with ``self.policy`` (a TensorDict module) on the run config
    ``self.cfg`` (``env``, ``steps_per_env``, ``envs_per_worker``, ``workers``, ``seed``,
    ``frames_per_batch``, ``iterations``, ``eval_every``, ``eval_references``) and saves
    ``state_dict()`` checkpoints that ``hoi_agents.policy.TrainedPolicy`` reads. Subclasses call
    :meth:`_start` first in ``__init__``; the collector starts on first use; ``close()`` stops it."""

    INIT_TRACKER = False  # whether the envs flag each episode's first step (``is_init``)

    def _start(self, cfg, run_dir, resume: bool) -> tuple[dict | None, object]:
        """The first steps of a trainer's ``__init__``: check ``cfg``, bind ``run_dir`` (the
        checkpoint with ``resume``, else None), set torch's threads, probe one env for
        ``obs_dim`` / ``act_dim`` (bad env settings fail here, before any worker starts), seed torch.
        Returns (checkpoint or None, the env's action spec)."""
        self._collector, self._schemes = None, []
        cfg.validate()
        state = self._open(cfg, run_dir, resume)
        self.cfg = cfg
        torch.set_num_threads(cfg.torch_threads)
        env_cfg, make, obs_key, _ = self._env_source()
        self.obs_dim, spec = probe_env(env_cfg, make, obs_key)
        self.act_dim = spec.shape[-1]
        torch.manual_seed(cfg.seed)
        return state, spec

    @property
    def workers_started(self) -> bool:
        """Whether the collector (and its worker processes) has been started."""
        return self._collector is not None

    @property
    def collector(self):
        """The collector, started on first use (with ``workers`` > 1: that many worker processes)."""
        if self._collector is None:
            self._collector = self._make_collector()
        return self._collector

    def env_makers(self) -> list[EnvFactory]:
        """One env factory per worker."""
        env_cfg, make, _, reward_key = self._env_source()
        return [EnvFactory(self.cfg, w, self.INIT_TRACKER, env_cfg, make, reward_key)
                for w in range(max(self.cfg.workers, 1))]

    def _env_source(self) -> tuple[object, Callable[..., EnvBase], str | tuple, str | tuple]:
        """(env config, maker ``(env config, n, first) -> one TorchRL env of the run's envs first ...
        first + n - 1``, observation key, reward key) of the run's envs: D-Grasp's, ``cfg.env``
        through ``make_vector_env``."""
        return self.cfg.env, make_vector_env, OBS, "reward"

    def _make_collector(self):
        cfg, makers = self.cfg, self.env_makers()
        if cfg.workers <= 1:
            return Collector(makers[0], self.policy, frames_per_batch=cfg.frames_per_batch, total_frames=-1,
                             auto_register_policy_transforms=False)  # a feed-forward policy: no transforms
        # atomic: workers read weights only at update_policy_weights_(), never a half-updated mix
        scheme = SharedMemWeightSyncScheme(atomic=True)
        self._schemes.append(scheme)  # close() shuts it down (the collector's shutdown does not)
        return MultiSyncCollector(makers, self.policy, frames_per_batch=cfg.frames_per_batch,
                                  total_frames=-1, cat_results="stack", weight_sync_schemes={"policy": scheme})

    def _seed_collector(self, seed: int) -> None:
        """Seed the envs and the sampling RNG, then reset the envs."""
        self.collector.set_seed(seed)  # the envs (and with workers, each worker's torch RNG), then resets
        if self.cfg.workers <= 1:  # in-process: the sampling RNG is ours; reset so no episode starts before the seed
            torch.manual_seed(seed)
            self.collector.reset()

    def collect(self) -> TensorDict:
        """One batch (envs, steps) collected with the current policy, seeded by the iteration."""
        self._seed_collector(iteration_seed(self.cfg.seed, self.iteration))
        data = self.collector.next()
        return data.reshape(-1, self.cfg.steps_per_env)

    def close(self) -> None:
        """Stop the collector and its workers; safe to call more than once, also when nothing started.

        The weight-sync scheme is shut down here too: left to its ``__del__`` at interpreter exit, it
        starts a queue thread that never runs and the process never exits."""
        collector, self._collector = self._collector, None
        try:
            if collector is not None:
                collector.shutdown()
        finally:
            for scheme in self._schemes:
                scheme.shutdown()
            self._schemes = []

    # ------------------------------------------------------------------ success evaluation

    def _eval_due(self) -> bool:
        """Whether this iteration evaluates (every ``eval_every``, and the last; D-Grasp tasks only)."""
        every, env = self.cfg.eval_every, self.cfg.env
        return (every > 0 and isinstance(env, DGraspTask) and not env.gym_id
                and (self.iteration % every == 0 or self.iteration == self.cfg.iterations))

    def evaluation_references(self) -> list:
        """The fixed held-out slice of the success evaluation: ``eval_references`` test references
        of the run's side and objects, evenly spread over the split (all of them if fewer)."""
        return evenly_spread(self.cfg.env.references("test"), self.cfg.eval_references)

    def evaluate_success(self) -> float:
        """Mean success of the current policy (its deterministic action) on
        :meth:`evaluation_references` through the D-Grasp evaluation protocol
        (``hoi_gym.evaluation.evaluate``: the grasp on the table, the table removed, the 5 s hold),
        ``eval_seeds`` episodes per reference (repeat r of reference i seeded r · n + i, n the slice's
        size), seeded alike every time, in this process."""
        from hoi_agents.policy import TrainedPolicy
        from hoi_gym.evaluation import evaluate

        policy = TrainedPolicy(self.state_dict())
        episodes = evaluate(policy, self.evaluation_references() * self.cfg.eval_seeds, seed=0,
                            desc="success evaluation" if self.progress else None, **policy.env_kwargs)
        return float(np.mean([e["success"] for e in episodes]))
