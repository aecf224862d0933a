"""TD3 + BC training of the handover agent (SPEC §3 "Agent"; ``hoi train handover --algo td3bc``), stage
1 or 2.

An iteration is one episode of the stage (stage 1: :class:`hoi_agents.handover_stage1.Stage1Collector`,
sequential, expert or RL, home or a random start, DART, DAgger; stage 2:
:class:`hoi_agents.handover_stage2.Stage2Collector`, simultaneous, from home, the frozen stage-1 actor
as teacher, no DAgger) added to a TorchRL ``TensorDictReplayBuffer``
(``LazyTensorStorage``, ``buffer_size`` transitions), then ``update_ratio`` × its transitions
updates (:class:`hoi_agents.td3bc_loss.TD3BCLearner`: TorchRL's ``TD3Loss`` + BC, ``SoftUpdate``)
on batches of ``batch_size`` once the buffer holds that many. Every ``eval_every`` iterations the
actor (with the stage's grasp decision, :class:`hoi_agents.handover_policy.ActorPolicy`) runs the
handover benchmark's episode on each of the run's scenes (the stage's setting, the human moving).

A warm start (``init``: a ``hoi train handover --algo bc`` run, :mod:`hoi_agents.handover_bc`, stage 1
or 2): the actor and its target start as the warm start's actor, the critics fresh.
Stage 2 (``stage=2``, ``init``: the stage-1 run): the actor, the critics and their targets start as
the stage-1 checkpoint's (its network sizes and ``proprio`` must be the run's), the optimizers and
the replay buffer start empty (stage 2's own), the teacher is a copy of the stage-1 actor that no
optimizer holds (``requires_grad`` off) and is saved with stage 2's checkpoints, so a resumed stage 2
needs the stage-1 run no longer; λ is ``stage2.bc_weight``.

Outputs in the run folder: ``progress.csv`` and TensorBoard (``tb/``) one row per iteration,
``checkpoint.pt`` every ``checkpoint_every`` iterations and at the end (atomic), with the replay
buffer dumped beside it (``buffer-<iteration>/``, TorchRL's ``dumps``; the checkpoint names its
folder, older ones are removed after the checkpoint is written).

Determinism and resume: each iteration draws its episode from a generator seeded by (seed,
iteration), and seeds torch (TD3's target noise) and the buffer's sampler from them, so a run resumed
from its checkpoint (weights, optimizers, update count, buffer) reproduces the uninterrupted run.
"""

from __future__ import annotations

import math
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from hoi_agents import checkpoint
from hoi_agents.config import differences, get, to_dict
from hoi_agents.handover_config import TD3BCConfig
from hoi_agents.handover_models import make_actor, make_critics
from hoi_agents.handover_policy import WARM_START, ActorPolicy, actor_config, run_expert, run_label
from hoi_agents.handover_stage1 import Stage1Collector
from hoi_agents.handover_stage2 import Stage2Collector
from hoi_agents.ppo import iteration_seed
from hoi_agents.run_folder import CHECKPOINT, RunFolder
from hoi_agents.td3bc_loss import TD3BCLearner
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.handover_benchmark import run_episode

LOSSES = ("loss_qvalue", "q", "loss_critic_aux", "loss_bc", "loss_ddpg", "loss_aux")
SETTINGS = {1: "sequential", 2: "simultaneous"}  # each stage's env setting


