"""The handover agent's PointNet++ (hoi_agents.pointnet) and its actor / twin critics
(hoi_agents.handover_models): the sampling ops against plain-loop references, the encoder's shapes,
permutation invariance and size, and the modules inside torchrl's TD3Loss."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import TD3Loss

from hoi_agents.handover_models import (ACTION, ACTOR_GOAL, CRITIC_GOAL, POINTS, PROPRIO_KEYS, Q_VALUE,
                                        HandoverActor, HandoverCritic, make_actor, make_critics)
from hoi_agents.pointnet import PointNet2Encoder, ball_query, farthest_point_sample


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def fps_reference(xyz: np.ndarray, n: int) -> list[int]:
    """Farthest-point sampling of one cloud (N, 3) float32, point by point, from index 0."""
    dist = [np.float32(np.inf)] * len(xyz)
    taken = [0]
    for _ in range(n - 1):
        centre = xyz[taken[-1]]
        for j, point in enumerate(xyz):
            dist[j] = min(dist[j], np.sum((point - centre) ** 2))
        taken.append(max(range(len(xyz)), key=dist.__getitem__))  # max keeps the first of equals
    return taken


def ball_reference(xyz: np.ndarray, centre: np.ndarray, radius: float, nsample: int) -> list[int]:
    """PointNet++'s ball query of one centre: the first ``nsample`` points within, padded with the first."""
    found = [j for j, point in enumerate(xyz) if np.sum((point - centre) ** 2) < np.float32(radius) ** 2][:nsample]
    return found + [found[0] if found else 0] * (nsample - len(found))


def clouds(b: int, n: int, seed: int, size: float = 0.2) -> torch.Tensor:
    """(b, n, 3) float32 points uniform in a cube of ``size`` [m], the last tenth of each cloud a
    copy of its first rows (ties for FPS, like the env's repeated resampled points)."""
    xyz = torch.rand(b, n, 3, generator=torch.Generator().manual_seed(seed)) * size - size / 2
    k = n // 10
    xyz[:, n - k:] = xyz[:, :k]
    return xyz


def observations(b: int, seed: int) -> dict[str, torch.Tensor]:
    """HOI/Handover-v0 observations as TorchRL's GymEnv gives them (the Dict's keys at the root)."""
    g = torch.Generator().manual_seed(seed)
    onehot = torch.eye(2)[torch.randint(2, (b, 1024), generator=g)]
    proprio = {key: torch.randn(b, dim, generator=g) for key, dim in zip(PROPRIO_KEYS, (7, 1, 7))}
    return {POINTS: torch.cat([clouds(b, 1024, seed), onehot], -1), **proprio}


@pytest.mark.parametrize("n_points, n", [(200, 16), (1024, 32), (32, 32)])
def test_fps_matches_the_point_by_point_reference(n_points, n):
    xyz = clouds(2, n_points, seed=n_points)
    got = farthest_point_sample(xyz, n)
    assert got.shape == (2, n) and got.dtype == torch.long
    assert [fps_reference(cloud, n) for cloud in xyz.numpy()] == got.tolist()


def test_ball_query_matches_the_point_by_point_reference():
    xyz = clouds(2, 300, seed=1, size=0.1)
    # centres on the cloud (some balls hold more than nsample points), between points and far away (none)
    centres = torch.cat([xyz[:, :6], xyz[:, 6:10] + 0.004, torch.full((2, 2, 3), 1.0)], 1)
    for radius, nsample in [(0.02, 16), (0.03, 400)]:  # 400 > N: padded past the cloud's size
        got = ball_query(xyz, centres, radius, nsample)
        assert got.shape == (2, 12, nsample)
        want = [[ball_reference(cloud, c, radius, nsample) for c in cs]
                for cloud, cs in zip(xyz.numpy(), centres.numpy())]
        assert got.tolist() == want
    counts = [len(set(row)) for row in ball_query(xyz, centres, 0.02, 16)[0].tolist()]
    assert max(counts) == 16 and counts[-1] == 1  # full balls and an empty one (index 0)


def test_encoder_shapes_and_permutation_invariance():
    """Exact invariance: index 0 (FPS's start) stays, the other points are shuffled; with no ties
    among distances FPS then takes the same points, and no SA1 ball holds more than its 64 samples,
    so every ball holds the same points."""
    torch.manual_seed(0)
    encoder = PointNet2Encoder(5).eval()
    x = observations(3, seed=2)[POINTS]
    x[:, -102:] += 1e-3  # no duplicates this time
    perm = torch.cat([torch.zeros(1, dtype=torch.long), 1 + torch.randperm(1023)])
    with torch.no_grad():
        out, shuffled = encoder(x), encoder(x[:, perm])
        assert out.shape == (3, 512)
        torch.testing.assert_close(shuffled, out, rtol=1e-5, atol=1e-6)
        assert (out[0] - out[1]).abs().max() > 1e-3  # another cloud, another feature
        assert encoder(x[0]).shape == (512,) and encoder(x[:2].expand(4, 2, 1024, 5)).shape == (4, 2, 512)


