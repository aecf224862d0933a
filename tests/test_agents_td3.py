"""hoi_agents TD3 (``hoi train dgrasp --algo td3``): config checks, the untrained actor is the base
controller, OU noise restarts with the episodes, the learner learns, exact resume, the CLI and
policy loading."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from hoi_agents import evaluate, registry
from hoi_agents.cli import flag, main, parser
from hoi_agents.config import DGraspTask, TD3Config, TD3RunConfig
from hoi_agents.models import make_td3_agent
from hoi_agents.policy import TrainedPolicy, export_policy, load_policy
from hoi_agents.run_folder import CHECKPOINT, PROGRESS
from hoi_agents.td3 import TD3Trainer
from hoi_gym import evaluation

MUG = ("ycb/025_mug",)


def pendulum(iterations: int = 2, steps: int = 20, envs: int = 2, limit: int = 10, **td3) -> TD3RunConfig:
    """A small TD3 run on Pendulum-v1 (episodes cut at ``limit`` steps, 0: its own 200) in the
    learner's process."""
    params = {"hidden": (32, 32), "batch_size": 32, "learning_starts": 40, "buffer_size": 1_000, "noise_std": 0.2,
              "target_noise": 0.2, "target_noise_clip": 0.5, **td3}
    return TD3RunConfig(env=DGraspTask(gym_id="Pendulum-v1", max_episode_steps=limit), td3=TD3Config(**params), iterations=iterations,
                        steps_per_env=steps, envs_per_worker=envs, workers=1, checkpoint_every=1, eval_every=0)


def test_bad_values_name_their_flag():
    for td3, message in (({"noise": "pink"}, "--td3.noise must be gaussian or ou, got 'pink'"),
                         ({"learning_starts": 10}, "--td3.learning-starts must be at least td3.batch_size"),
                         ({"bc_weight": -1.0}, "--td3.bc-weight must be 0 (plain TD3) or positive"),
                         ({"ou_theta": 0.0}, "--td3.ou-theta must be in (0, 1]")):
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
            TD3RunConfig(td3=TD3Config(**td3)).validate(spell=flag)
    with pytest.raises(ValueError, match="--env.side"):
        TD3RunConfig(env=DGraspTask(side="middle")).validate(spell=flag)
    TD3RunConfig().validate()
    residual = registry.run_config(registry.TASKS["dgrasp"], registry.ALGORITHMS["td3"], "residual")
    residual.validate()
    assert residual.env.base_controller == "approach_close" and residual.env.goal_range == "hold"
    assert residual.steps_per_env == residual.env.motion_steps() == 234 and residual.td3.noise_std == 0.03


def test_the_untrained_actor_is_the_base_controller(tmp_path):
    """The zero-initialized last layer: exactly 0 on any observation, so with base controller
    approach_close an evaluation episode of the untrained policy is the scripted controller's."""
    _, actor, _ = make_td3_agent(279, -torch.ones(51), torch.ones(51), TD3Config())
    obs = torch.randn(7, 279) * 5
    assert torch.equal(actor(TensorDict({"observation_norm": obs}, [7]))["action"], torch.zeros(7, 51))
    cfg = TD3RunConfig(env=DGraspTask(objects=MUG, base_controller="approach_close", max_episode_steps=5),
                       workers=1, envs_per_worker=1, steps_per_env=5, eval_every=0)
    with TD3Trainer(cfg, tmp_path) as trainer:
        policy = TrainedPolicy(trainer.state_dict())
    assert policy.algorithm == "td3" and policy.env_kwargs["base_controller"] == "approach_close"
    ref = cfg.env.references("test")[:1]
    short = {"grasp_steps": 12, "window_s": 0.3}
    ours = evaluation.evaluate(policy, ref, seed=0, **short, **policy.env_kwargs)
    scripted = evaluation.evaluate(evaluation.ApproachClosePolicy(), ref, seed=0, **short)
    assert ours == scripted


def test_ou_noise_is_time_correlated_and_restarts_with_each_episode(tmp_path):
    """The untrained actor acts 0, so the collected actions are the noise: with slow mean reversion
    it wanders within an episode (successive actions close, the last ones far from 0) and starts
    again near 0 at each episode's first step."""
    cfg = pendulum(steps=100, noise="ou", ou_theta=0.02, noise_std=0.3)
    with TD3Trainer(cfg, tmp_path) as trainer:
        data = trainer.collect()
    action, first, last = data["action"][..., 0], data["is_init"][..., 0], data["next", "done"][..., 0]
    assert int(first.sum()) == 20 and bool(first[:, 0].all())
    steps = (action[:, 1:] - action[:, :-1])[~first[:, 1:]]
    assert float(steps.abs().mean()) < 0.5 * float(action.abs().mean())  # correlated in time
    assert float(action[first].abs().mean()) < 0.5 * float(action[last].abs().mean())  # restarted


