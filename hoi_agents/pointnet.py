"""PointNet++ encoder of the handover agent (SPEC §3 "Agent"), batched in pure torch.

Farthest-point sampling and ball query are written here: torch-cluster / torch-geometric have no
CPU wheel for the pinned torch on PyPI, and ``fpsample`` takes one numpy cloud per call: within 10%
of the batched loop below over 64 clouds (``benchmarks/pointnet_throughput.py``; FPS is about 1% of
the encoder's time), but unusable inside the ``torch.func.vmap`` with which TorchRL's TD3Loss runs
the twin critics. Both follow PointNet++'s ``pointnet2_ops`` (GA-DDPG's CUDA ops): FPS starts at
index 0 and takes the first farthest point on ties; ball query keeps the first ``nsample`` points
strictly within the radius in index order, padded with the first one found.

The encoder takes (B, N, C) clouds, xyz first then feature channels; every set-abstraction layer
concatenates its inputs' features to their xyz relative to the centre (``use_xyz``), so an MLP's first
layer takes 3 more inputs than the feature width SPEC lists.
"""

from __future__ import annotations

import itertools

import torch
from torch import nn

from hoi_agents.handover_sizes import FC_WIDTHS, SA1, SA2, SA3_WIDTHS



def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Rows of ``x`` (B, N, C) at ``idx`` (B, ...) of ints in [0, N): (B, ..., C)."""
    flat = idx.reshape(idx.shape[0], -1, 1).expand(-1, -1, x.shape[-1])
    return x.gather(1, flat).reshape(*idx.shape, x.shape[-1])


def square_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B, M, N) squared distances between ``a`` (B, M, 3) and ``b`` (B, N, 3), summed over x, y, z
    in turn (faster than reducing a (B, M, N, 3) difference)."""
    d = (a[..., 0, None] - b[:, None, :, 0]) ** 2
    for k in (1, 2):
        d += (a[..., k, None] - b[:, None, :, k]) ** 2
    return d


@torch.no_grad()
def farthest_point_sample(xyz: torch.Tensor, n: int) -> torch.Tensor:
    """(B, n) indices into ``xyz`` (B, N, 3) of farthest-point sampling from index 0: each next
    point is the one farthest (squared Euclidean) from those taken, the first of equals on ties."""
    b, n_points, _ = xyz.shape
    channels = xyz.transpose(1, 2).contiguous()  # (B, 3, N): faster to reduce than (B, N, 3)
    dist = torch.full((b, n_points), float("inf"), dtype=xyz.dtype, device=xyz.device)
    last = torch.zeros(b, dtype=torch.long, device=xyz.device)
    taken = [last]
    for _ in range(n - 1):
        centre = channels.gather(2, last[:, None, None].expand(b, 3, 1))
        dist = torch.minimum(dist, ((channels - centre) ** 2).sum(1))
        last = dist.argmax(-1)  # the first maximum
        taken.append(last)
    return torch.stack(taken, 1)


@torch.no_grad()
def ball_query(xyz: torch.Tensor, centres: torch.Tensor, radius: float, nsample: int) -> torch.Tensor:
    """(B, S, nsample) indices into ``xyz`` (B, N, 3): per centre of ``centres`` (B, S, 3), the first
    ``nsample`` points (index order) with squared distance < radius², the rest of the row filled with
    the first of them (index 0 where none is within)."""
    n = xyz.shape[1]
    order = torch.where(square_distance(centres, xyz) < radius**2, torch.arange(n, device=xyz.device), n)
    idx = order.topk(min(nsample, n), dim=-1, largest=False, sorted=True).values  # the first within
    first = idx[..., :1].masked_fill(idx[..., :1] == n, 0)
    idx = torch.where(idx == n, first, idx)
    return torch.cat([idx, first.expand(*idx.shape[:-1], nsample - idx.shape[-1])], -1)


