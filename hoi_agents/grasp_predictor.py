"""The handover agent's grasp predictor (SPEC §3 "Grasp predictor"): a binary classifier of whether the
open-loop grasp phase (:func:`hoi_gym.envs.handover.grasp_and_retreat`) run from the current
end-effector pose succeeds; the grasp starts when its probability exceeds the threshold (SPEC 0.9).

Model: its own PointNet++ (:func:`hoi_agents.handover_models.encoder`, the run's ``net`` sizes) on the
observation's ``points`` (evenly subsampled, :func:`hoi_agents.handover_models.subsample_points`),
then an MLP 2 × ``hidden`` (ReLU) → one logit; the encoder sees xyz in decimetres (``xyz_scale``
10, the radii scaled with them: in metres, under the per-point LayerNorm, the centimetre offsets
that decide a grasp hardly registered and the net did not even fit its training set). Its own
encoder, not the actor's: it is trained offline on its own data (:mod:`hoi_agents.grasp_data`),
once, and serves any actor (stage 1, stage 2, the baselines) without being retrained when the
actor's encoder changes; the cost is a second encoder forward per step.

:class:`GraspPredictor` is the callable a policy or the env uses: ``predictor(obs) -> probability``
(``HandoverEnv(auto_grasp=True, grasp_predictor=predictor)``) and ``predictor.fires(obs)``;
:func:`load_grasp_predictor` reads it from a ``hoi train handover --algo grasp-predictor`` run.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn
from torchrl.modules import MLP

from hoi_agents import checkpoint
from hoi_agents.config import from_dict, to_dict
from hoi_agents.handover_config import GraspPredictorConfig
from hoi_agents.handover_models import POINT_CHANNELS, POINTS, encoder, observation_td, seen_points
from hoi_agents.handover_sizes import NetSizes
from hoi_agents.run_folder import CHECKPOINT
from hoi_gym import checks
from hoi_gym.tasks.handover import grasp_fires

PREDICTOR = "predictor"  # its weights' entry in a checkpoint


class GraspPredictorNet(nn.Module):
    """``forward(points (..., N, C))`` → grasp-success logit (...,) (module docstring)."""

    def __init__(self, sizes: NetSizes, hidden: int, xyz_scale: float = 10.0, point_channels: int = POINT_CHANNELS):
        super().__init__()
        self.encoder, self.hand_points = encoder(sizes, point_channels, xyz_scale), sizes.hand_points
        self.head = MLP(in_features=self.encoder.feature_dim, out_features=1, num_cells=[hidden, hidden],
                        activation_class=nn.ReLU)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(seen_points(points, self.hand_points)))[..., 0]


class GraspPredictor:
    """``net`` on clouds of ``points`` points as a grasp decision: ``__call__(obs)`` the probability
    that the grasp phase succeeds from here, ``fires(obs)`` whether it exceeds ``threshold``."""

    def __init__(self, net: GraspPredictorNet, points: int, threshold: float = 0.9):
        if not isinstance(net, GraspPredictorNet):
            raise TypeError(f"net must be a GraspPredictorNet, got {type(net).__name__}")
        self.net, self.points = net.eval(), checks.check_int("points", points, 1)
        self.threshold = checks.check_in_range("threshold", threshold, 0.0, 1.0)

    @torch.no_grad()
    def __call__(self, obs: dict) -> float:
        if not isinstance(obs, dict) or POINTS not in obs:
            raise ValueError(f"obs must be a HOI/Handover-v0 observation (a dict with {POINTS!r}), got "
                             f"{type(obs).__name__}")
        return float(torch.sigmoid(self.net(observation_td(obs, self.points)[POINTS])))

    def fires(self, obs: dict) -> bool:
        return grasp_fires(self(obs), self.threshold)


def predictor_state(cfg: GraspPredictorConfig, net: GraspPredictorNet) -> dict:
    """What a checkpoint holds of the predictor (with the trainer's own entries beside it)."""
    return {"config": to_dict(cfg), PREDICTOR: net.state_dict()}


def load_grasp_predictor(path: str | Path) -> GraspPredictor:
    """The predictor of a ``hoi train handover --algo grasp-predictor`` run (its folder or its
    checkpoint file), with the run's threshold (FileNotFoundError / ValueError: none there, or not a
    grasp-predictor checkpoint)."""
    return predictor_from_state(read_predictor_state(path))


def read_predictor_state(path: str | Path) -> dict:
    """The :func:`predictor_state` entries of a grasp-predictor run's checkpoint (its folder or the file;
    FileNotFoundError / ValueError as :func:`load_grasp_predictor`)."""
    path = Path(path)
    state = checkpoint.load(path / CHECKPOINT if path.is_dir() else path)
    if PREDICTOR not in state:
        raise ValueError(f"{path} is not a grasp-predictor checkpoint (hoi train handover --algo grasp-predictor)")
    return {"config": state["config"], PREDICTOR: state[PREDICTOR]}


def predictor_from_state(state: dict) -> GraspPredictor:
    """The predictor of :func:`predictor_state`'s dict (a checkpoint's, or the one a policy file holds)."""
    cfg = from_dict(GraspPredictorConfig, state["config"])
    net = GraspPredictorNet(cfg.net, cfg.hidden, cfg.xyz_scale)
    net.load_state_dict(state[PREDICTOR])
    return GraspPredictor(net, cfg.net.points, cfg.threshold)