def test_td3_learns_its_critic_and_its_actor_ascends_it(tmp_path):
    """Pendulum-v1, 1,000 frames, then 1,000 more and 500 updates: the Bellman error on a fixed batch falls far
    below its value before learning, the critic's values have gone negative as the rewards, and the actor,
    no longer 0, acts better than 0 by its critic."""
    cfg = pendulum(iterations=2, steps=200, envs=5, limit=0, hidden=(64, 64), learning_starts=2_000, updates_per_frame=0.5,
                   batch_size=128, reward_scale=0.1, buffer_size=2_000)
    with TD3Trainer(cfg, tmp_path) as trainer:
        first = trainer.step()
        assert first["updates"] == 0 and np.isnan(first["loss_qvalue"])
        torch.manual_seed(0)
        fixed = trainer.buffer.sample()
        before = float(trainer.loss.value_loss(trainer.prepare(fixed.clone()))[0].detach())
        row = trainer.step()
        batch = trainer.prepare(fixed.clone())
        after = float(trainer.loss.value_loss(batch)[0].detach())
        critic = trainer.loss.qvalue_network
        with torch.no_grad(), trainer.loss.qvalue_network_params[0].to_module(critic):
            acted = trainer.actor(batch.select("observation_norm").clone())
            q_actor = critic(acted)["state_action_value"]
            q_zero = critic(acted.clone().set("action", torch.zeros_like(acted["action"])))["state_action_value"]
    assert row["updates"] == 500 and after < 0.3 * before, (before, after)
    assert row["q"] < 0.5 * 0.1 * row["step_reward"] < 0, row  # at least half a (scaled) step's reward below 0
    assert float(acted["action"].abs().mean()) > 1e-3 and float((q_actor - q_zero).mean()) > 0.0


def _weights(trainer: TD3Trainer) -> dict:
    return {**{f"l.{k}": v.clone() for k, v in trainer.loss.state_dict().items()},
            **{f"n.{k}": v.clone() for k, v in trainer.norm.state_dict().items()}}


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    """4 iterations straight vs 2 + resume to 4: the same rows and weights (targets included),
    the replay buffer restored from its dump."""
    with TD3Trainer(pendulum(iterations=4, noise="ou"), tmp_path / "a") as straight:
        rows_a = straight.train(progress=False)
        weights_a = _weights(straight)
    with TD3Trainer(pendulum(iterations=2, noise="ou"), tmp_path / "b") as first:
        first.train(progress=False)
    assert [p.name for p in (tmp_path / "b").glob("buffer-*")] == ["buffer-2"]
    with TD3Trainer(pendulum(iterations=4, noise="ou"), tmp_path / "b", resume=True) as resumed:
        assert resumed.iteration == 2 and len(resumed.buffer) == 80 and not resumed.workers_started
        rows_b = resumed.train(progress=False)
        weights_b = _weights(resumed)
    assert rows_a[-1]["updates"] > 0
    for key in ("episode_return", "loss_qvalue", "q", "loss_actor", "buffer", "updates"):
        assert [r[key] for r in rows_a[2:]] == [r[key] for r in rows_b], key
    for k, v in weights_a.items():
        assert torch.equal(v, weights_b[k]), k
    with (tmp_path / "b" / PROGRESS).open() as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [1, 2, 3, 4]
    with pytest.raises(ValueError, match=r"other settings \(td3.gamma: 0.99 in the run, 0.9 asked"):
        TD3Trainer(pendulum(iterations=4, noise="ou", gamma=0.9), tmp_path / "b", resume=True)


def test_td3_bc_pulls_the_actor_towards_the_base_controller(tmp_path):
    """bc_weight α: the actor loss is −α Q / mean|Q| + mean((a / σ)²); a small α keeps the actions near 0."""
    runs = {}
    for alpha in (0.0, 0.01):
        with TD3Trainer(pendulum(iterations=3, bc_weight=alpha, updates_per_frame=2.0), tmp_path / str(alpha)) as t:
            rows = t.train(progress=False)
            batch = t.prepare(t.buffer.sample())
            runs[alpha] = float(t.actor(batch.select("observation_norm"))["action"].abs().mean())
        assert np.isnan(rows[-1]["loss_bc"]) == (alpha == 0.0)
    assert runs[0.01] < 0.5 * runs[0.0], runs


def test_cli_trains_td3_and_the_checkpoint_is_a_policy(tmp_path, monkeypatch, capsys):
    """``hoi train dgrasp --algo td3``: its flags in --help, a tiny run writes progress.csv and a
    checkpoint that load_policy (and so hoi eval dgrasp) reads; handover algorithms are refused."""
    monkeypatch.setenv("COLUMNS", "2000")
    with pytest.raises(SystemExit):
        parser("td3").parse_args(["train", "dgrasp", "--algo", "td3", "--help"])
    text = capsys.readouterr().out
    assert "--td3.bc-weight" in text and "--td3.noise " in text and "--preset {residual}" in text and "--ppo." not in text
    run = tmp_path / "run"
    main(["train", "dgrasp", "--algo", "td3", "--run-dir", str(run), "--iterations", "1", "--quiet",
          "--env.objects", *MUG, "--env.max-episode-steps", "8", "--steps-per-env", "8", "--envs-per-worker", "2",
          "--workers", "1", "--eval-every", "0", "--td3.hidden", "16", "16", "--td3.batch-size", "8",
          "--td3.learning-starts", "8", "--td3.buffer-size", "64"])
    with (run / PROGRESS).open() as f:
        (row,) = list(csv.DictReader(f))
    assert int(row["frames"]) == 16 and int(row["updates"]) == 4 and np.isfinite(float(row["loss_qvalue"]))
    policy = load_policy(run / CHECKPOINT)
    assert policy.algorithm == "td3" and policy.task == "dgrasp" and policy.config.td3.hidden == (16, 16)
    assert evaluate.policy_row(policy) == evaluate.TD3_ROW  # its eval table says what trained it
    action = policy.act(np.zeros(policy.obs_dim, np.float32))
    assert action.shape == (51,) and np.abs(action).max() <= 1.0
    exported = load_policy(export_policy(run / CHECKPOINT, tmp_path / "policy.pt"))
    np.testing.assert_array_equal(exported.act(np.ones(policy.obs_dim, np.float32)),
                                  policy.act(np.ones(policy.obs_dim, np.float32)))
    with pytest.raises(SystemExit, match="--algo td3bc does not train dgrasp; its algorithms: ppo, td3"):
        main(["train", "dgrasp", "--algo", "td3bc", "--run-dir", str(tmp_path / "x")])
