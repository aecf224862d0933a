"""The handover agent's TD3 + BC (hoi_agents.td3bc and its parts): the control-point transform, BC alone
on a fixed batch, a short stage-1 run end to end, exact resume, the CLI (train, Ctrl-C, resume, eval
of the checkpoint); stage 2 from stage 1 (its start, the frozen teacher, no DAgger, simultaneous
episodes from home, exact resume, the CLI)."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from tensordict import TensorDict

from hoi_agents import checkpoint, cli, td3bc
from hoi_agents.grasp_predictor import GraspPredictorNet, load_grasp_predictor, predictor_state
from hoi_agents.handover_config import (GraspPredictorConfig, HandoverTask, Stage1Params, Stage2Params, TD3BCConfig,
                                        TD3Params)
from hoi_agents.handover_models import ACTION, POINTS, make_actor, make_critics
from hoi_agents.handover_policy import export_actor_policy, load_actor_policy
from hoi_agents.handover_sizes import NetSizes
from hoi_agents.handover_stage2 import Stage2Collector
from hoi_agents.td3bc import TD3BCTrainer
from hoi_agents.td3bc_loss import (EXPERT_ACTION, EXPERT_GOAL, EXPERT_MASK, GOAL_MASK, GRIPPER_POINTS, TD3BCLearner,
                                   control_points, pose_control_points)
from hoi_gym import handover_benchmark
from hoi_gym.experts import HandoverExpert
from hoi_gym.robot.ik import action_to_delta
from hoi_gym.robot.layout import HOME_JOINTS

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")

TINY_NET = NetSizes(points=64, sa1_centres=8, sa1_samples=8, sa1_widths=(16,), sa2_centres=4, sa2_samples=8,
                    sa2_widths=(16,), sa3_widths=(16,), fc_widths=(16,), actor_hidden=16, critic_hidden=16)
# one s0 test scene the expert hands over (a cracker box), short episodes, small batches
TINY = TD3BCConfig(env=HandoverTask(subset="test", scenes=(2,)), net=TINY_NET,
                   td3=TD3Params(batch_size=8, buffer_size=300), stage1=Stage1Params(max_steps=6),
                   iterations=4, checkpoint_every=2)
TINY_FLAGS = ["--env.subset", "test", "--env.scenes", "2", "--td3.batch-size", "8", "--td3.buffer-size", "300",
              "--stage1.max-steps", "6", "--net.points", "64", "--net.sa1-centres", "8", "--net.sa1-samples", "8",
              "--net.sa1-widths", "16", "--net.sa2-centres", "4", "--net.sa2-samples", "8", "--net.sa2-widths", "16",
              "--net.sa3-widths", "16", "--net.fc-widths", "16", "--net.actor-hidden", "16",
              "--net.critic-hidden", "16", "--checkpoint-every", "2", "--quiet"]


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def test_control_points_move_with_the_action_like_the_env():
    actions = np.random.default_rng(0).uniform(-1, 1, (8, 6))
    got = control_points(torch.tensor(actions)).numpy()
    assert got.shape == (8, 6, 3)
    for action, points in zip(actions, got):
        translation, quat = action_to_delta(action)  # the env's own reading of an action
        want = Rotation.from_quat(quat, scalar_first=True).apply(GRIPPER_POINTS.double().numpy()) + translation
        np.testing.assert_allclose(points, want, atol=1e-12)
    np.testing.assert_allclose(control_points(torch.zeros(6)).numpy(), GRIPPER_POINTS.numpy())
    poses = torch.tensor(np.array([np.concatenate(action_to_delta(a)) for a in actions]))  # the same moves as poses
    torch.testing.assert_close(pose_control_points(poses), torch.tensor(got))


def test_bc_alone_drives_the_actor_to_the_expert_on_a_fixed_batch():
    """lambda = 1 on 16 clouds whose expert action depends on where the object is."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    b, n = 16, TINY_NET.points
    centre = torch.rand(b, 1, 3, generator=g) * 0.2 - 0.1 + torch.tensor([0.0, 0.0, 0.3])
    points = torch.cat([centre + 0.02 * torch.randn(b, n, 3, generator=g), torch.eye(2)[torch.zeros(b, n).long()]], -1)
    expert = torch.cat([centre[:, 0] * 4, torch.zeros(b, 3)], -1).clamp(-1, 1)
    mask = torch.ones(b, 1, dtype=torch.bool)
    mask[::4] = False  # unlabelled rows do not count
    flags = {k: torch.zeros(b, 1, dtype=torch.bool) for k in ("done", "terminated")}
    batch = TensorDict({POINTS: points, ACTION: torch.rand(b, 6, generator=g) * 2 - 1, EXPERT_ACTION: expert,
                        EXPERT_MASK: mask, EXPERT_GOAL: torch.zeros(b, 7), GOAL_MASK: torch.zeros(b, 1, dtype=torch.bool),
                        "next": {POINTS: points, "reward": torch.zeros(b, 1), **flags}}, [b])
    learner = TD3BCLearner(make_actor(sizes=TINY_NET), make_critics(sizes=TINY_NET), gamma=0.95, tau=1e-4, lr=3e-3,
                           encoder_lr=3e-3, policy_delay=1, bc_weight=1.0, policy_noise=0.2, noise_clip=0.5,
                           aux_weight=0.0)
    before = float(learner.imitation(batch)[0].detach())
    logs = [learner.update(batch) for _ in range(150)]
    after = float(learner.imitation(batch)[0].detach())
    assert after < 0.25 * before, (before, after)
    assert all(log["loss_ddpg"] == 0.0 and math.isfinite(log["loss_qvalue"]) for log in logs)  # BC alone
    corrupted = batch.clone()
    corrupted[EXPERT_ACTION][~mask[:, 0]] = 1.0  # the unlabelled rows' labels are ignored
    assert float(learner.imitation(corrupted)[0].detach()) == pytest.approx(after)
    assert all(log["loss_aux"] == 0.0 for log in logs)  # no goal labels


