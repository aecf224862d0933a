"""PPO training of the D-Grasp grasping policy from TorchRL parts.

Collection (``hoi_agents.dgrasp_trainer``, shared with TD3): ``Collector`` (one process) or
``MultiSyncCollector`` (``workers`` processes), each holding ``envs_per_worker`` envs, or TorchRL's
``RayCollector`` (``backend`` 'ray'); a batch is ``steps_per_env`` frames per env (one whole 195-step
episode by default, as the reference's 195 steps per update). Learning: ``GAE`` and ``ClipPPOLoss``
(value clipping, per-minibatch advantage normalization), Adam with grad-norm clipping and the
reference's adaptive-KL learning-rate schedule on the loss' approximate KL (or a fixed rate).
Subclasses may train the agents of one TorchRL group instead (``GROUP``, ``_make_agent``: ArtiGrasp's
two hands, ``hoi_agents.mappo``), the loss and GAE then on the group's keys (``ppo_loss``).

Determinism and resume: every iteration starts by re-seeding the collector (envs and the workers'
sampling RNG) from (seed, iteration) and shuffles minibatches with a generator seeded the same way,
so a run resumed from its checkpoint reproduces the uninterrupted run (local backend; the Ray
backend seeds the remote envs but not their sampling RNG).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from hoi_agents import checkpoint, demonstrations, registry
from hoi_agents.config import PPOConfig, TrainConfig, to_dict
from hoi_agents.dgrasp_trainer import DGraspTrainer, iteration_seed
from hoi_agents.models import OBS, OBS_NORM, collection_policy, make_agent
from hoi_agents.policy import TrainedPolicy

LR_BOUNDS = (1e-5, 1e-2)  # the reference schedule's limits


def adapt_lr(lr: float, kl: float, target: float) -> float:
    """Reference adaptive-KL schedule: lr / 1.2 if kl > 2·target, lr · 1.2 if 0 < kl < target / 2."""
    if kl > 2.0 * target:
        return max(LR_BOUNDS[0], lr / 1.2)
    if 0.0 < kl < target / 2.0:
        return min(LR_BOUNDS[1], lr * 1.2)
    return lr


class PPOTrainer(DGraspTrainer):
    """Builds the agent and loss for ``cfg``; ``train()`` runs to ``cfg.iterations``, checkpointing
    into ``run_dir`` every ``cfg.checkpoint_every`` iterations and at the end.

    ``resume=True`` continues from ``run_dir/checkpoint.pt``; ``cfg`` must match the checkpoint's
    config except ``RESUMABLE`` (ValueError naming the other fields), so a finished run can be
    extended but not silently changed. The collector (and its worker processes)
    starts on the first ``collect()``; ``close()``, or leaving a ``with`` block, stops it."""

    CONFIG = TrainConfig
    RESUMABLE = ("iterations", "checkpoint_every", "eval_every", "eval_references", "eval_seeds")  # fields a resumed run may change

    GROUP: str | None = None  # the TorchRL group of a multi-agent env's agents (None: one agent, root keys)

    def __init__(self, cfg: TrainConfig, run_dir: str | Path, resume: bool = False):
        state, _ = self._start(cfg, run_dir, resume)
        self.norm, self.actor, self.critic = self._make_agent()
        self.policy = collection_policy(self.norm, self.actor)
        p = cfg.ppo
        self.loss, self.gae = ppo_loss(self.actor, self.critic, p, self.GROUP)
        self.lr = p.lr
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=self.lr)
        self.iteration, self.frames, self.warm_start_s = 0, 0, 0.0
        if state is not None:
            self._load_state(state)
        self.saved_iteration = self.iteration if state is not None else None  # the checkpoint's, if any
        self.demos, demo_seconds = self._demonstrations()
        if self.demos is not None and state is None:
            t0 = time.perf_counter()
            self._pretrain()
            self.warm_start_s = demo_seconds + time.perf_counter() - t0  # making the demonstrations, and fitting
            self.save()  # iteration 0: minutes of demonstrations and fitting, kept before any PPO iteration

    def _make_agent(self):
        """(normalizer, actor, critic): ``make_agent``'s."""
        return make_agent(self.obs_dim, self.act_dim, self.cfg.ppo)

    def _demo_episodes(self) -> demonstrations.Episodes:
        """The episodes ``ppo.demos`` records: D-Grasp's protocol on the run's training references
        in the policy's env settings."""
        env = self.cfg.env
        return demonstrations.DGraspEpisodes(env.references(env.split), env.policy_kwargs())

    def _demonstrations(self) -> tuple[dict[str, torch.Tensor] | None, float]:
        """``ppo.demos``' (observation, action) pairs (``hoi_agents.demonstrations``) of
        :meth:`_demo_episodes`, or None ('none'); and the seconds their making took (0 if not recorded)."""
        p = self.cfg.ppo
        if p.demos == "none":
            return None, 0.0
        resume = self.saved_iteration is not None
        demos = demonstrations.load_or_make(self.run_dir, self._demo_episodes(), p.demo_seeds, resume)
        seconds = float(demos.get("seconds", 0.0))
        dagger = self.run_dir / demonstrations.DAGGER_FILE
        if resume and p.demo_dagger:  # its DAgger rounds' states too
            if not dagger.exists():
                raise FileNotFoundError(f"{dagger} is missing: the run's DAgger states (ppo.demo_dagger "
                                        f"{p.demo_dagger}) cannot be remade without its warm start")
            with np.load(dagger) as f:
                demos = {k: np.concatenate([demos[k], f[k]]) for k in ("obs", "action")}
        elif not resume:
            dagger.unlink(missing_ok=True)  # a stale file of an earlier, unfinished run in this folder
        return {OBS: torch.as_tensor(demos["obs"]), "action": torch.as_tensor(demos["action"])}, seconds

    def _normalized_demos(self) -> torch.Tensor:
        """The demonstrations' observations through the normalizer (no gradient)."""
        with torch.no_grad():
            return self.norm(TensorDict({OBS: self.demos[OBS]}, [len(self.demos[OBS])]))[OBS_NORM]

    def _bc_loss(self, demo_norm: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """Mean squared error of the actor's mean action against the demonstrations' at indices
        ``idx`` (``demo_norm``: all the demonstrations' normalized observations)."""
        loc = self.actor.module[0](TensorDict({OBS_NORM: demo_norm[idx]}, [len(idx)]))["loc"]  # the mean, no sampling
        return ((loc - self.demos["action"][idx]) ** 2).mean()

    def _pretrain(self, batch: int = 256) -> None:
        """DAPG's warm start of a new run: the normalizer takes the demonstrations' statistics, then
        ``ppo.bc_pretrain`` epochs of the BC term alone (Adam at ``ppo.lr``, minibatches of
        ``batch``); then ``ppo.demo_dagger`` rounds of DAgger (``demonstrations.dagger_states`` of the
        policy's mean action, added to the demonstrations and saved in the run folder, the normalizer
        updated with them, the same epochs on all of them)."""
        p = self.cfg.ppo
        optim = torch.optim.Adam(self.actor.parameters(), lr=p.lr)
        gen = torch.Generator().manual_seed(self.cfg.seed)
        new_obs, added = self.demos[OBS], []
        for round_ in range(p.demo_dagger + 1):
            if round_:
                states = demonstrations.dagger_states(TrainedPolicy(self.state_dict()), self._demo_episodes(),
                                                      p.demo_seeds, round_)
                added.append(states)
                new_obs = torch.as_tensor(states["obs"])
                self.demos = {OBS: torch.cat([self.demos[OBS], new_obs]),
                              "action": torch.cat([self.demos["action"], torch.as_tensor(states["action"])])}
            self.norm.module.update(new_obs)
            demo_norm = self._normalized_demos()
            for _ in range(p.bc_pretrain):
                for idx in torch.randperm(len(demo_norm), generator=gen).split(batch):
                    loss = self._bc_loss(demo_norm, idx)
                    optim.zero_grad()
                    loss.backward()
                    optim.step()
        if added:
            checkpoint.save_arrays_atomic({k: np.concatenate([a[k] for a in added]) for k in ("obs", "action")},
                                          self.run_dir / demonstrations.DAGGER_FILE)

    # ------------------------------------------------------------------ state

    def state_dict(self) -> dict:
        return {"task": registry.task_of(self.cfg.env), "config": to_dict(self.cfg), "iteration": self.iteration, "frames": self.frames, "lr": self.lr,
                "norm": self.norm.state_dict(), "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "optimizer": self.optim.state_dict(), "obs_dim": self.obs_dim, "act_dim": self.act_dim,
                "warm_start_s": self.warm_start_s}

    def _load_state(self, state: dict) -> None:
        self.norm.load_state_dict(state["norm"])
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.optim.load_state_dict(state["optimizer"])
        self.iteration, self.frames, self.lr = state["iteration"], state["frames"], state["lr"]
        self.warm_start_s = state.get("warm_start_s", 0.0)  # checkpoints before it was kept: none recorded

    def save(self) -> Path:
        path = checkpoint.save_atomic(self.state_dict(), self.checkpoint_path)
        self.saved_iteration = self.iteration
        return path

    # ------------------------------------------------------------------ collection

    @property
    def backend(self) -> str:
        """The collectors' backend, 'local' or 'ray' (the run config's)."""
        return self.cfg.backend

    def _make_collector(self):
        if self.backend == "ray":
            return _ray_collector(self.cfg, self.env_makers(), self.policy)
        if self.backend != "local":
            raise ValueError(f"backend must be 'local' or 'ray', got {self.backend!r}")
        return super()._make_collector()

    def _seed_collector(self, seed: int) -> None:
        if self.backend == "ray":  # one remote collector per worker: seed each, then reset
            n = self.cfg.envs_per_worker
            self.collector.map_fn("set_seed", [(seed + i * n,) for i in range(self.cfg.workers)])
            self.collector.map_fn("reset")
        else:
            super()._seed_collector(seed)

    # ------------------------------------------------------------------ learning

    def update(self, data: TensorDict) -> dict:
        """GAE, then ``epochs`` × ``minibatches`` clipped-PPO steps; then the normalizer takes the
        batch's statistics. In the first ``ppo.critic_warmup`` iterations the steps train the critic
        alone and the normalizer stays (``loss_bc`` NaN); with ``ppo.update_norm`` false it always
        stays. Returns mean losses, KL and the learning rate."""
        p = self.cfg.ppo
        reward = ("next", *group_key(self.GROUP, "reward"))
        with torch.no_grad():
            if p.reward_scale != 1.0:
                data[reward] = data[reward] * p.reward_scale
            self.norm(data["next"])
            self.gae(data)
            if self.demos is not None:  # the BC term's inputs, normalized as the batch's are
                demo_norm = self._normalized_demos()
                bc = demonstrations.bc_weight(p.bc_weight, p.bc_decay, self.iteration)
        flat = data.reshape(-1)
        gen = torch.Generator().manual_seed(iteration_seed(self.cfg.seed, self.iteration) + 1)
        logs = {"loss_objective": 0.0, "loss_critic": 0.0, "kl": 0.0}
        if self.demos is not None:
            logs["loss_bc"] = 0.0
        steps = 0
        params = list(self.loss.parameters())
        warmup = self.iteration < p.critic_warmup  # the critic alone: the actor's terms left out
        for _ in range(p.epochs):
            for idx in torch.randperm(flat.shape[0], generator=gen).chunk(p.minibatches):
                out = self.loss(flat[idx])
                total = out["loss_critic"] if warmup else (
                    out["loss_objective"] + out["loss_critic"] + out.get("loss_entropy", torch.zeros(())))
                if self.demos is not None and not warmup:
                    loss_bc = self._bc_loss(demo_norm, torch.randint(len(demo_norm), (len(idx),), generator=gen))
                    total = total + bc * loss_bc
                    logs["loss_bc"] += float(loss_bc.detach())
                self.optim.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(params, p.max_grad_norm)
                kl = float(out["kl_approx"].detach())
                if p.lr_schedule == "adaptive" and not warmup:  # an unchanged actor's KL says nothing
                    self.lr = adapt_lr(self.lr, kl, p.desired_kl)
                for group in self.optim.param_groups:
                    group["lr"] = self.lr
                self.optim.step()
                logs["loss_objective"] += float(out["loss_objective"].detach())
                logs["loss_critic"] += float(out["loss_critic"].detach())
                logs["kl"] += kl
                steps += 1
        if warmup and "loss_bc" in logs:
            logs["loss_bc"] = float("nan")
        if p.update_norm and not warmup:
            self.norm.module.update(data[group_key(self.GROUP, OBS)])
        self.collector.update_policy_weights_()
        return {k: v / steps for k, v in logs.items()} | {"lr": self.lr}

    # ------------------------------------------------------------------ loop

    def train(self, progress: bool = True) -> list[dict]:
        """Run to ``cfg.iterations`` (``RunFolder.iterate``); returns the rows written to progress.csv this call."""
        return self.iterate("PPO iterations", progress,
                            lambda row: {"ret": f"{row['episode_return']:.1f}", "fps": f"{row['fps']:.0f}"})

    def step(self) -> dict:
        """One iteration: a batch, the update, the success evaluation when due; returns its row."""
        t0 = time.perf_counter()
        data = self.collect()
        t1 = time.perf_counter()
        stats = self._batch_stats(data)  # before the update scales the rewards
        logs = self.update(data)
        t2 = time.perf_counter()
        self.frames += data.numel()
        self.iteration += 1
        return {"iteration": self.iteration, "frames": self.frames, **stats, **logs, "std": self._std(),
                "collect_s": t1 - t0, "update_s": t2 - t1, "fps": data.numel() / (t2 - t0), **self._evaluation()}

    def _batch_stats(self, data: TensorDict) -> dict:
        """The row's figures of the batch (``episode_stats``)."""
        return episode_stats(data)

    def _evaluation(self) -> dict:
        """The row's success evaluation (NaN when not due)."""
        return {"eval_success": self.evaluate_success() if self._eval_due() else float("nan")}

    def _std(self) -> float:
        """Mean policy std over the action dims (state-independent)."""
        with torch.no_grad():
            probe = TensorDict({OBS_NORM: torch.zeros(1, self.obs_dim)}, [1])
            return float(self.actor(probe)["scale"].mean())


def group_key(group: str | None, name: str) -> tuple[str, ...]:
    """The key of entry ``name`` of an agent group's (``(group, name)``), or the root's (``(name,)``)."""
    return (name,) if group is None else (group, name)


def ppo_loss(actor, critic, p: PPOConfig, group: str | None = None) -> tuple[ClipPPOLoss, GAE]:
    """``ClipPPOLoss`` (value clipping at ``p.clip`` when ``p.clip_value``, advantages normalized
    per minibatch) and ``GAE`` of PPO settings ``p``; with ``group``, on the keys of that TorchRL
    agent group (rewards, dones, values and advantages per agent, each agent's advantages normalized
    on their own)."""
    loss = ClipPPOLoss(actor, critic, clip_epsilon=p.clip, entropy_bonus=p.entropy_coef > 0,
                       entropy_coeff=p.entropy_coef, critic_coeff=p.value_coef, loss_critic_type="l2",
                       normalize_advantage=True, clip_value=p.clip if p.clip_value else None,
                       normalize_advantage_exclude_dims=() if group is None else (-2,))  # (..., agents, 1)
    gae = GAE(gamma=p.gamma, lmbda=p.lmbda, value_network=critic, average_gae=False)
    if group is not None:
        keys = {name: (group, name) for name in ("reward", "done", "terminated", "advantage", "value_target")}
        loss.set_keys(**keys, value=(group, "state_value"), action=(group, "action"))
        gae.set_keys(**keys, value=(group, "state_value"))
    return loss, gae


def _ray_collector(cfg: TrainConfig, makers: list, policy):
    """TorchRL's RayCollector: ``workers`` remote single-process collectors sharing each synchronous
    batch of ``frames_per_batch``; a local Ray instance with ``workers`` CPUs unless ``ray_address``.
    (Its iterator stops at ``total_frames``, so that is set out of reach.)"""
    from torchrl.collectors.distributed import RayCollector

    init = {"address": cfg.ray_address} if cfg.ray_address else {"num_cpus": cfg.workers, "include_dashboard": False}
    collector = RayCollector(makers, policy, frames_per_batch=cfg.frames_per_batch,
                             total_frames=2**62,
                             sync=True, num_collectors=cfg.workers, ray_init_config=init,
                             remote_configs={"num_cpus": 1},
                             collector_kwargs={"auto_register_policy_transforms": False})
    collector.update_policy_weights_(policy)  # the remote copies start from the learner's weights
    return collector


def episode_stats(data: TensorDict, group: str | None = None) -> dict:
    """Mean return of the episodes that ended in ``data`` (NaN if none), mean step reward, and the
    fraction of episodes that ended early (physics blow-ups, or terminations); with ``group``, the
    returns and rewards are that agent group's, averaged over its agents."""
    done = data["next", "done"].squeeze(-1)
    returns = data[("next", *group_key(group, "episode_reward"))][done]
    steps = data["next", "step_count"].squeeze(-1)[done]
    full = int(steps.max()) if len(steps) else 0
    return {"episode_return": float(returns.mean()) if len(returns) else float("nan"),
            "step_reward": float(data[("next", *group_key(group, "reward"))].mean()), "episodes": int(done.sum()),
            "early_end": float((steps < full).float().mean()) if len(steps) else 0.0}