def init_checkpoint(cfg: TD3BCConfig) -> dict:
    """The checkpoint of the run ``cfg.init`` (its folder or its checkpoint file) the run starts from:
    stage 2 a stage-1 TD3 + BC run or a warm start (``--algo bc``), stage 1 a warm start; ValueError
    when it is neither, or its networks (``net.*``, ``proprio``), expert (``stage1.expert_hand_aware``) or
    grasp phase (``env.grasp_standoff``) are not ``cfg``'s."""
    path = Path(cfg.init)
    state = checkpoint.load(path / CHECKPOINT if path.is_dir() else path)
    warm_start = state.get("algo") == WARM_START
    if "actor" not in state or not (warm_start or "learner" in state):
        raise ValueError(f"init: {path} is neither a TD3 + BC handover run (hoi train handover --stage 1) nor a warm "
                         "start (--algo bc)")
    first = actor_config(state)
    if not warm_start and (first.stage != 1 or cfg.stage != 2):
        raise ValueError(f"init: {path} is a stage-{first.stage} TD3 + BC run; stage 2 starts from a stage-1 run or a "
                         f"warm start, stage 1 from a warm start (--algo bc; a TD3 + BC run continues with --resume)")
    changed = [(f"net.{n}", a, b) for n, a, b in differences(first.net, cfg.net)]
    for name in ("proprio", "stage1.expert_hand_aware", "env.grasp_standoff"):
        if get(first, name) != get(cfg, name):
            changed.append((name, get(first, name), get(cfg, name)))
    if changed:
        raise ValueError(f"init: stage {cfg.stage} keeps the networks and the expert of the run it starts from, but "
                         + ", ".join(f"{n} is {a!r} in {path}, {b!r} asked" for n, a, b in changed))
    return state


