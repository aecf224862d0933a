"""Actor and twin critics of the handover agent (SPEC §3 "Agent": TD3 + BC from point clouds), as
TorchRL modules on ``HOI/Handover-v0``'s observation keys (TorchRL's ``GymEnv`` puts the Dict
observation's entries at the root: ``points`` (..., 1024, 5), ``joints`` (..., 7), ``gripper_width``
(..., 1), ``ee_pose`` (..., 7)).

- Actor: its own :class:`~hoi_agents.pointnet.PointNet2Encoder` → MLP 2×256 ReLU → action (6,)
  through tanh, plus a linear 7-D head on the last hidden layer predicting the grasp goal pose.
- Critic: its own encoder on the points with the action broadcast to every point as 6 more
  channels (GA-DDPG's ``sa_channel_concat``: the action enters only there) → MLP 3×256 → Q, plus
  GA-DDPG's separate aux branch on the embedding (MLP 2×256 → 7-D goal pose). Twin critics are two
  such modules, handed to ``torchrl.objectives.TD3Loss`` as a list (it stacks their parameters;
  one module would be copied with re-sampled weights).

Sizes (:class:`NetSizes`): SPEC §3's by default; ``CPU_SIZES`` is the smaller set ``hoi train
handover`` trains with on a CPU (its docstring says what is shrunk and by how much).

The goal pose is position [m] then a unit wxyz quaternion, in the end-effector frame of the points
(``ee_pose``'s layout; GA-DDPG's head puts the quaternion first). Proprioception (``joints``,
``gripper_width``, ``ee_pose``, concatenated to the embedding) is off by default, as in GA-DDPG,
whose policy sees only the point cloud (and the remaining step count, which this env does not give).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch
import torch.nn.functional as F
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, Actor, ValueOperator

from hoi_agents.pointnet import FC_WIDTHS, SA1, SA2, SA3_WIDTHS, PointNet2Encoder
from hoi_gym.robot.ik import ACTION_DIM
from hoi_gym.robot.panda import ARM_JOINTS
from hoi_gym.tasks.handover import N_POINTS

POINTS, ACTION, Q_VALUE = "points", "action", "state_action_value"  # TD3Loss's action and value keys
PROPRIO_KEYS = ("joints", "gripper_width", "ee_pose")
PROPRIO_DIM = len(ARM_JOINTS) + 1 + 7
POINT_CHANNELS = 5  # xyz in the end-effector frame, one-hot (object, hand)
GOAL_DIM = 7
ACTOR_GOAL, CRITIC_GOAL = "goal_pose", "critic_goal_pose"


@dataclass(frozen=True)
class NetSizes:
    """The sizes of the handover agent's networks; the defaults are SPEC §3's (the thesis's)."""

    points: int = N_POINTS                 # points per cloud the networks see: the env's 1,024, evenly
                                           # subsampled (object / hand shares kept; subsample_points)
    sa1_centres: int = SA1[0]              # SA1 farthest-point centres
    sa1_radius: float = SA1[1]             # SA1 ball radius [m]
    sa1_samples: int = SA1[2]              # SA1 points per ball
    sa1_widths: tuple[int, ...] = SA1[3]   # SA1 MLP widths after its input
    sa2_centres: int = SA2[0]
    sa2_radius: float = SA2[1]
    sa2_samples: int = SA2[2]
    sa2_widths: tuple[int, ...] = SA2[3]
    sa3_widths: tuple[int, ...] = SA3_WIDTHS  # global SA3 MLP widths after its input
    fc_widths: tuple[int, ...] = FC_WIDTHS    # the encoder's FC head; the last is the embedding size
    actor_hidden: int = 256                # the actor's 2 hidden layers
    critic_hidden: int = 256               # each critic's 3 hidden layers (its aux branch: 2)

    def encoder(self, channels: int) -> PointNet2Encoder:
        """A PointNet++ of these sizes on clouds of ``channels`` per point."""
        return PointNet2Encoder(channels, (self.sa1_centres, self.sa1_radius, self.sa1_samples, self.sa1_widths),
                                (self.sa2_centres, self.sa2_radius, self.sa2_samples, self.sa2_widths),
                                self.sa3_widths, self.fc_widths)

    def validate(self, spell: Callable[[str], str] = str) -> None:
        """ValueError naming the first size outside its domain as ``spell(name)``."""
        if not (isinstance(self.points, int) and 1 <= self.points <= N_POINTS):
            raise ValueError(f"{spell('points')} must be in [1, {N_POINTS}], got {self.points!r}")
        for name in ("sa1_centres", "sa1_samples", "sa2_centres", "sa2_samples", "actor_hidden", "critic_hidden"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0):
                raise ValueError(f"{spell(name)} must be a positive integer, got {getattr(self, name)!r}")
        for name in ("sa1_radius", "sa2_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{spell(name)} must be > 0, got {getattr(self, name)!r}")
        for name in ("sa1_widths", "sa2_widths", "sa3_widths", "fc_widths"):
            widths = getattr(self, name)
            if not widths or not all(isinstance(w, int) and w > 0 for w in widths):
                raise ValueError(f"{spell(name)} needs one or more positive widths, got {widths!r}")


# What `hoi train handover` trains with on this CPU (SPEC's sizes: NetSizes()); forward + backward
# of the stage-1 update at batch 32: CHANGELOG, benchmarks/handover_training.py
# of it: points 1024 -> 256, SA1 32 -> 16 centres, 64 -> 16 samples, MLP [64, 64, 128] -> [32, 64], SA2 32 -> 8
# centres, 128 -> 16 samples, [128, 256] -> [64, 128], SA3 [256, 512] -> [128, 256], FC [1024, 512] -> [256, 128],
# hidden layers 256 -> 128 (the radii are SPEC's): 1.5M -> 0.2M parameters per network
CPU_SIZES = NetSizes(points=256, sa1_centres=16, sa1_samples=16, sa1_widths=(32, 64), sa2_centres=8,
                     sa2_samples=16, sa2_widths=(64, 128), sa3_widths=(128, 256), fc_widths=(256, 128),
                     actor_hidden=128, critic_hidden=128)


def subsample_points(points: torch.Tensor, n: int) -> torch.Tensor:
    """(..., n, C): ``n`` evenly spaced rows of ``points`` (..., N, C), N >= n. The env's rows are
    random draws, object rows first then hand (896 + 128), so the shares of each class are kept."""
    total = points.shape[-2]
    if n == total:
        return points
    return points[..., torch.arange(n) * total // n, :]


def goal_pose(raw: torch.Tensor) -> torch.Tensor:
    """(..., 7) head output → position (3) and unit wxyz quaternion (4)."""
    return torch.cat([raw[..., :3], F.normalize(raw[..., 3:], dim=-1)], -1)


def _mlp(in_dim: int, out_dim: int, hidden: int, layers: int, activate_last: bool = False) -> MLP:
    return MLP(in_features=in_dim, out_features=out_dim, num_cells=[hidden] * layers,
               activation_class=nn.ReLU, activate_last_layer=activate_last)


class HandoverActor(nn.Module):
    """``forward(points (..., N, C), *proprio)`` → action (..., 6) in [-1, 1], goal pose (..., 7)."""

    def __init__(self, proprio_dim: int = 0, point_channels: int = POINT_CHANNELS, action_dim: int = ACTION_DIM,
                 sizes: NetSizes = NetSizes()):
        super().__init__()
        self.encoder = sizes.encoder(point_channels)
        hidden = sizes.actor_hidden
        self.trunk = _mlp(self.encoder.feature_dim + proprio_dim, hidden, hidden, 1, activate_last=True)  # 2 layers
        self.action_head = nn.Linear(hidden, action_dim)
        self.goal_head = nn.Linear(hidden, GOAL_DIM)

    def forward(self, points: torch.Tensor, *proprio: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        hidden = self.trunk(torch.cat([self.encoder(points), *proprio], -1))
        return torch.tanh(self.action_head(hidden)), goal_pose(self.goal_head(hidden))


class HandoverCritic(nn.Module):
    """``forward(points (..., N, C), action (..., A), *proprio)`` → Q (..., 1), goal pose (..., 7)."""

    def __init__(self, proprio_dim: int = 0, point_channels: int = POINT_CHANNELS, action_dim: int = ACTION_DIM,
                 sizes: NetSizes = NetSizes()):
        super().__init__()
        self.encoder = sizes.encoder(point_channels + action_dim)
        width, hidden = self.encoder.feature_dim + proprio_dim, sizes.critic_hidden
        self.q = _mlp(width, 1, hidden, 3)
        self.goal_head = _mlp(width, GOAL_DIM, hidden, 2)

    def forward(self, points: torch.Tensor, action: torch.Tensor,
                *proprio: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        per_point = action[..., None, :].expand(*points.shape[:-1], action.shape[-1])
        embedding = torch.cat([self.encoder(torch.cat([points, per_point], -1)), *proprio], -1)
        return self.q(embedding), goal_pose(self.goal_head(embedding))


def _proprio(proprio: bool) -> tuple[list[str], int]:
    return (list(PROPRIO_KEYS), PROPRIO_DIM) if proprio else ([], 0)


def make_actor(proprio: bool = False, sizes: NetSizes = NetSizes()) -> Actor:
    """The actor as a TorchRL ``Actor``: reads ``points`` (and ``PROPRIO_KEYS`` with ``proprio``),
    writes ``action`` and ``goal_pose``; its spec is the env's action box [-1, 1]^6."""
    keys, dim = _proprio(proprio)
    return Actor(HandoverActor(dim, sizes=sizes), in_keys=[POINTS, *keys], out_keys=[ACTION, ACTOR_GOAL],
                 spec=Bounded(-1.0, 1.0, (ACTION_DIM,)))


def make_critics(proprio: bool = False, n: int = 2, sizes: NetSizes = NetSizes()) -> list[ValueOperator]:
    """``n`` independently initialized critics (TD3's twins: ``TD3Loss(actor, critics,
    num_qvalue_nets=n, ...)``), each reading ``points``, ``action`` (and ``PROPRIO_KEYS``) and
    writing ``state_action_value`` and ``critic_goal_pose``."""
    keys, dim = _proprio(proprio)
    return [ValueOperator(HandoverCritic(dim, sizes=sizes), in_keys=[POINTS, ACTION, *keys],
                          out_keys=[Q_VALUE, CRITIC_GOAL]) for _ in range(n)]
