"""The handover agent's grasp predictor (hoi_agents.grasp_predictor, grasp_data, grasp_training): labels
from simulation, the noisy poses, learning a separable toy set, the threshold, the policy's grasp
decision, a short run with its save / load round trip and exact resume, the CLI."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from scipy.spatial.transform import Rotation

from hoi_agents import cli, grasp_training
from hoi_agents.grasp_data import actor_poses, label_pose, label_scene, load_chunk, noisy_poses, standoff
from hoi_agents.grasp_predictor import GraspPredictor, GraspPredictorNet, load_grasp_predictor
from hoi_agents.grasp_training import GraspPredictorTrainer, classification, held_out, label_env, roc_auc
from hoi_agents.handover_config import GraspDataParams, GraspPredictorConfig, HandoverTask
from hoi_agents.handover_policy import ActorPolicy
from hoi_agents.handover_sizes import NetSizes
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.envs.handover_starts import ArmStartSampler
from hoi_gym.evaluation import in_slices
from hoi_gym.experts import HandoverExpert
from hoi_gym.human.sets import load_handover_set
from hoi_gym.robot.panda import JOINT_LIMITS
from hoi_gym.tasks.handover import grasp_fires

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py

TINY_NET = NetSizes(points=64, sa1_centres=8, sa1_samples=8, sa1_widths=(16,), sa2_centres=4, sa2_samples=8,
                    sa2_widths=(16,), sa3_widths=(16,), fc_widths=(16,))
# s0 test scene 2: a cracker box the expert hands over; 3 poses, short episodes
TINY = GraspPredictorConfig(env=HandoverTask(subset="test", scenes=(2,)), net=TINY_NET, hidden=16,
                            data=GraspDataParams(poses_per_scene=3, pos_noise=0.005, rot_noise=0.05, max_time=3.0),
                            batch_size=2, iterations=4, checkpoint_every=2)


def _cloud(centre: torch.Tensor, n: int, g: torch.Generator) -> torch.Tensor:
    """(B, n, 5) object clouds around ``centre`` (B, 1, 3)."""
    b = centre.shape[0]
    return torch.cat([centre + 0.02 * torch.randn(b, n, 3, generator=g), torch.eye(2)[torch.zeros(b, n).long()]], -1)


def test_labels_come_from_running_the_grasp_phase():
    scene = load_handover_set("ycb", "s0", "test")[2]
    env = HandoverEnv(scenes=[scene], max_time=3.0)
    try:
        pos, rot = standoff(env, HandoverExpert(), 0, seed=0)
        reach = ArmStartSampler()
        at_grasp, far = reach.reach(env, pos, rot), reach.reach(env, pos - 0.25 * rot[:, 2], rot)
        obs, status = label_pose(env, 0, at_grasp, seed=1)
        assert status == "success"
        assert obs["points"].shape == (1024, 5) and obs["points"][:, 3].sum() > 0  # the object in view
        assert label_pose(env, 0, far, seed=1)[1] != "success"  # closes on nothing
    finally:
        env.close()


def test_an_actors_own_approach_is_labelled_too():
    """The expert as the 'actor': its poses every 4 steps from home, labelled by the grasp phase; the
    ones at its standoff succeed, those at home do not."""
    scene = load_handover_set("ycb", "s0", "test")[2]
    env, actor_env = HandoverEnv(scenes=[scene], max_time=3.0), HandoverEnv(scenes=[scene], max_time=6.0)
    expert = HandoverExpert()
    try:
        still = actor_poses(actor_env, lambda obs: np.zeros(6), 0, seed=0, every=4)
        assert len(still) == 10  # 40 steps of 0.15 s, every 4th
        np.testing.assert_allclose(still, np.repeat(still[:1], 10, axis=0), atol=2e-3)  # held at home
        lo, hi = np.array(JOINT_LIMITS).T
        assert ((lo <= np.array(still)) & (np.array(still) <= hi)).all()  # a reset takes them
        actor_env.reset(seed=0, options={"scene": 0, "static_human": True})
        expert.reset(actor_env)
        chunk = label_scene(env, HandoverExpert(), 0, 2, 0, 0.005, 0.05, actor=lambda o: expert.act(o, actor_env)[0],
                            actor_env=actor_env, actor_every=4)
    finally:
        env.close()
        actor_env.close()
    actor = chunk["source"] == "actor"
    assert (chunk["source"][~actor] == "standoff").all() and 1 <= (~actor).sum() <= 2 and actor.sum() == 10
    assert np.isnan(chunk["offset"][actor]).all() and not np.isnan(chunk["offset"][~actor]).any()
    assert chunk["points"].shape == (len(actor), 1024, 5)
    assert not chunk["label"][actor][0] and chunk["label"][actor].any()  # from home: nothing; near its grasp: success


def test_noisy_poses_are_offsets_in_the_poses_frame():
    rot = Rotation.from_rotvec([0.3, -0.2, 1.0]).as_matrix()
    pos = np.array([0.6, -0.1, 1.2])
    offset, p, r = noisy_poses(pos, rot, np.ones(500), np.random.default_rng(0), 0.01, 0.1)
    assert offset.shape == (500, 6) and p.shape == (500, 3) and r.shape == (500, 3, 3)
    np.testing.assert_allclose(np.einsum("ji,kj->ki", rot, p - pos), offset[:, :3], atol=1e-12)
    np.testing.assert_allclose(Rotation.from_matrix(np.einsum("ji,kjl->kil", rot, r)).as_rotvec(), offset[:, 3:],
                               atol=1e-9)
    assert offset[:, :3].std() == pytest.approx(0.01, rel=0.1) and offset[:, 3:].std() == pytest.approx(0.1, rel=0.1)
    zero = noisy_poses(pos, rot, np.zeros(2), np.random.default_rng(0), 0.01, 0.1)
    np.testing.assert_allclose(zero[1], [pos, pos]) and np.testing.assert_allclose(zero[2], [rot, rot])
    wide = noisy_poses(pos, rot, np.full(500, 4.0), np.random.default_rng(0), 0.01, 0.1)[0]
    assert wide[:, :3].std() == pytest.approx(0.04, rel=0.1)


def test_the_model_learns_a_separable_toy_set():
    """Label: the object's centre nearer than 0.3 m along the approach axis."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    b, n = 64, TINY_NET.points
    centre = torch.cat([torch.zeros(b, 1, 2), 0.2 + 0.2 * torch.rand(b, 1, 1, generator=g)], -1)
    points, label = _cloud(centre, n, g), (centre[:, 0, 2] < 0.3).float()
    net = GraspPredictorNet(TINY_NET, 16)
    optim = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(150):
        loss = F.binary_cross_entropy_with_logits(net(points), label)
        optim.zero_grad()
        loss.backward()
        optim.step()
    with torch.no_grad():
        probability = torch.sigmoid(net(points)).numpy()
    assert classification(probability, label.numpy() > 0, 0.5)["accuracy"] >= 0.95