def shared_mlp(widths: tuple[int, ...]) -> nn.Sequential:
    """Per-point MLP over the last dim: Linear → LayerNorm → ReLU for each pair of ``widths``."""
    # LayerNorm where pointnet2_ops / GA-DDPG use BatchNorm: batch statistics break under TorchRL's
    # vmapped twin critics and on the single observations a collector feeds the actor
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(widths):
        layers += [nn.Linear(a, b), nn.LayerNorm(b), nn.ReLU()]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """PointNet++ set abstraction: ``centres`` FPS centres, a ball of ``radius`` with ``nsample``
    points around each, ``shared_mlp`` over [xyz − centre, features], max over each ball.
    ``forward(xyz (B, N, 3), features (B, N, C))`` → centres' xyz (B, S, 3) and features (B, S, C')."""

    def __init__(self, centres: int, radius: float, nsample: int, widths: tuple[int, ...]):
        super().__init__()
        self.centres, self.radius, self.nsample = centres, radius, nsample
        self.mlp = shared_mlp(widths)

    def forward(self, xyz: torch.Tensor, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        centres = gather_points(xyz, farthest_point_sample(xyz, self.centres))
        # a ball holds at most N distinct points and the padding repeats one: the max over a ball
        # is the same with nsample capped at N (SA2 takes 128 samples among 32 points)
        group = ball_query(xyz, centres, self.radius, min(self.nsample, xyz.shape[1]))
        grouped = torch.cat([gather_points(xyz, group) - centres[:, :, None], gather_points(features, group)], -1)
        return centres, self.mlp(grouped).amax(-2)


class PointNet2Encoder(nn.Module):
    """PointNet++: SA1 → SA2 → global SA3 → FC (LayerNorm, ReLU); by default SPEC §3's sizes (FC
    512 → 1024 → 512). ``sa1`` / ``sa2``: (centres, radius [m], samples, MLP widths after the input).

    ``forward(cloud (..., N, C))`` → (..., ``feature_dim`` = the last FC width): xyz are the first 3
    of the ``channels`` C (the handover's: end-effector frame [m]), all C are SA1's point features
    (GA-DDPG's input). ``xyz_scale``: xyz are multiplied by it first, and the radii with them (the
    same balls; 10: decimetres, where the per-point LayerNorm keeps centimetre offsets visible)."""

    def __init__(self, channels: int, sa1: tuple = SA1, sa2: tuple = SA2, sa3_widths: tuple[int, ...] = SA3_WIDTHS,
                 fc_widths: tuple[int, ...] = FC_WIDTHS, xyz_scale: float = 1.0):
        super().__init__()
        (c1, r1, k1, w1), (c2, r2, k2, w2) = sa1, sa2
        if not xyz_scale > 0:
            raise ValueError(f"xyz_scale must be > 0, got {xyz_scale!r}")
        self.xyz_scale = float(xyz_scale)
        self.sa1 = SetAbstraction(c1, r1 * xyz_scale, k1, (3 + channels, *w1))
        self.sa2 = SetAbstraction(c2, r2 * xyz_scale, k2, (3 + w1[-1], *w2))
        self.sa3 = shared_mlp((3 + w2[-1], *sa3_widths))
        self.fc = shared_mlp((sa3_widths[-1], *fc_widths))
        self.feature_dim = fc_widths[-1]

    def forward(self, cloud: torch.Tensor) -> torch.Tensor:
        lead, (n, c) = cloud.shape[:-2], cloud.shape[-2:]
        x = cloud.reshape(-1, n, c)
        if self.xyz_scale != 1.0:
            x = torch.cat([x[..., :3] * self.xyz_scale, x[..., 3:]], -1)
        xyz, features = self.sa1(x[..., :3], x)
        xyz, features = self.sa2(xyz, features)
        pooled = self.sa3(torch.cat([xyz, features], -1)).amax(-2)  # SA3 groups all, xyz from the origin
        return self.fc(pooled).reshape(*lead, self.feature_dim)
