"""TD3 training of a D-Grasp policy from TorchRL parts (``hoi train dgrasp --algo td3``).

Agent (``hoi_agents.models.make_td3_agent``): a deterministic actor (running observation
normalizer → MLP → tanh scaled to the action bounds, last layer zero-initialized: the untrained
actor acts exactly 0, which under ``--env.base-controller approach_close`` replays the scripted
controller) and twin critics Q(normalized observation, action). Exploration: TorchRL's
``AdditiveGaussianModule`` (white noise) or ``OrnsteinUhlenbeckProcessModule`` (time-correlated,
its state carried in the collector's tensordict and zeroed at each episode's first step through
the envs' ``is_init``), std ``td3.noise_std`` in action units.

An iteration: collect ``steps_per_env`` frames per env with the exploration policy
(``hoi_agents.dgrasp_trainer``: the collectors PPO uses, seeded by (seed, iteration)), add them to
a TorchRL ``TensorDictReplayBuffer`` (``LazyTensorStorage``, raw observations), merge their
observation statistics into the normalizer, then, once the buffer holds ``td3.learning_starts``
frames, ``round(td3.updates_per_frame × frames)`` updates on batches normalized with the current
statistics: TorchRL's ``TD3Loss`` (clipped double-Q, target-policy smoothing, L2 Bellman error)
for the critics; every ``td3.policy_delay``-th update the actor and ``SoftUpdate`` of the targets.
The actor loss is TD3's −Q(s, π(s)), or with ``td3.bc_weight`` α > 0 TD3+BC's (Fujimoto & Gu 2021)
−α Q / mean|Q| + mean((π(s) / σ)²) with the base controller as the behaviour policy: the BC term pulls the
residual towards 0, the scripted controller (with base controller 'none', towards the zero action).
The BC term is in units of the exploration std σ (``td3.noise_std``), not TD3+BC's raw actions: the
buffer's actions lie within a few σ of the actor's, and the critic knows nothing further out (with
σ = 0.03 and raw units, α = 2.5 let the actor leave that region and drop the mustard grasps).

Outputs in the run folder as PPO's (progress.csv, ``tb/``, config.json) and ``checkpoint.pt``
(atomic, ``state["algorithm"] = "td3"``, read by ``hoi_agents.policy.load_policy``) with the replay
buffer dumped beside it (``buffer-<iteration>/``, TorchRL's ``dumps``; the checkpoint names its
folder, older ones are removed after the checkpoint is written). Determinism and resume: the
collection, the batches' sampler and the target noise are seeded by (seed, iteration), so a run
resumed from its checkpoint (weights, targets, optimizers, normalizer, update count, buffer)
reproduces the uninterrupted run.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import AdditiveGaussianModule, OrnsteinUhlenbeckProcessModule
from torchrl.objectives import SoftUpdate, TD3Loss

from hoi_agents import registry
from hoi_agents.config import TD3RunConfig, to_dict
from hoi_agents.dgrasp_trainer import DGraspTrainer, iteration_seed
from hoi_agents.models import ACTION, OBS, OBS_NORM, make_td3_agent
from hoi_agents.ppo import episode_stats

# what the buffer keeps of each frame: the observation, the action and the transition
KEEP = (OBS, ACTION, ("next", OBS), ("next", "reward"), ("next", "done"), ("next", "terminated"))


def exploration_module(cfg, spec):
    """TorchRL's exploration module for ``cfg.noise`` with std ``cfg.noise_std`` (action units) on the
    ``action`` of a policy with action spec ``spec``, projected into its bounds. OU runs per step
    (dt 1) with mean reversion θ and σ = std·√(1 − (1 − θ)²), so that its stationary std is
    ``noise_std``; it restarts from 0 where ``is_init`` is set."""
    if cfg.noise == "ou":
        sigma = cfg.noise_std * math.sqrt(1.0 - (1.0 - cfg.ou_theta) ** 2)
        return OrnsteinUhlenbeckProcessModule(spec, eps_init=1.0, eps_end=1.0, theta=cfg.ou_theta, sigma=sigma,
                                              dt=1.0, safe=True)
    return AdditiveGaussianModule(spec, sigma_init=float(cfg.noise_std), sigma_end=float(cfg.noise_std))


class TD3Trainer(DGraspTrainer):
    """Builds the agent, the loss and the replay buffer for ``cfg``; ``train()`` runs to
    ``cfg.iterations`` (module docstring). ``resume=True`` continues from ``run_dir/checkpoint.pt``;
    ``cfg`` must match the checkpoint's config except ``RESUMABLE`` (ValueError naming the others).
    The collector starts on the first ``collect()``; ``close()``, or leaving a ``with`` block,
    stops it."""

    CONFIG = TD3RunConfig
    RESUMABLE = ("iterations", "checkpoint_every", "eval_every", "eval_references", "eval_seeds")  # fields a resumed run may change
    INIT_TRACKER = True  # OU noise restarts at each episode's first step

    def __init__(self, cfg: TD3RunConfig, run_dir: str | Path, resume: bool = False):
        state, spec = self._start(cfg, run_dir, resume)
        t = cfg.td3
        self.norm, self.actor, critics = make_td3_agent(self.obs_dim, spec.space.low, spec.space.high, t)
        self.policy = TensorDictSequential(self.norm, self.actor, exploration_module(t, spec))
        self.loss = TD3Loss(self.actor, critics, num_qvalue_nets=2, action_spec=spec, policy_noise=t.target_noise,
                            noise_clip=t.target_noise_clip, loss_function="l2")
        self.loss.make_value_estimator(gamma=t.gamma)
        self.target = SoftUpdate(self.loss, tau=t.tau)
        self.actor_optim = torch.optim.Adam(self.loss.actor_network_params.values(True, True), lr=t.actor_lr)
        self.critic_optim = torch.optim.Adam(self.loss.qvalue_network_params.values(True, True), lr=t.critic_lr)
        self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(t.buffer_size), batch_size=t.batch_size)
        self.iteration, self.frames, self.updates = 0, 0, 0
        if state is not None:
            self._load_state(state)
        self.saved_iteration = self.iteration if state is not None else None  # the checkpoint's, if any

    # ------------------------------------------------------------------ state

    def state_dict(self) -> dict:
        """The checkpoint without the buffer (``save`` adds its folder's name)."""
        return {"algorithm": "td3", "task": registry.task_of(self.cfg.env), "config": to_dict(self.cfg),
                "iteration": self.iteration, "frames": self.frames, "updates": self.updates,
                "norm": self.norm.state_dict(), "actor": self.actor.state_dict(), "loss": self.loss.state_dict(),
                "actor_optim": self.actor_optim.state_dict(), "critic_optim": self.critic_optim.state_dict(),
                "obs_dim": self.obs_dim, "act_dim": self.act_dim}

    def _load_state(self, state: dict) -> None:
        self.norm.load_state_dict(state["norm"])
        self.loss.load_state_dict(state["loss"])  # the actor's parameters are the loss' own
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.buffer.loads(self.run_dir / state["buffer"])
        self.iteration, self.frames, self.updates = state["iteration"], state["frames"], state["updates"]

    def save(self) -> Path:
        """The checkpoint and the buffer (module docstring); returns the checkpoint's path."""
        return self._save_with_buffer(self.buffer, self.state_dict())

    # ------------------------------------------------------------------ learning

    def prepare(self, batch: TensorDictBase) -> TensorDictBase:
        """A sampled batch (B,) as the loss reads it: ``observation_norm`` and ``("next",
        "observation_norm")`` (B, obs_dim) by the current statistics, the reward (B, 1) scaled."""
        with torch.no_grad():
            batch[OBS_NORM] = self.norm.module(batch[OBS])
            batch["next", OBS_NORM] = self.norm.module(batch["next", OBS])
            batch["next", "reward"] = batch["next", "reward"] * self.cfg.td3.reward_scale
        return batch

    def actor_loss(self, batch: TensorDictBase) -> tuple[torch.Tensor, dict]:
        """TD3's actor loss −mean Q1(s, π(s)), or TD3+BC's with ``bc_weight`` α > 0 (module
        docstring); with its figures."""
        loss_q, meta = self.loss.actor_loss(batch)
        alpha = self.cfg.td3.bc_weight
        if alpha == 0:
            return loss_q, {"loss_actor": float(loss_q.detach()), "loss_bc": math.nan}
        with self.loss.actor_network_params.to_module(self.loss.actor_network):
            action = self.loss.actor_network(batch.select(OBS_NORM).clone())[ACTION]
        scale = meta["state_action_value_actor"][0].abs().mean().clamp_min(1e-6)  # detached
        loss_bc = (action / self.cfg.td3.noise_std).pow(2).mean()  # in units of the exploration std
        total = alpha * loss_q / scale + loss_bc
        return total, {"loss_actor": float(total.detach()), "loss_bc": float(loss_bc.detach())}

    def update(self, batch: TensorDictBase) -> dict:
        """One critic step on ``batch``; every ``policy_delay``-th call also an actor step and a soft
        target update. Returns its figures (the actor's NaN on a critic-only step)."""
        batch = self.prepare(batch)
        loss_q, meta = self.loss.value_loss(batch)
        self.critic_optim.zero_grad()
        loss_q.backward()
        self.critic_optim.step()
        logs = {"loss_qvalue": float(loss_q.detach()), "q": float(meta["pred_value"].mean()),
                "loss_actor": math.nan, "loss_bc": math.nan}
        if self.updates % self.cfg.td3.policy_delay == 0:
            loss_pi, actor_logs = self.actor_loss(batch)
            self.actor_optim.zero_grad()
            loss_pi.backward()
            self.actor_optim.step()
            self.target.step()
            logs.update(actor_logs)
        self.updates += 1
        return logs

    # ------------------------------------------------------------------ loop

    def train(self, progress: bool = True) -> list[dict]:
        """Run to ``cfg.iterations`` (``RunFolder.iterate``); returns the rows written to progress.csv this call."""
        return self.iterate("TD3 iterations", progress,
                            lambda row: {"ret": f"{row['episode_return']:.1f}", "q": f"{row['q']:.2f}",
                                         "fps": f"{row['fps']:.0f}"})

    def step(self) -> dict:
        """One iteration (module docstring): its progress row."""
        t = self.cfg.td3
        t0 = time.perf_counter()
        data = self.collect()
        frames = data.reshape(-1)
        self.buffer.extend(frames.select(*KEEP).clone())
        self.norm.module.update(frames[OBS])
        t1 = time.perf_counter()
        seed = iteration_seed(self.cfg.seed, self.iteration)
        torch.manual_seed(seed + 2)  # the target-policy noise
        self.buffer.set_rng(torch.Generator().manual_seed(seed + 1))
        logs = {"loss_qvalue": [], "q": [], "loss_actor": [], "loss_bc": []}  # each update's, NaNs left out
        if len(self.buffer) >= t.learning_starts:
            for _ in range(round(t.updates_per_frame * frames.numel())):
                for k, v in self.update(self.buffer.sample()).items():
                    if not math.isnan(v):
                        logs[k].append(v)
        self.collector.update_policy_weights_()  # the actor's and the normalizer's
        t2 = time.perf_counter()
        self.frames += frames.numel()
        self.iteration += 1
        return {"iteration": self.iteration, "frames": self.frames, **episode_stats(data),
                **{k: float(np.mean(v)) if v else math.nan for k, v in logs.items()}, "buffer": len(self.buffer), "updates": self.updates,
                "collect_s": t1 - t0, "update_s": t2 - t1, "fps": frames.numel() / (t2 - t0),
                "eval_success": self.evaluate_success() if self._eval_due() else math.nan}