def test_threshold_and_the_policys_grasp_decision(monkeypatch):
    assert not grasp_fires(0.9, 0.9) and grasp_fires(0.9001, 0.9) and not grasp_fires(0.2, 0.9)
    net = GraspPredictorNet(TINY_NET, 16)
    obs = {"points": np.zeros((1024, 5), np.float32), "joints": np.zeros(7, np.float32),
           "gripper_width": np.zeros(1, np.float32), "ee_pose": np.zeros(7, np.float32)}
    for logit, fires in ((math.log(0.95 / 0.05), True), (math.log(0.85 / 0.15), False)):
        with torch.no_grad():
            net.head[-1].weight.zero_()
            net.head[-1].bias.fill_(logit)
        predictor = GraspPredictor(net, TINY_NET.points, threshold=0.9)
        assert predictor(obs) == pytest.approx(1 / (1 + math.exp(-logit)), abs=1e-6)
        assert predictor.fires(obs) is fires
        from hoi_agents.handover_models import make_actor

        policy = ActorPolicy(make_actor(sizes=TINY_NET), TINY_NET.points, grasp=predictor)
        monkeypatch.setattr(policy.expert, "act", lambda *a: pytest.fail("the expert was asked"))
        action, grasp = policy.act(obs, None)
        assert action.shape == (6,) and grasp is fires and policy.decision == "predicted grasp, threshold 0.9"
    c = classification(np.array([0.95, 0.95, 0.5, 0.1]), np.array([True, False, True, False]), 0.9)
    assert c == {"accuracy": 0.5, "precision": 0.5, "recall": 0.5, "positive": 0.5}
    assert math.isnan(classification(np.array([0.1]), np.array([False]), 0.9)["precision"])
    assert roc_auc(np.array([0.9, 0.5, 0.5, 0.1]), np.array([True, True, False, False])) == 0.875
    assert math.isnan(roc_auc(np.array([0.9]), np.array([True])))
    assert held_out(1, 0.25, 0).tolist() == [] and len(held_out(8, 0.25, 0)) == 2 and len(held_out(3, 0.1, 0)) == 1


