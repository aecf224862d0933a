"""The handover agent without the hand (the thesis' "w/o hand point cloud" ablation and the GA-DDPG-like
baseline): networks without the hand's points (``NetSizes.hand_points`` false; the object-only view
against a brute-force loop, actor, critics and grasp predictor that no longer depend on the hand's
rows), and the hand-unaware expert as teacher (``Stage1Params.expert_hand_aware`` false) wherever a
run's expert is made."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from test_agents_td3bc import TINY_NET

from hoi_agents import checkpoint
from hoi_agents.config import from_dict, to_dict
from hoi_agents.grasp_predictor import GraspPredictorNet
from hoi_agents.handover_config import BCConfig, HandoverTask, Stage1Params, TD3BCConfig
from hoi_agents.handover_models import (
    HandoverActor,
    HandoverCritic,
    make_actor,
    object_points_only,
)
from hoi_agents.handover_policy import WARM_START, load_actor_policy, variant_label
from hoi_agents.td3bc import TD3BCTrainer, init_checkpoint

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py



def cloud(rng: np.random.Generator, n: int, n_object: int, n_hand: int) -> np.ndarray:
    """(n, 5) like the env's: object rows, then hand rows, then zero rows."""
    out = np.zeros((n, 5), np.float32)
    out[:n_object + n_hand, :3] = rng.normal(size=(n_object + n_hand, 3))
    out[:n_object, 3] = 1.0
    out[n_object:n_object + n_hand, 4] = 1.0
    return out


def brute_force(points: np.ndarray) -> np.ndarray:
    """One cloud's object rows, row i of n taken from object row i * k // n, the hand channel 0."""
    rows = points[points[:, 3] > 0.5]
    n, out = len(points), np.zeros_like(points)
    for i in range(n if len(rows) else 0):
        out[i] = rows[i * len(rows) // n]
        out[i, 4] = 0.0
    return out


def test_object_points_only_matches_a_brute_force_loop():
    rng = np.random.default_rng(0)
    clouds = [cloud(rng, 64, 56, 8), cloud(rng, 64, 64, 0), cloud(rng, 64, 0, 64), cloud(rng, 64, 0, 0),
              cloud(rng, 64, 3, 61), cloud(rng, 64, 1, 0)]
    shuffled = clouds[0][rng.permutation(64)]  # object rows need not come first
    batch = np.stack([*clouds, shuffled])
    got = object_points_only(torch.as_tensor(batch)).numpy()
    assert got.shape == batch.shape
    for points, seen in zip(batch, got):
        np.testing.assert_array_equal(seen, brute_force(points))
    assert (got[..., 4] == 0).all() and (got[2] == 0).all() and (got[3] == 0).all()
    # (2, 3, n, 5) batches: the same cloud by cloud
    np.testing.assert_array_equal(object_points_only(torch.as_tensor(batch[:6].reshape(2, 3, 64, 5))).numpy(),
                                  got[:6].reshape(2, 3, 64, 5))


@pytest.mark.parametrize("make", [lambda s: HandoverActor(sizes=s), lambda s: HandoverCritic(sizes=s),
                                  lambda s: GraspPredictorNet(s, 16)], ids=["actor", "critic", "grasp predictor"])
def test_networks_without_hand_points_ignore_the_hand(make):
    rng = np.random.default_rng(1)
    points = torch.as_tensor(np.stack([cloud(rng, 64, 56, 8) for _ in range(3)]))
    other_hand = points.clone()
    other_hand[:, 56:, :3] = torch.as_tensor(rng.normal(size=(3, 8, 3)), dtype=torch.float32)
    action = torch.as_tensor(rng.uniform(-1, 1, (3, 6)), dtype=torch.float32)

    def outputs(net, pts):
        out = net(pts, action) if isinstance(net, HandoverCritic) else net(pts)
        return torch.cat([o.flatten() for o in (out if isinstance(out, tuple) else (out,))])

    torch.manual_seed(0)
    without = make(dataclasses.replace(TINY_NET, hand_points=False))
    torch.manual_seed(0)
    with_hand = make(TINY_NET)
    with torch.no_grad():
        assert torch.equal(outputs(without, points), outputs(without, other_hand))
        assert not torch.allclose(outputs(with_hand, points), outputs(with_hand, other_hand))
        # the same weights see the object alone: the with-hand net on the object-only view
        assert torch.allclose(outputs(without, points), outputs(with_hand, object_points_only(points)))


def test_hand_points_must_be_a_bool():
    with pytest.raises(ValueError, match="net.hand_points must be true or false"):
        dataclasses.replace(TINY_NET, hand_points=1).validate(lambda name: f"net.{name}")


def test_the_ga_ddpg_like_teacher_is_the_hand_unaware_expert_in_training_loading_and_init(tmp_path):
    unaware = Stage1Params(expert_hand_aware=False)
    blind = dataclasses.replace(TINY_NET, hand_points=False)
    bc = BCConfig(env=HandoverTask(subset="test", scenes=(2,)), net=blind, stage1=unaware)
    path = checkpoint.save_atomic({"config": to_dict(bc), "actor": make_actor(False, blind).state_dict(), "optim": {},
                                   "iteration": 0, "frames": 0, "algo": WARM_START}, tmp_path / "warm.pt")
    policy = load_actor_policy(path)
    assert not policy.expert.config.hand_aware and not policy.actor.module.hand_points
    assert policy.name == "bc warm start, without hand points, hand-unaware expert (expert grasp), iteration 0"
    td3 = TD3BCConfig(env=bc.env, net=blind, stage1=unaware, init=str(path), iterations=1)
    with TD3BCTrainer(td3, tmp_path / "run") as trainer:
        assert not trainer.policy.expert.config.hand_aware
        assert trainer.policy.name == "td3bc stage 1, without hand points, hand-unaware expert (expert grasp)"
    with TD3BCTrainer(dataclasses.replace(td3, stage=2), tmp_path / "run2") as trainer:  # student and teacher
        assert not trainer.collector.student.expert.config.hand_aware
        assert not trainer.collector.teacher.expert.config.hand_aware
    with pytest.raises(ValueError, match="stage1.expert_hand_aware is False in .*warm.pt, True asked"):
        init_checkpoint(dataclasses.replace(td3, stage1=Stage1Params()))
    with pytest.raises(ValueError, match="stage1.expert_hand_aware must be true or false"):
        dataclasses.replace(td3, stage1=Stage1Params(expert_hand_aware="no")).validate()


def test_table_rows_name_what_sets_an_agent_apart_from_spec():
    assert variant_label(TD3BCConfig()) == "" and variant_label(BCConfig()) == ""
    assert variant_label(BCConfig(net=dataclasses.replace(TINY_NET, hand_points=False))) == ", without hand points"
    assert variant_label(TD3BCConfig(env=HandoverTask(grasp_standoff=0.0))) == ", without standoff"
    assert variant_label(TD3BCConfig(stage=2, stage1=Stage1Params(expert_hand_aware=False))) == ", hand-unaware expert"
    assert variant_label(from_dict(BCConfig, {})) == ""  # an old run's config without these fields: SPEC's agent
