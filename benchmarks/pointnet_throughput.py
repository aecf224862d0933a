"""The handover agent's PointNet++ on a batch of ``--batch`` HOI/Handover-v0-sized clouds (1,024
points, 5 channels): farthest-point sampling (SA1's 32 of 1,024; against ``fpsample``'s vanilla FPS
per cloud when it is installed), SA1's ball query, the encoder forward and forward + backward, actor
and one critic forward + backward, and torchrl's TD3Loss (twin critics, vmapped) forward + backward.
Prints ``name: value`` lines (ms: the median over ``--repeats`` calls after a warm-up call).

    python benchmarks/pointnet_throughput.py [--batch 64] [--repeats 5] [--threads 1]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import torch
from pointcloud_speed import median_ms
from tensordict import TensorDict
from torchrl.objectives import TD3Loss

from hoi_agents.handover_models import ACTION, POINTS, Q_VALUE, make_actor, make_critics
from hoi_agents.pointnet import SA1, PointNet2Encoder, ball_query, farthest_point_sample, gather_points

try:
    import fpsample
except ImportError:
    fpsample = None


def cloud_batch(b: int, g: torch.Generator) -> torch.Tensor:
    """(b, 1024, 5): an object blob of 896 points and a hand blob of 128, one-hot classes, in the
    end-effector frame's range (about 0.1-0.3 m in front of the gripper)."""
    centres = torch.tensor([[0.0, 0.0, 0.2], [0.05, 0.05, 0.25]])
    label = torch.cat([torch.zeros(896, dtype=torch.long), torch.ones(128, dtype=torch.long)])
    xyz = centres[label] + 0.03 * torch.randn(b, 1024, 3, generator=g)
    return torch.cat([xyz, torch.eye(2)[label].expand(b, -1, -1)], -1)


def fpsample_per_cloud(xyz: np.ndarray, n: int) -> np.ndarray:
    """(B, n) indices: ``fpsample``'s FPS from index 0, one (N, 3) cloud at a time."""
    return np.stack([fpsample.fps_sampling(cloud, n, start_idx=0) for cloud in xyz])


def backward_ms(fn, repeats: int) -> float:
    """Median ms of ``fn()`` (a scalar) and its backward pass."""
    return median_ms(lambda: fn().backward(), repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", "No target network updater")
    g = torch.Generator().manual_seed(0)
    b, r = args.batch, args.repeats
    points, action = cloud_batch(b, g), torch.rand(b, 6, generator=g) * 2 - 1
    xyz = points[..., :3].contiguous()
    centres, radius, nsample, _ = SA1
    print(f"threads: {torch.get_num_threads()}")
    print(f"batch: {b}")
    print(f"fps_torch_ms: {median_ms(farthest_point_sample, r, xyz, centres):.2f}")
    if fpsample is not None:
        print(f"fps_fpsample_loop_ms: {median_ms(fpsample_per_cloud, r, xyz.numpy(), centres):.2f}")
    sa1_centres = gather_points(xyz, farthest_point_sample(xyz, centres))
    print(f"ball_query_sa1_ms: {median_ms(ball_query, r, xyz, sa1_centres, radius, nsample):.2f}")

    encoder = PointNet2Encoder(points.shape[-1])
    with torch.no_grad():
        print(f"encoder_forward_ms: {median_ms(encoder, r, points):.1f}")
    print(f"encoder_forward_backward_ms: {backward_ms(lambda: encoder(points).sum(), r):.1f}")
    actor, critics = make_actor(), make_critics()
    obs = TensorDict({POINTS: points}, [b])
    print(f"actor_forward_backward_ms: {backward_ms(lambda: actor(obs.clone())[ACTION].sum(), r):.1f}")
    sa = TensorDict({POINTS: points, ACTION: action}, [b])
    print(f"critic_forward_backward_ms: {backward_ms(lambda: critics[0](sa.clone())[Q_VALUE].sum(), r):.1f}")
    flags = {k: torch.zeros(b, 1, dtype=torch.bool) for k in ("done", "terminated")}
    data = TensorDict({POINTS: points, ACTION: action,
                       "next": {POINTS: cloud_batch(b, g), "reward": torch.zeros(b, 1), **flags}}, [b])
    loss = TD3Loss(actor, critics, num_qvalue_nets=2, action_spec=actor.spec)

    def td3() -> torch.Tensor:
        out = loss(data.clone())
        return out["loss_actor"] + out["loss_qvalue"]
    print(f"td3_loss_forward_backward_ms: {backward_ms(td3, r):.1f}")
    for name, module in (("encoder", encoder), ("actor", actor), ("critic", critics[0])):
        print(f"{name}_params: {sum(p.numel() for p in module.parameters())}")


if __name__ == "__main__":
    main()