def test_a_short_run_saves_loads_and_resumes_exactly(tmp_path):
    cfg = dataclasses.replace(TINY, iterations=2)
    with GraspPredictorTrainer(TINY, tmp_path / "a") as trainer:
        rows = trainer.train(progress=False)
        want = {k: v.clone() for k, v in trainer.net.state_dict().items()}
        points = trainer.make_data()["train"][0]
        probability = trainer.probabilities(points)
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4] and 1 <= rows[-1]["frames"] <= 3
    assert all(math.isfinite(r["loss"]) and math.isnan(r["val_accuracy"]) for r in rows)  # one scene: no val
    run = tmp_path / "a"
    assert sorted(p.name for p in run.iterdir()) == ["checkpoint.pt", "data", "progress.csv", "tb"]
    predictor = load_grasp_predictor(run)  # the folder or its checkpoint
    assert predictor.threshold == 0.9 and predictor.points == TINY_NET.points
    with torch.no_grad():
        np.testing.assert_allclose(torch.sigmoid(predictor.net(points)).numpy(), probability, rtol=1e-6)
    # resumed halfway, on the data of run a (copied): the same rows and weights
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "data").symlink_to(run / "data")
    with GraspPredictorTrainer(cfg, tmp_path / "b") as trainer:
        trainer.train(progress=False)
    with GraspPredictorTrainer(TINY, tmp_path / "b", resume=True) as trainer:
        rest = trainer.train(progress=False)
        got = trainer.net.state_dict()
    strip = [{k: v for k, v in r.items() if k != "epoch_s"} for r in rows[2:]]
    assert [{k: v for k, v in r.items() if k != "epoch_s"} for r in rest] == strip
    assert all(torch.equal(want[k], got[k]) for k in want)


def test_labelling_workers_write_the_chunks_one_process_would(tmp_path, monkeypatch):
    cfg = dataclasses.replace(TINY, env=HandoverTask(subset="test", scenes=(2, 29)),
                              data=dataclasses.replace(TINY.data, poses_per_scene=1, workers=2))
    calls = []
    monkeypatch.setattr(grasp_training, "in_slices", lambda run, items, workers, *rest: calls.append(workers) or
                        in_slices(run, items, workers, *rest))
    with GraspPredictorTrainer(cfg, tmp_path) as trainer:
        trainer.train(progress=False)
    assert calls == [2]
    env = label_env(cfg)
    try:
        for scene in (0, 1):
            got = load_chunk(tmp_path / "data", scene)
            want = label_scene(env, HandoverExpert(), scene, 1, cfg.seed, cfg.data.pos_noise, cfg.data.rot_noise,
                               cfg.data.noise_scales)
            assert got.keys() == want.keys()
            for key in want:
                np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    finally:
        env.close()
    with GraspPredictorTrainer(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, workers=1)), tmp_path,
                               resume=True):
        pass  # the number of workers may change on resume; the poses may not
    with pytest.raises(ValueError, match="data.poses_per_scene"):
        GraspPredictorTrainer(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, poses_per_scene=2)),
                              tmp_path, resume=True)


def test_cli_trains_the_predictor(tmp_path, capsys):
    run = tmp_path / "gp"
    cli.main(["train", "handover", "--algo", "grasp-predictor", "--run-dir", str(run), "--env.subset", "test",
              "--env.scenes", "2", "--data.poses-per-scene", "1", "--data.max-time", "3", "--iterations", "1",
              "--net.points", "64", "--net.sa1-centres", "8", "--net.sa1-samples", "8", "--net.sa1-widths", "16",
              "--net.sa2-centres", "4", "--net.sa2-samples", "8", "--net.sa2-widths", "16", "--net.sa3-widths", "16",
              "--net.fc-widths", "16", "--hidden", "8", "--quiet"])
    assert "trained to iteration 1" in capsys.readouterr().out
    assert load_grasp_predictor(run / "checkpoint.pt").net.head[-1].in_features == 8
    with pytest.raises(SystemExit) as info:  # every field's comment is its help
        cli.main(["train", "handover", "--algo", "grasp-predictor", "--help"])
    assert info.value.code == 0 and "--data.noise-scales" in capsys.readouterr().out