class TD3BCTrainer(RunFolder):
    """Builds the env, agent, learner and buffer for ``cfg``; ``train()`` runs to ``cfg.iterations``
    (module docstring). ``resume=True`` continues from ``run_dir/checkpoint.pt``; ``cfg`` must match
    the checkpoint's config except ``RESUMABLE`` (ValueError naming the others). ``close()``, or
    leaving a ``with`` block, closes the env."""

    CONFIG = TD3BCConfig
    RESUMABLE = ("iterations", "checkpoint_every", "eval_every")  # fields a resumed run may change

    def __init__(self, cfg: TD3BCConfig, run_dir: str | Path, resume: bool = False):
        cfg.validate()
        state = self._open(cfg, run_dir, resume)
        self.cfg = cfg
        torch.set_num_threads(cfg.torch_threads)
        first = init_checkpoint(cfg) if cfg.init and state is None else None
        self.env = HandoverEnv(**{**cfg.env.env_kwargs(), "setting": SETTINGS[cfg.stage]})
        torch.manual_seed(cfg.seed)
        t = cfg.td3
        self.actor = make_actor(cfg.proprio, cfg.net)
        self.learner = TD3BCLearner(self.actor, make_critics(cfg.proprio, 2, cfg.net), gamma=t.gamma, tau=t.tau,
                                    lr=t.lr, encoder_lr=t.encoder_lr, policy_delay=t.policy_delay,
                                    bc_weight=cfg.bc_weight, policy_noise=t.policy_noise, noise_clip=t.noise_clip,
                                    aux_weight=t.aux_weight)
        self.buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(t.buffer_size), batch_size=t.batch_size)
        if cfg.stage == 1:
            self.teacher = None
            self.policy = ActorPolicy(self.actor, cfg.net.points, expert=run_expert(cfg), run=run_label(cfg))
            self.collector = Stage1Collector(self.env, self.policy, cfg.stage1, t.explore_noise)
        else:
            self.teacher = make_actor(cfg.proprio, cfg.net).requires_grad_(False)
            self.policy = ActorPolicy(self.actor, cfg.net.points, expert=run_expert(cfg), grasp=cfg.stage2.grasp,
                                      run=run_label(cfg))
            self.collector = Stage2Collector(self.env, self.policy,
                                             ActorPolicy(self.teacher, cfg.net.points, expert=run_expert(cfg)),
                                             cfg.stage2, t.explore_noise)
        self.iteration, self.frames = 0, 0
        self._recent: deque[tuple[bool, bool]] = deque(maxlen=20)  # (rl, success) of the last episodes: the bar
        if state is not None:
            self._load_state(state)
        elif first is not None:  # from another run: its networks, a fresh buffer and optimizers
            if "learner" in first:  # stage 2 from stage 1: the actor, critics and targets
                self.learner.load_networks(first["learner"])
            else:  # from a warm start: its actor (the targets with it), fresh critics
                self.learner.load_actor(first["actor"])
            if self.teacher is not None:
                self.teacher.load_state_dict(first["actor"])
        self.saved_iteration = self.iteration if state is not None else None  # the checkpoint's, if any

    def close(self) -> None:
        self.env.close()

    # ------------------------------------------------------------------ state

    def _load_state(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.learner.load_state_dict(state["learner"])
        if self.teacher is not None:
            self.teacher.load_state_dict(state["teacher"])
        self.buffer.loads(self.run_dir / state["buffer"])
        self.iteration, self.frames = state["iteration"], state["frames"]

    def save(self) -> Path:
        """The checkpoint and the buffer (module docstring); returns the checkpoint's path."""
        teacher = {} if self.teacher is None else {"teacher": self.teacher.state_dict()}
        return self._save_with_buffer(self.buffer, {
            "config": to_dict(self.cfg), "iteration": self.iteration, "frames": self.frames,
            "actor": self.actor.state_dict(), "learner": self.learner.state_dict(), **teacher})

    # ------------------------------------------------------------------ one iteration

    def step(self) -> dict:
        """One iteration (module docstring); returns its progress row."""
        cfg, seed = self.cfg, iteration_seed(self.cfg.seed, self.iteration)
        t0 = time.perf_counter()
        data, episode = self.collector.episode(np.random.default_rng([cfg.seed, self.iteration]))
        self.buffer.extend(data)
        t1 = time.perf_counter()
        torch.manual_seed(seed)
        self.buffer.set_rng(torch.Generator().manual_seed(seed + 1))
        logs = {k: [] for k in LOSSES}
        if len(self.buffer) >= cfg.td3.batch_size:
            for _ in range(round(cfg.td3.update_ratio * len(data))):
                for k, v in self.learner.update(self.buffer.sample()).items():
                    logs[k].append(v)
        t2 = time.perf_counter()
        self.frames += len(data)
        self.iteration += 1
        evaluated = cfg.eval_every and self.iteration % cfg.eval_every == 0
        self._recent.append((episode["rl"], episode["success"]))
        return {"iteration": self.iteration, "frames": self.frames, "rl": int(episode["rl"]),
                "random_start": int(episode["random_start"]), "steps": episode["steps"], "labels": episode["labels"],
                "success": int(episode["success"]), "buffer": len(self.buffer),
                "updates": self.learner.updates,
                **{k: _mean(v) for k, v in logs.items()},
                "eval_success": self.evaluate() if evaluated else math.nan,
                "collect_s": t1 - t0, "update_s": t2 - t1}

    def evaluate(self) -> float:
        """Success share of the actor (the stage's grasp decision) over the run's scenes, one benchmark
        episode each (the stage's setting, the human moving; seed = the scene's index)."""
        return float(np.mean([run_episode(self.env, self.policy, i, seed=i).success
                              for i in range(len(self.env.scenes))]))

    # ------------------------------------------------------------------ loop

    def train(self, progress: bool = True) -> list[dict]:
        """Run to ``cfg.iterations``; returns the rows written to progress.csv this call."""
        return self.iterate(f"TD3+BC stage {self.cfg.stage} episodes", progress, self._postfix)

    def _postfix(self, row: dict) -> dict:
        """The bar's figures: success of the last RL / expert episodes, the last BC loss, the buffer size."""
        rl = [s for r, s in self._recent if r]
        expert = [s for r, s in self._recent if not r]
        out = {"rl": f"{np.mean(rl):.2f}" if rl else "-", "expert": f"{np.mean(expert):.2f}" if expert else "-",
               "bc": f"{row['loss_bc']:.4f}", "buffer": row["buffer"]}
        if not math.isnan(row["eval_success"]):
            out["eval"] = f"{row['eval_success']:.2f}"
        return out


def _mean(values: list[float]) -> float:
    """The mean of the values that are not NaN (NaN if none is)."""
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan
