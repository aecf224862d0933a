"""Offline training of the handover agent's grasp predictor (SPEC §3; ``hoi train handover --algo
grasp-predictor``): the data first, one chunk per scene (:mod:`hoi_agents.grasp_data`, in the run's
``data/``; a resumed run makes only the missing ones), then ``iterations`` epochs of BCE on the
training scenes' samples (with ``data.actor``, its own approaches labelled too), in minibatches of ``batch_size`` (Adam); after each epoch the
probabilities on the training and the held-out scenes (``val_share`` of them, drawn by the seed)
give the loss, the ROC AUC, and, at the run's threshold, accuracy, precision and recall (progress.csv,
TensorBoard). ``checkpoint.pt`` (:func:`hoi_agents.grasp_predictor.predictor_state` + optimizer and
epoch) every ``checkpoint_every`` epochs and at the end; each epoch's order is drawn from (seed,
epoch), so a resumed run reproduces the uninterrupted one.
"""

from __future__ import annotations

import math
import time
from functools import partial
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from hoi_agents import checkpoint
from hoi_agents.grasp_data import CHUNK, label_scene, load_chunk, save_chunk
from hoi_agents.grasp_predictor import PREDICTOR, GraspPredictorNet, predictor_state
from hoi_agents.handover_config import GraspPredictorConfig
from hoi_agents.handover_models import subsample_points
from hoi_agents.handover_policy import load_actor_policy
from hoi_agents.ppo import iteration_seed
from hoi_agents.run_folder import RunFolder
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.envs.handover_starts import ArmStartSampler
from hoi_gym.evaluation import in_slices
from hoi_gym.experts import HandoverExpert
from hoi_gym.tasks.handover import grasp_fires

DATA = "data"


def held_out(n_scenes: int, share: float, seed: int) -> np.ndarray:
    """The sorted indices of the held-out scenes among ``n_scenes``: round(share × n) of them, at least
    one when ``share`` > 0, drawn by ``seed``; none with a single scene."""
    if n_scenes < 2 or share == 0:
        return np.zeros(0, int)
    k = min(n_scenes - 1, max(1, round(share * n_scenes)))
    return np.sort(np.random.default_rng(seed).permutation(n_scenes)[:k])


def classification(probability: np.ndarray, label: np.ndarray, threshold: float) -> dict[str, float]:
    """Accuracy, precision and recall of firing (``probability`` > ``threshold``) against ``label``
    (n,) bool, and the share of positive labels; NaN where undefined (no samples, none fired, no
    positive)."""
    fired = np.array([grasp_fires(p, threshold) for p in probability], bool)
    label = np.asarray(label, bool)
    hits = float((fired & label).sum())
    return {"accuracy": float((fired == label).mean()) if len(label) else math.nan,
            "precision": hits / fired.sum() if fired.any() else math.nan,
            "recall": hits / label.sum() if label.any() else math.nan,
            "positive": float(label.mean()) if len(label) else math.nan}


def roc_auc(probability: np.ndarray, label: np.ndarray) -> float:
    """The area under the ROC curve of ``probability`` (n,) against ``label`` (n,) bool: the chance that a
    positive scores above a negative, ties half (NaN without both)."""
    label = np.asarray(label, bool)
    pos, neg = np.asarray(probability)[label], np.asarray(probability)[~label]
    if not len(pos) or not len(neg):
        return math.nan
    return float((pos[:, None] > neg).mean() + 0.5 * (pos[:, None] == neg).mean())


class GraspPredictorTrainer(RunFolder):
    """The data and the epochs of ``cfg`` (module docstring); ``train()`` runs to ``cfg.iterations``.
    ``resume=True`` continues from ``run_dir/checkpoint.pt`` (``cfg`` must match the run's but
    ``RESUMABLE``); usable as a ``with`` block (its envs live only while its data are labelled)."""

    CONFIG = GraspPredictorConfig
    RESUMABLE = ("iterations", "checkpoint_every", "data.workers")

    def __init__(self, cfg: GraspPredictorConfig, run_dir: str | Path, resume: bool = False):
        cfg.validate()
        state = self._open(cfg, run_dir, resume)
        self.cfg = cfg
        torch.set_num_threads(cfg.torch_threads)
        data_actor(cfg)  # before any data: a bad path fails first
        self.scene_count = cfg.env.scene_count()
        torch.manual_seed(cfg.seed)
        self.net = GraspPredictorNet(cfg.net, cfg.hidden, cfg.xyz_scale)
        self.optim = torch.optim.Adam(self.net.parameters(), lr=cfg.lr)
        self.val_scenes = held_out(self.scene_count, cfg.val_share, cfg.seed)
        self.iteration, self.frames = 0, 0
        self._data: dict[str, tuple[torch.Tensor, torch.Tensor]] | None = None
        if state is not None:
            self.net.load_state_dict(state[PREDICTOR])
            self.optim.load_state_dict(state["optim"])
            self.iteration, self.frames = state["iteration"], state["frames"]
        self.saved_iteration = self.iteration if state is not None else None

    def close(self) -> None:
        """Nothing to close: each labelling slice closes its own envs."""

    @property
    def data_dir(self) -> Path:
        return self.run_dir / DATA

    def make_data(self, progress: bool = True) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        """Every scene's chunk (labelled now where missing), as ``train`` / ``val`` tensors: points
        (n, net.points, 5) and labels (n,) float."""
        if self._data is not None:
            return self._data
        scenes = range(self.scene_count)
        missing = [scene for scene in scenes if not (self.data_dir / CHUNK.format(scene)).is_file()]
        if missing:
            self.data_dir.mkdir(parents=True, exist_ok=True)
            in_slices(partial(_label_slice, self.cfg, self.data_dir), missing, self.cfg.data.workers,
                      "grasp-predictor data (scenes)" if progress else None, "grasp-predictor data")
        chunks = [load_chunk(self.data_dir, scene) for scene in scenes]
        self.frames = sum(len(c["label"]) for c in chunks)
        val = np.isin(np.arange(len(chunks)), self.val_scenes)
        self._data = {name: self._tensors([c for c, v in zip(chunks, val) if v == held]) for name, held in
                      (("train", False), ("val", True))}
        if len(self._data["train"][1]) == 0:
            raise ValueError("no training samples: no reachable pose on the training scenes (the expert found no "
                             "grasp, or the noise puts every pose out of reach)")
        return self._data

    def _tensors(self, chunks: list[dict]) -> tuple[torch.Tensor, torch.Tensor]:
        n = self.cfg.net.points
        if not chunks:
            return torch.zeros(0, n, 5), torch.zeros(0)
        points = torch.as_tensor(np.concatenate([c["points"] for c in chunks]))
        return subsample_points(points, n), torch.as_tensor(np.concatenate([c["label"] for c in chunks])).float()

    @torch.no_grad()
    def probabilities(self, points: torch.Tensor) -> np.ndarray:
        """(n,) the predictor's probabilities on ``points`` (n, N, 5)."""
        self.net.eval()
        out = torch.cat([torch.sigmoid(self.net(b)) for b in points.split(256)]) if len(points) else torch.zeros(0)
        return out.numpy()

    def step(self) -> dict:
        """One epoch (module docstring); returns its progress row."""
        cfg, t0 = self.cfg, time.perf_counter()
        data = self.make_data(progress=False)
        points, labels = data["train"]
        seed = iteration_seed(cfg.seed, self.iteration)
        torch.manual_seed(seed)
        order = torch.randperm(len(labels), generator=torch.Generator().manual_seed(seed + 1))
        self.net.train()
        losses = []
        for batch in order.split(cfg.batch_size):
            loss = F.binary_cross_entropy_with_logits(self.net(points[batch]), labels[batch])
            self.optim.zero_grad()
            loss.backward()
            self.optim.step()
            losses.append(float(loss.detach()))
        self.iteration += 1
        row = {"iteration": self.iteration, "frames": self.frames, "loss": float(np.mean(losses))}
        for name, (x, y) in data.items():
            p = self.probabilities(x)
            y = y.numpy().astype(bool)
            row[f"{name}_bce"], row[f"{name}_auc"] = _bce(p, y), roc_auc(p, y)
            row.update({f"{name}_{k}": v for k, v in classification(p, y, cfg.threshold).items()})
        row["epoch_s"] = time.perf_counter() - t0
        return row

    def save(self) -> Path:
        path = checkpoint.save_atomic({**predictor_state(self.cfg, self.net), "optim": self.optim.state_dict(),
                                       "iteration": self.iteration, "frames": self.frames}, self.checkpoint_path)
        self.saved_iteration = self.iteration
        return path

    def train(self, progress: bool = True) -> list[dict]:
        """The data (where missing), then epochs to ``cfg.iterations``; returns this call's rows."""
        self.make_data(progress)
        return self.iterate("grasp-predictor epochs", progress,
                            lambda row: {"loss": f"{row['loss']:.3f}", "val_acc": f"{row['val_accuracy']:.2f}"})


def data_actor(cfg: GraspPredictorConfig):
    """``data.actor``'s policy (None without one); ValueError when it was trained with another
    grasp standoff than ``env.grasp_standoff`` (the labels' grasp phase)."""
    if not cfg.data.actor:
        return None
    policy = load_actor_policy(cfg.data.actor)
    own = policy.env_kwargs["grasp_standoff"]
    if own != cfg.env.grasp_standoff:
        raise ValueError(f"data.actor {cfg.data.actor} was trained with grasp_standoff {own}, the labels' grasp "
                         f"phase uses env.grasp_standoff {cfg.env.grasp_standoff}: set --env.grasp-standoff {own}")
    return policy


def label_env(cfg: GraspPredictorConfig) -> HandoverEnv:
    """The env a label's grasp phase runs in: ``cfg.env``'s scenes with the timeout ``data.max_time``."""
    return HandoverEnv(**{**cfg.env.env_kwargs(), "max_time": cfg.data.max_time})


def _label_slice(cfg: GraspPredictorConfig, folder: Path, scenes: list[int], offset: int,
                 desc: str | None) -> list[int]:
    """Label the chunks of ``scenes`` in this process with its own envs, expert and ``data.actor``
    (its episodes in a full-length env), each written into ``folder`` as soon as it is made."""
    torch.set_num_threads(cfg.torch_threads)
    d, actor = cfg.data, data_actor(cfg)
    env, expert, reach = label_env(cfg), HandoverExpert(), ArmStartSampler()
    actor_env = None if actor is None else HandoverEnv(**cfg.env.env_kwargs())
    try:
        for scene in tqdm(scenes, desc=desc, disable=desc is None):
            save_chunk(folder, label_scene(env, expert, scene, d.poses_per_scene, cfg.seed, d.pos_noise, d.rot_noise,
                                           d.noise_scales, reach, None if actor is None else actor.action, actor_env,
                                           d.actor_episodes, d.actor_every))
    finally:
        env.close()
        if actor_env is not None:
            actor_env.close()
    return scenes


def _bce(probability: np.ndarray, label: np.ndarray) -> float:
    """Mean binary cross-entropy of ``probability`` (n,) against ``label`` (n,) bool (NaN with none)."""
    if len(label) == 0:
        return math.nan
    p = np.clip(probability, 1e-7, 1 - 1e-7)
    return float(-np.mean(np.where(label, np.log(p), np.log(1 - p))))