def test_xyz_scale_is_the_same_encoder_on_a_scaled_cloud():
    """xyz_scale s on a cloud: the scale-1 encoder with radii × s on the cloud's xyz × s (same weights)."""
    torch.manual_seed(0)
    small = dict(sa1=(8, 0.02, 8, (16,)), sa2=(4, 0.04, 8, (16,)), sa3_widths=(16,), fc_widths=(16,))
    scaled = PointNet2Encoder(5, **small, xyz_scale=10.0).eval()
    plain = PointNet2Encoder(5, **{**small, "sa1": (8, 0.2, 8, (16,)), "sa2": (4, 0.4, 8, (16,))}).eval()
    plain.load_state_dict(scaled.state_dict())
    x = observations(2, seed=3)[POINTS]
    with torch.no_grad():
        torch.testing.assert_close(scaled(x), plain(torch.cat([x[..., :3] * 10, x[..., 3:]], -1)))
    with pytest.raises(ValueError, match="xyz_scale must be > 0"):
        PointNet2Encoder(5, xyz_scale=0)


def layers_params(*widths: int) -> int:
    """Parameters of Linear + LayerNorm between consecutive widths."""
    return sum(a * b + b + 2 * b for a, b in itertools.pairwise(widths))


def linear_params(*widths: int) -> int:
    return sum(a * b + b for a, b in itertools.pairwise(widths))


def encoder_params(channels: int) -> int:
    """SPEC §3's sizes; each SA layer's MLP also takes the 3 xyz (relative to the centre; SA3's from
    the origin) before its features."""
    return (layers_params(3 + channels, 64, 64, 128) + layers_params(3 + 128, 128, 256)
            + layers_params(3 + 256, 256, 512) + layers_params(512, 1024, 512))


def n_params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


@pytest.mark.parametrize("proprio", [0, 15])
def test_parameter_counts_follow_spec(proprio):
    assert n_params(PointNet2Encoder(5)) == encoder_params(5)
    actor = encoder_params(5) + linear_params(512 + proprio, 256, 256) + linear_params(256, 6) + linear_params(256, 7)
    critic = (encoder_params(5 + 6) + linear_params(512 + proprio, 256, 256, 256, 1)
              + linear_params(512 + proprio, 256, 256, 7))
    assert n_params(HandoverActor(proprio)) == actor
    assert n_params(HandoverCritic(proprio)) == critic


def test_actor_module_reads_the_env_keys():
    obs = TensorDict(observations(2, seed=3), [2])
    out = make_actor()(obs.clone())
    assert out[ACTION].shape == (2, 6) and out[ACTION].abs().max() < 1
    torch.testing.assert_close(out[ACTOR_GOAL][:, 3:].norm(dim=-1), torch.ones(2))
    actor = make_actor(proprio=True)
    assert actor.in_keys == [POINTS, *PROPRIO_KEYS]
    moved = obs.clone()
    moved["joints"] += 1.0
    assert not torch.equal(actor(obs.clone())[ACTION], actor(moved)[ACTION])


def test_critic_depends_on_the_action():
    torch.manual_seed(0)
    critic = make_critics(n=1)[0]
    td = TensorDict(observations(2, seed=4), [2])
    td[ACTION] = torch.zeros(2, 6, requires_grad=True)
    out = critic(td.clone())
    assert out[Q_VALUE].shape == (2, 1) and out[CRITIC_GOAL].shape == (2, 7)
    (grad,) = torch.autograd.grad(out[Q_VALUE].sum(), td[ACTION])
    assert (grad.abs().sum(-1) > 0).all()
    td[ACTION] = torch.full((2, 6), 0.5)
    assert (critic(td.clone())[Q_VALUE] - out[Q_VALUE]).abs().min() > 0


@pytest.mark.filterwarnings("ignore:No target network updater")
def test_td3_loss_with_the_twin_critics():
    torch.manual_seed(0)
    b = 4
    actor, critics = make_actor(), make_critics()
    flags = {key: torch.zeros(b, 1, dtype=torch.bool) for key in ("done", "terminated")}
    data = TensorDict({**observations(b, seed=5), ACTION: torch.rand(b, 6) * 2 - 1,
                       "next": {**observations(b, seed=6), "reward": torch.ones(b, 1), **flags}}, [b])
    loss = TD3Loss(actor, critics, num_qvalue_nets=2, action_spec=actor.spec)
    out = loss(data)
    assert out["pred_value"].shape == (2, b)  # the twins' Q
    assert torch.isfinite(out["loss_actor"]) and torch.isfinite(out["loss_qvalue"])
    (out["loss_actor"] + out["loss_qvalue"]).backward()
    params = [(f"{net}.{k}", p) for net in ("actor", "qvalue")
              for k, p in getattr(loss, f"{net}_network_params").flatten_keys().items()]
    no_grad = {k for k, p in params if p.grad is None or not p.grad.abs().sum() > 0}
    assert len(params) == len(list(actor.parameters())) + len(list(critics[0].parameters()))
    assert no_grad == {k for k, _ in params if "goal_head" in k}  # the aux heads learn from the aux losses only
    twins = loss.qvalue_network_params["module", "encoder", "sa1", "mlp", "0", "weight"]
    assert twins.shape[0] == 2 and not torch.equal(twins[0], twins[1])  # stacked, each its own init
