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

Sizes (:class:`hoi_agents.handover_sizes.NetSizes`): SPEC §3's by default; ``CPU_SIZES`` is the
smaller set ``hoi train handover`` trains with on a CPU (what is shrunk and by how much: there).
With ``hand_points`` false each network sees its clouds' object points alone (:func:`object_points_only`).

The goal pose is position [m] then a unit wxyz quaternion, in the end-effector frame of the points
(``ee_pose``'s layout; GA-DDPG's head puts the quaternion first). Proprioception (``joints``,
``gripper_width``, ``ee_pose``, concatenated to the embedding) is off by default, as in GA-DDPG,
whose policy sees only the point cloud (and the remaining step count, which this env does not give).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, Actor, ValueOperator

from hoi_agents.handover_sizes import NetSizes
from hoi_agents.pointnet import PointNet2Encoder
from hoi_gym.robot.ik import ACTION_DIM
from hoi_gym.robot.panda import ARM_JOINTS

POINTS, ACTION, Q_VALUE = "points", "action", "state_action_value"  # TD3Loss's action and value keys
PROPRIO_KEYS = ("joints", "gripper_width", "ee_pose")
PROPRIO_DIM = len(ARM_JOINTS) + 1 + 7
POINT_CHANNELS = 5  # xyz in the end-effector frame, one-hot (object, hand)
GOAL_DIM = 7
ACTOR_GOAL, CRITIC_GOAL = "goal_pose", "critic_goal_pose"


def subsample_points(points: torch.Tensor, n: int) -> torch.Tensor:
    """(..., n, C): ``n`` evenly spaced rows of ``points`` (..., N, C), N >= n. The env's rows are
    random draws, object rows first then hand (896 + 128), so the shares of each class are kept."""
    total = points.shape[-2]
    if n == total:
        return points
    return points[..., torch.arange(n) * total // n, :]


def object_points_only(points: torch.Tensor) -> torch.Tensor:
    """(..., N, C) clouds as the networks see them without the hand (``NetSizes.hand_points`` false):
    each cloud's object rows (one-hot channel 3), evenly resampled in their order to all N rows, the hand
    channel 0 (the env's own rule when no hand is seen: all points the object's); a cloud without object
    rows becomes N zero rows (no class)."""
    is_object = points[..., 3] > 0.5
    count = is_object.sum(-1, keepdim=True)                                       # (..., 1)
    order = torch.argsort((~is_object).to(torch.int8), dim=-1, stable=True)       # object rows first
    n = points.shape[-2]
    pick = torch.gather(order, -1, torch.arange(n, device=points.device) * count // n)  # (..., N)
    out = torch.gather(points, -2, pick[..., None].expand(*pick.shape, points.shape[-1])).clone()
    out[..., 4] = 0.0
    return out * (count[..., None] > 0)


def seen_points(points: torch.Tensor, hand_points: bool) -> torch.Tensor:
    """``points`` (..., N, C) as networks with ``hand_points`` see them (:func:`object_points_only` when false)."""
    return points if hand_points else object_points_only(points)


def observation_td(obs: dict, points: int) -> TensorDict:
    """An env observation as the networks' input (batch size []): ``points`` (points, 5), evenly
    subsampled from the env's 1,024 (:func:`subsample_points`), and the proprioception keys, float32."""
    out = {POINTS: subsample_points(torch.as_tensor(obs[POINTS]), points)}
    return TensorDict({**out, **{k: torch.as_tensor(obs[k]) for k in PROPRIO_KEYS}}, [])


def encoder(sizes: NetSizes, channels: int, xyz_scale: float = 1.0) -> PointNet2Encoder:
    """A PointNet++ of ``sizes`` on clouds of ``channels`` per point (xyz times ``xyz_scale`` inside)."""
    return PointNet2Encoder(channels, (sizes.sa1_centres, sizes.sa1_radius, sizes.sa1_samples, sizes.sa1_widths),
                            (sizes.sa2_centres, sizes.sa2_radius, sizes.sa2_samples, sizes.sa2_widths),
                            sizes.sa3_widths, sizes.fc_widths, xyz_scale)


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
        self.encoder, self.hand_points = encoder(sizes, point_channels), sizes.hand_points
        hidden = sizes.actor_hidden
        self.trunk = _mlp(self.encoder.feature_dim + proprio_dim, hidden, hidden, 1, activate_last=True)  # 2 layers
        self.action_head = nn.Linear(hidden, action_dim)
        self.goal_head = nn.Linear(hidden, GOAL_DIM)

    def forward(self, points: torch.Tensor, *proprio: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        hidden = self.trunk(torch.cat([self.encoder(seen_points(points, self.hand_points)), *proprio], -1))
        return torch.tanh(self.action_head(hidden)), goal_pose(self.goal_head(hidden))


class HandoverCritic(nn.Module):
    """``forward(points (..., N, C), action (..., A), *proprio)`` → Q (..., 1), goal pose (..., 7)."""

    def __init__(self, proprio_dim: int = 0, point_channels: int = POINT_CHANNELS, action_dim: int = ACTION_DIM,
                 sizes: NetSizes = NetSizes()):
        super().__init__()
        self.encoder, self.hand_points = encoder(sizes, point_channels + action_dim), sizes.hand_points
        width, hidden = self.encoder.feature_dim + proprio_dim, sizes.critic_hidden
        self.q = _mlp(width, 1, hidden, 3)
        self.goal_head = _mlp(width, GOAL_DIM, hidden, 2)

    def forward(self, points: torch.Tensor, action: torch.Tensor,
                *proprio: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        points = seen_points(points, self.hand_points)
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