def test_the_critics_goal_heads_learn_the_expert_goal():
    """GA-DDPG's critic auxiliary: each twin's goal head, on (s, a), is trained towards the expert's
    goal on the rows that have one (aux_weight > 0), and the goal-less rows do not count."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(2)
    b, n = 16, TINY_NET.points
    centre = torch.rand(b, 1, 3, generator=g) * 0.2 - 0.1 + torch.tensor([0.0, 0.0, 0.3])
    points = torch.cat([centre + 0.02 * torch.randn(b, n, 3, generator=g), torch.eye(2)[torch.zeros(b, n).long()]], -1)
    goal = torch.cat([centre[:, 0], torch.tensor([[1.0, 0.0, 0.0, 0.0]]).expand(b, 4)], -1)
    has_goal = torch.ones(b, 1, dtype=torch.bool)
    has_goal[::4] = False
    flags = {k: torch.zeros(b, 1, dtype=torch.bool) for k in ("done", "terminated")}
    batch = TensorDict({POINTS: points, ACTION: torch.rand(b, 6, generator=g) * 2 - 1, EXPERT_ACTION: torch.zeros(b, 6),
                        EXPERT_MASK: torch.zeros(b, 1, dtype=torch.bool), EXPERT_GOAL: goal, GOAL_MASK: has_goal,
                        "next": {POINTS: points, "reward": torch.zeros(b, 1), **flags}}, [b])
    learner = TD3BCLearner(make_actor(sizes=TINY_NET), make_critics(sizes=TINY_NET), gamma=0.95, tau=1e-4, lr=3e-3,
                           encoder_lr=3e-3, policy_delay=1000, bc_weight=1.0, policy_noise=0.2, noise_clip=0.5)
    before = float(learner.critic_aux(batch).detach())
    logs = [learner.update(batch) for _ in range(100)]
    after = float(learner.critic_aux(batch).detach())
    assert after < 0.5 * before and logs[0]["loss_critic_aux"] == pytest.approx(before), (before, after)
    corrupted = batch.clone()
    corrupted[EXPERT_GOAL][~has_goal[:, 0], :3] = 5.0  # goal-less rows' labels are ignored
    assert float(learner.critic_aux(corrupted).detach()) == pytest.approx(after)
    off = TD3BCLearner(make_actor(sizes=TINY_NET), make_critics(sizes=TINY_NET), gamma=0.95, tau=1e-4, lr=3e-3,
                       encoder_lr=3e-3, policy_delay=1000, bc_weight=1.0, policy_noise=0.2, noise_clip=0.5,
                       aux_weight=0.0)
    assert off.update(batch)["loss_critic_aux"] == 0.0  # off: not computed


def test_stage1_end_to_end_finite_losses_and_the_delayed_actor(tmp_path):
    cfg = dataclasses.replace(TINY, iterations=6, eval_every=6)
    with TD3BCTrainer(cfg, tmp_path / "run") as trainer:
        rows = trainer.train(progress=False)
        # an update per frame once the buffer holds a batch
        assert trainer.learner.updates == sum(r["steps"] for r in rows if r["buffer"] >= cfg.td3.batch_size) > 0
    assert [r["iteration"] for r in rows] == list(range(1, 7)) and rows[-1]["frames"] == sum(r["steps"] for r in rows)
    assert {r["rl"] for r in rows} == {0, 1} and any(r["random_start"] for r in rows)
    for r in rows:
        learned = r["buffer"] >= cfg.td3.batch_size
        assert learned == all(math.isfinite(r[k]) for k in ("loss_qvalue", "q", "loss_bc", "loss_ddpg", "loss_aux")), r
    # expert episodes: every step labelled, or (no feasible grasp) one unlabelled step
    assert all(r["labels"] == r["steps"] or (r["labels"], r["steps"]) == (0, 1) for r in rows if not r["rl"])
    assert 0.0 <= rows[-1]["eval_success"] <= 1.0 and math.isnan(rows[0]["eval_success"])
    run = tmp_path / "run"
    assert sorted(p.name for p in run.iterdir()) == ["buffer-6", "checkpoint.pt", "progress.csv", "tb"]
    assert len((run / "progress.csv").read_text().splitlines()) == 7


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    with TD3BCTrainer(TINY, tmp_path / "a") as trainer:
        whole = trainer.train(progress=False)
        want = {k: v.clone() for k, v in trainer.learner.loss.state_dict().items()}
    with TD3BCTrainer(dataclasses.replace(TINY, iterations=2), tmp_path / "b") as trainer:
        trainer.train(progress=False)
    with pytest.raises(ValueError, match="td3.tau: 0.0001 in the run, 0.01 asked"):
        TD3BCTrainer(dataclasses.replace(TINY, td3=dataclasses.replace(TINY.td3, tau=0.01)), tmp_path / "b",
                     resume=True)
    with TD3BCTrainer(TINY, tmp_path / "b", resume=True) as trainer:
        assert trainer.iteration == 2 and len(trainer.buffer) == whole[1]["buffer"]
        rest = trainer.train(progress=False)
        got = trainer.learner.loss.state_dict()
    timing = ("collect_s", "update_s")
    strip = [{k: v for k, v in r.items() if k not in timing} for r in whole[2:]]
    assert [{k: v for k, v in r.items() if k not in timing} for r in rest] == strip
    assert want.keys() == got.keys() and all(torch.equal(want[k], got[k]) for k in want)
    assert [p.name for p in (tmp_path / "b").glob("buffer-*")] == ["buffer-4"]


def test_cli_trains_resumes_keeps_the_checkpoint_on_ctrl_c_plots_and_evaluates(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    step = TD3BCTrainer.step

    def interrupted(self):
        if self.iteration == 3:
            raise KeyboardInterrupt
        return step(self)
    monkeypatch.setattr(td3bc.TD3BCTrainer, "step", interrupted)
    with pytest.raises(SystemExit) as info:
        cli.main(["train", "handover", "--run-dir", str(run), "--iterations", "5", *TINY_FLAGS])
    assert info.value.code == 130
    assert f"{run / 'checkpoint.pt'} holds iteration 2; continue with --resume" in capsys.readouterr().err
    assert json.loads((run / "config.json").read_text())["net"]["points"] == 64
    monkeypatch.setattr(td3bc.TD3BCTrainer, "step", step)
    cli.main(["train", "handover", "--run-dir", str(run), "--resume", "--iterations", "3", "--quiet"])
    assert "trained to iteration 3" in capsys.readouterr().out
    cli.main(["plot", str(run)])
    assert (run / "curves.png").stat().st_size > 10_000
    out, made = tmp_path / "table", []

    class Recording(handover_benchmark.HandoverEnv):  # what the benchmark's envs are made with
        def __init__(self, **kwargs):
            made.append((kwargs["depth_noise"], kwargs["mislabel_parts"]))
            super().__init__(**kwargs)
    monkeypatch.setattr(handover_benchmark, "HandoverEnv", Recording)
    cli.main(["eval", "handover", "--policy", str(run / "checkpoint.pt"), "--scenes", "2", "--out", str(out),
              "--quiet", "--depth-noise", "1", "--mislabel-parts", "0", "6"])  # the robustness study's rows
    result = json.loads(out.with_suffix(".json").read_text())
    clean, mislabelled = result["results"]
    assert clean.startswith("td3bc stage 1 (expert grasp), iteration 3, sequential")
    assert clean.endswith("s0 test, depth noise 1, 0/6 hand parts mislabelled")
    assert mislabelled.endswith("s0 test, depth noise 1, 6/6 hand parts mislabelled")
    assert result["results"][clean]["n"] == 1 and result["meta"]["scenes"] == [2]
    assert result["meta"]["grasp"] == "own"  # the grasp decision asked for, recorded beside the policy
    assert (result["meta"]["depth_noise"], result["meta"]["mislabel_parts"]) == (1.0, [0, 6])
    assert made == [(1.0, 0), (1.0, 6)]


def test_presets_and_bad_flags():
    spec = cli.config_from_args(cli.parser("td3bc").parse_args(
        ["train", "handover", "--run-dir", "x", "--preset", "spec", "--net.points", "512"]))
    assert spec.net == dataclasses.replace(NetSizes(), points=512)  # SPEC's sizes, then the flags
    default = cli.config_from_args(cli.parser("td3bc").parse_args(["train", "handover", "--run-dir", "x"]))
    assert default.net.points == 256 and default.td3.tau == 1e-4 and default.td3.gamma == 0.95
    for flags, named in [(["--td3.bc-weight", "1.5"], "--td3.bc-weight must be in [0, 1]"),
                         (["--stage1.expert-steps-max", "2"], "--stage1.expert-steps-max must be at least"),
                         (["--net.sa1-widths"], "--net.sa1-widths needs one or more positive widths")]:
        with pytest.raises(SystemExit, match="^" + re.escape(f"hoi: error: {named}")):
            cli.config_from_args(cli.parser("td3bc").parse_args(["train", "handover", "--run-dir", "x", *flags]))


# ---------------------------------------------------------------------------------------------- stage 2

@pytest.fixture(scope="module")
def stage1_run(tmp_path_factory):
    """A 2-episode stage-1 run of TINY (its checkpoint has trained weights and a buffer)."""
    run = tmp_path_factory.mktemp("stage1") / "run"
    with TD3BCTrainer(dataclasses.replace(TINY, iterations=2), run) as trainer:
        trainer.train(progress=False)
    return run


def _stage2(run, **changes) -> TD3BCConfig:
    return dataclasses.replace(TINY, stage=2, init=str(run), stage2=Stage2Params(max_steps=4), **changes)


def _equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_stage2_starts_from_stage1_with_a_frozen_teacher_no_dagger_simultaneous_from_home(stage1_run, tmp_path,
                                                                                         monkeypatch):
    first = torch.load(stage1_run / "checkpoint.pt", weights_only=True)
    monkeypatch.setattr(HandoverExpert, "label", lambda *a: pytest.fail("DAgger relabelled a state"))
    episodes = []
    episode = Stage2Collector.episode

    def recorded(self, rng):
        data, summary = episode(self, rng)
        episodes.append((data, summary))
        return data, summary
    monkeypatch.setattr(Stage2Collector, "episode", recorded)
    with TD3BCTrainer(_stage2(stage1_run), tmp_path / "s2") as trainer:
        assert isinstance(trainer.collector, Stage2Collector) and trainer.env.setting == "simultaneous"
        assert _equal(trainer.actor.state_dict(), first["actor"]) and _equal(trainer.teacher.state_dict(),
                                                                             first["actor"])
        assert _equal(trainer.learner.loss.state_dict(), first["learner"]["loss"])  # critics and targets too
        assert len(trainer.buffer) == 0 and trainer.learner.updates == 0  # its own buffer, fresh optimizers
        assert not trainer.learner.critic_optim.state and trainer.learner.bc_weight == 0.8
        assert not any(p.requires_grad for p in trainer.teacher.parameters())
        rows = trainer.train(progress=False)
        assert trainer.learner.updates > 0
        assert _equal(trainer.teacher.state_dict(), first["actor"])  # never changed by an update
        assert not _equal(trainer.actor.state_dict(), first["actor"])
    assert {r["rl"] for r in rows} == {0, 1}
    for data, summary in episodes:
        np.testing.assert_allclose(data["joints"][0].numpy(), HOME_JOINTS, atol=1e-6)  # from home
        assert not summary["random_start"] and not data[GOAL_MASK].any()  # no aux labels
        assert summary["labels"] == (0 if summary["rl"] else summary["steps"])  # teacher labels, no DAgger
    assert torch.load(tmp_path / "s2" / "checkpoint.pt", weights_only=True)["teacher"].keys() == first["actor"].keys()


def test_stage2_resume_reproduces_the_uninterrupted_run(stage1_run, tmp_path):
    cfg = _stage2(stage1_run)
    with TD3BCTrainer(cfg, tmp_path / "a") as trainer:
        whole = trainer.train(progress=False)
        want = {k: v.clone() for k, v in trainer.learner.loss.state_dict().items()}
    with TD3BCTrainer(dataclasses.replace(cfg, iterations=2), tmp_path / "b") as trainer:
        trainer.train(progress=False)
    with TD3BCTrainer(cfg, tmp_path / "b", resume=True) as trainer:
        rest = trainer.train(progress=False)
        got = trainer.learner.loss.state_dict()
    timing = ("collect_s", "update_s")
    assert [{k: v for k, v in r.items() if k not in timing} for r in rest] == \
        [{k: v for k, v in r.items() if k not in timing} for r in whole[2:]]
    assert _equal(want, got)


def test_stage2_cli_and_its_refusals(stage1_run, tmp_path, capsys):
    run = tmp_path / "s2"
    cli.main(["train", "handover", "--run-dir", str(run), "--stage", "2", "--init", str(stage1_run),
              "--stage2.max-steps", "3", "--iterations", "1", *TINY_FLAGS])
    assert "trained to iteration 1" in capsys.readouterr().out
    for flags, message in [(["--stage", "2"], "--init must name the run stage 2 starts from"),
                           (["--init", str(stage1_run)], "is a stage-1 TD3 + BC run; stage 2 starts from a stage-1 "
                                                         "run or a warm start, stage 1 from a warm start"),
                           (["--stage", "2", "--init", str(run)], "is a stage-2 TD3 + BC run"),
                           (["--stage", "2", "--init", str(stage1_run), "--net.actor-hidden", "32"],
                            "init: stage 2 keeps the networks and the expert of the run it starts from, but net.actor_hidden is 16 in")]:
        with pytest.raises(SystemExit, match=re.escape(message)):
            cli.main(["train", "handover", "--run-dir", str(tmp_path / "x"), "--iterations", "1", *TINY_FLAGS,
                      *flags])


def test_exported_policy_file_is_the_checkpoints_actor_and_loads_like_it(stage1_run, tmp_path):
    ckpt = stage1_run / "checkpoint.pt"
    out = export_actor_policy(ckpt, tmp_path / "actor.pt", meta={"wall_clock_h": 0.01})
    assert out.stat().st_size < ckpt.stat().st_size
    full, small = load_actor_policy(ckpt), load_actor_policy(out)
    assert _equal(full.actor.state_dict(), small.actor.state_dict())
    assert small.meta == {**full.meta, "wall_clock_h": 0.01} and small.meta["frames"] > 0
    obs = {"points": np.zeros((1024, 5), np.float32), "joints": np.zeros(7, np.float32),
           "gripper_width": np.zeros(1, np.float32), "ee_pose": np.array([0, 0, 1, 1, 0, 0, 0], np.float32)}
    np.testing.assert_array_equal(full.action(obs), small.action(obs))
    assert small.decision == "expert grasp"  # no predictor in the file: the expert decides
    predictor_run = tmp_path / "gp.pt"
    net = GraspPredictorNet(TINY_NET, 8)
    checkpoint.save_atomic(predictor_state(GraspPredictorConfig(net=TINY_NET, hidden=8, threshold=0.7), net), predictor_run)
    own = load_actor_policy(export_actor_policy(ckpt, tmp_path / "with_gp.pt", predictor=predictor_run))
    assert own.decision == "predicted grasp, threshold 0.7" and own.predictor.threshold == 0.7
    lower = load_actor_policy(export_actor_policy(ckpt, tmp_path / "low.pt", predictor=predictor_run, threshold=0.3))
    assert lower.predictor.threshold == 0.3 and lower.predictor(obs) == pytest.approx(own.predictor(obs))
    lower.predictor.threshold = 0.5  # as hoi eval handover --grasp-threshold sets it: the name follows
    assert lower.name == f"td3bc stage 1 (predicted grasp, threshold 0.5), iteration {lower.iteration}"
    for bad, kwargs in (("in \\[0.0, 1.0\\]", {"predictor": predictor_run, "threshold": 1.5}),
                        ("pass predictor= too", {"threshold": 0.3})):
        with pytest.raises(ValueError, match=bad):
            export_actor_policy(ckpt, tmp_path / "bad.pt", **kwargs)
    assert not (tmp_path / "bad.pt").exists()
    assert own.predictor(obs) == pytest.approx(load_grasp_predictor(predictor_run)(obs))
    assert load_actor_policy(tmp_path / "with_gp.pt", grasp="expert").decision == "expert grasp"
    with pytest.raises(ValueError, match="is not a grasp-predictor checkpoint"):
        export_actor_policy(ckpt, tmp_path / "x.pt", predictor=ckpt)
    foreign = checkpoint.save_atomic({"config": {"lr": 1.0}, "actor": {}}, tmp_path / "foreign.pt")
    for bad in (foreign, tmp_path / "actor.pt.missing"):
        with pytest.raises((ValueError, FileNotFoundError), match="neither a TD3 \\+ BC handover|no checkpoint"):
            load_actor_policy(bad)
