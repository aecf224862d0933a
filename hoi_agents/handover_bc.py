"""The handover agent's offline behaviour-cloning warm start (``hoi train handover --algo bc``; not SPEC,
whose stage 1 learns online from its first episode: there an update costs 0.2-0.45 s beside the env's
15-18 frames/s, so stage 1 saw about 1,600 labelled frames an hour on this CPU).

The dataset first (:mod:`hoi_agents.handover_bc_data`: ``data.episodes`` of stage 1's expert episodes,
collected in ``data.workers`` processes into the run's ``data/``; a rerun collects only the chunks
it lacks), then ``iterations`` epochs over its labelled frames (the first ``data.val_chunks`` chunks
held out) in minibatches of ``batch_size``: Adam (the encoder at ``encoder_lr``, the rest at ``lr``)
on the stage-1 actor's imitation terms, ``L_BC + aux_weight L_AUX``
(:func:`hoi_agents.td3bc_loss.imitation_losses`: L1 on the gripper control points, the goal head's
auxiliary). With ``data.dagger_every`` > 0, every that many epochs a DAgger round: the actor drives
``data.dagger_episodes`` episodes, the expert labels each state, they join the training frames.

Outputs in the run folder: ``progress.csv`` and TensorBoard, one row per epoch (the training and
validation losses, frames, episodes, times), ``checkpoint.pt`` (config, actor, optimizer, epoch;
``ALGO`` under ``"algo"``) every ``checkpoint_every`` epochs and at the end. A TD3 + BC run starts its
actor from it (``hoi train handover --init RUN``, stage 1 or 2) and ``hoi eval handover --policy``
evaluates it (:func:`hoi_agents.handover_policy.load_actor_policy`). Each epoch's order is drawn from
(seed, epoch), so a resumed run reproduces the uninterrupted one.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from hoi_agents import checkpoint
from hoi_agents.config import to_dict
from hoi_agents.handover_bc_data import collect_round, frames_of, load_round
from hoi_agents.handover_config import BCConfig
from hoi_agents.handover_models import make_actor
from hoi_agents.handover_policy import WARM_START
from hoi_agents.ppo import iteration_seed
from hoi_agents.run_folder import RunFolder
from hoi_agents.td3bc_loss import imitation_losses, param_groups

ALGO = WARM_START  # a warm start's checkpoint says so under "algo"
DATA = "data"
EVAL_BATCH = 512  # frames per forward pass of the validation losses


class BCTrainer(RunFolder):
    """The data and the epochs of ``cfg`` (module docstring); ``train()`` runs to ``cfg.iterations``.
    ``resume=True`` continues from ``run_dir/checkpoint.pt`` (``cfg`` must match the run's but
    ``RESUMABLE``: a larger ``data.episodes`` extends the dataset)."""

    CONFIG = BCConfig
    RESUMABLE = ("iterations", "checkpoint_every", "data.episodes", "data.workers")

    def __init__(self, cfg: BCConfig, run_dir: str | Path, resume: bool = False):
        cfg.validate()
        state = self._open(cfg, run_dir, resume)
        self.cfg = cfg
        torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        self.actor = make_actor(cfg.proprio, cfg.net)
        self.optim = torch.optim.Adam(param_groups(self.actor.named_parameters(), cfg.lr, cfg.encoder_lr))
        self.iteration, self.frames = 0, 0
        if state is not None:
            self.actor.load_state_dict(state["actor"])
            self.optim.load_state_dict(state["optim"])
            self.iteration, self.frames = state["iteration"], state["frames"]
        self.saved_iteration = self.iteration if state is not None else None
        self._train: TensorDict | None = None
        self._val: TensorDict | None = None
        self._rounds = 0  # DAgger rounds in the training frames
        self.episodes = 0

    def close(self) -> None:
        pass  # the collection's envs live in its worker calls

    @property
    def data_dir(self) -> Path:
        return self.run_dir / DATA

    def make_data(self, progress: bool = True) -> None:
        """The expert chunks (collected where missing) and the DAgger rounds the run has reached (a
        resumed run's are on disk) as the training and validation frames."""
        if self._train is not None:
            return
        collect_round(self.cfg, self.data_dir, 0, progress=progress)
        chunks = load_round(self.cfg, self.data_dir, 0)
        v = self.cfg.data.val_chunks
        self._val, self._train = frames_of(chunks[:v]), frames_of(chunks[v:])
        self.episodes = sum(len(c["episodes"]) for c in chunks)
        for r in range(1, self._dagger_round() + 1):
            self._add_round(r, progress)

    def _dagger_round(self) -> int:
        """The DAgger rounds the run has collected before its next epoch."""
        every = self.cfg.data.dagger_every
        return self.iteration // every if every else 0

    def _add_round(self, round_: int, progress: bool) -> None:
        """Round ``round_`` (collected now with the current actor where missing) joins the training frames."""
        collect_round(self.cfg, self.data_dir, round_, self.actor.state_dict(), progress)
        chunks = load_round(self.cfg, self.data_dir, round_)
        self._train = torch.cat([self._train, frames_of(chunks)])
        self.episodes += sum(len(c["episodes"]) for c in chunks)
        self._rounds = round_

    def losses(self, data: TensorDict) -> tuple[float, float]:
        """Mean L_BC and L_AUX of the actor on ``data`` (NaN without frames)."""
        if len(data) == 0:
            return float("nan"), float("nan")
        bc, aux = [], []
        with torch.no_grad():
            for batch in data.split(EVAL_BATCH):
                out = self.actor(batch.select(*self.actor.in_keys))
                b, a = imitation_losses(out, batch)
                bc.append(float(b) * len(batch))
                aux.append(float(a) * len(batch))
        return sum(bc) / len(data), sum(aux) / len(data)

    def step(self) -> dict:
        """One epoch (after a DAgger round when one is due); returns its progress row."""
        cfg, t0 = self.cfg, time.perf_counter()
        self.make_data(progress=False)
        if self._dagger_round() > self._rounds:
            self._add_round(self._dagger_round(), progress=False)
        t1 = time.perf_counter()
        seed = iteration_seed(cfg.seed, self.iteration)
        order = torch.randperm(len(self._train), generator=torch.Generator().manual_seed(seed))
        bc, aux = [], []
        for index in order.split(cfg.batch_size):
            batch = self._train[index]
            loss_bc, loss_aux = imitation_losses(self.actor(batch.select(*self.actor.in_keys)), batch)
            self.optim.zero_grad()
            (loss_bc + cfg.aux_weight * loss_aux).backward()
            self.optim.step()
            bc.append(float(loss_bc.detach()))
            aux.append(float(loss_aux.detach()))
        t2 = time.perf_counter()
        self.iteration += 1
        self.frames = len(self._train) + len(self._val)
        val_bc, val_aux = self.losses(self._val)
        return {"iteration": self.iteration, "frames": self.frames, "episodes": self.episodes,
                "dagger_rounds": self._rounds, "loss_bc": float(np.mean(bc)), "loss_aux": float(np.mean(aux)),
                "val_bc": val_bc, "val_aux": val_aux, "collect_s": t1 - t0, "epoch_s": t2 - t1}

    def save(self) -> Path:
        path = checkpoint.save_atomic({"config": to_dict(self.cfg), "algo": ALGO, "iteration": self.iteration,
                                       "frames": self.frames, "actor": self.actor.state_dict(),
                                       "optim": self.optim.state_dict()}, self.checkpoint_path)
        self.saved_iteration = self.iteration
        return path

    def train(self, progress: bool = True) -> list[dict]:
        """The data (where missing), then epochs to ``cfg.iterations``; returns this call's rows."""
        self.make_data(progress)
        return self.iterate("BC warm-start epochs", progress,
                            lambda row: {"bc": f"{row['loss_bc']:.4f}", "val_bc": f"{row['val_bc']:.4f}",
                                         "frames": row["frames"]})
