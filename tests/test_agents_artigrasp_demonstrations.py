"""``ppo.demos scripted`` for ArtiGrasp's one-hand curriculum stages (issue 16): the D-Grasp-adapted
controller's succeeding episodes of the stage env as demonstrations (one code path with D-Grasp's),
the config's checks, the warm start end to end through the CLI, stage 3 started from warm-started
stage runs, and their evaluation in their own env settings."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest
import torch

from hoi_agents import demonstrations
from hoi_agents.artigrasp_config import ArtiGraspRun, ArtiGraspTask
from hoi_agents.artigrasp_policy import learned_method
from hoi_agents.cli import main
from hoi_agents.config import PPOConfig
from hoi_agents.mappo import MAPPOTrainer
from hoi_agents.models import OBS
from hoi_agents.run_folder import CHECKPOINT
from hoi_gym.artigrasp_controllers import SCRIPTED_ENV, UNIT_SCALE
from hoi_gym.envs.artigrasp_hand import stage_references

OBJECT = "arctic/ketchup"
ENV = ArtiGraspTask(objects=(OBJECT,), **SCRIPTED_ENV)
TURNING = dataclasses.replace(ENV, articulation_prob=1.0)  # articulation episodes only (its references come first)
DEMOS = PPOConfig(hidden=(16, 16), demos="scripted", demo_seeds=1, bc_pretrain=2)
# a tiny run: one object (8 references a hand), short batches (the demonstrations' episodes are whole: 300 steps)
FLAGS = ["--env.objects", OBJECT, "--env.action-bound", "100", "--env.wrist-guidance", "false", "--steps-per-env", "8",
         "--envs-per-worker", "1", "--workers", "1", "--ppo.hidden", "16", "16", "--quiet"]
WARM = ["--ppo.demos", "scripted", "--ppo.demo-seeds", "1", "--ppo.bc-pretrain", "2", "--iterations", "0"]


def hand_episodes(stage: int = 1, env: ArtiGraspTask = ENV, count: int | None = None) -> demonstrations.HandEpisodes:
    """The stage's demonstration episodes on ``env`` (its first ``count`` references: an env of their
    kinds only runs them), as the trainer makes them."""
    kwargs = {"stage": stage, **env.env_options()}
    return demonstrations.HandEpisodes(stage_references(**kwargs)[:count], kwargs)


def tiny(stage: int, **ppo) -> ArtiGraspRun:
    return ArtiGraspRun(env=ENV, ppo=dataclasses.replace(DEMOS, **ppo), stage=stage, iterations=0, steps_per_env=8,
                        envs_per_worker=1, workers=1, checkpoint_every=1)


@pytest.fixture(scope="module")
def warm_runs(tmp_path_factory):
    """Warm-started stage-1 (right hand) and stage-2 (left hand) runs of the CLI: iteration 0 alone."""
    root = tmp_path_factory.mktemp("warm")
    for stage in (1, 2):
        main(["train", "artigrasp", "--stage", str(stage), "--run-dir", str(root / f"s{stage}"), *WARM, *FLAGS])
    return root / "s1", root / "s2"


def test_demonstrations_are_the_succeeding_episodes_of_the_d_grasp_adapted_controller():
    episodes = hand_episodes()
    demos = demonstrations.scripted_demonstrations(episodes, 1)
    n = len(episodes.references)
    assert {r.kind for r in episodes.references} == {"grasp", "articulate"} and demos["episodes"] == n
    assert 0 < demos["held"] < n  # on ketchup the controller fails some references: those are left out
    assert demos["obs"].shape == (demos["held"] * ENV.episode_steps, 276) and demos["action"].shape[1:] == (51,)
    assert demos["obs"].dtype == demos["action"].dtype == np.float32
    assert np.abs(demos["action"]).max() <= SCRIPTED_ENV["action_bound"]
    again = demonstrations.scripted_demonstrations(episodes, 1)  # the same seeds: the same pairs
    assert all(np.array_equal(demos[k], again[k]) for k in ("obs", "action", "held"))


def test_a_setting_the_controller_fails_in_has_nothing_to_imitate():
    """Grasp episodes cut at 5 steps: no grasp yet. (An articulation episode can succeed by then: ω̄
    drawn within 0.5 rad of the start angle.)"""
    with pytest.raises(ValueError, match=r"the controller succeeded in none of 1 x 2 episodes .* nothing to imitate"):
        grasping = dataclasses.replace(ENV, articulation_prob=0.0, episode_steps=5)
        demonstrations.scripted_demonstrations(hand_episodes(env=grasping, count=2), 1)


def test_the_source_key_changes_with_references_seeds_and_env_settings():
    key = demonstrations.source_key
    episodes = hand_episodes()
    assert key(episodes, 1) == key(hand_episodes(), 1)
    others = [key(hand_episodes(count=2), 1), key(episodes, 2), key(hand_episodes(2), 1),
              key(hand_episodes(env=dataclasses.replace(ENV, angle_range=(0.5, 0.6))), 1),
              key(hand_episodes(env=dataclasses.replace(ENV, action_bound=1.0, action_scale=UNIT_SCALE)), 1)]
    assert len({key(episodes, 1), *others}) == 6


def test_demonstrations_made_before_the_action_scale_keep_their_key():
    """Files keyed before ``action_scale`` existed were made at its default: a run resumes on them."""
    episodes = hand_episodes()
    before = {k: v for k, v in episodes.env_kwargs.items() if k != "action_scale"}
    assert "action_scale" in episodes.env_kwargs
    assert demonstrations.source_key(episodes, 1) == demonstrations.source_key(
        demonstrations.HandEpisodes(episodes.references, before), 1)


def test_dagger_labels_the_policys_own_states_with_the_controllers_actions():
    still = lambda hand, obs: np.zeros(51, np.float32)  # noqa: E731 - a hand that never moves
    states = demonstrations.dagger_states(still, hand_episodes(env=TURNING, count=1), 1, 1)
    assert states["episodes"] == 1 and states["held"] == 0 and len(states["obs"]) == ENV.episode_steps
    assert np.abs(states["action"]).max() > 1.0  # the controller would have led the joints


@pytest.mark.parametrize("changes, message", [
    (dict(env=ArtiGraspTask(objects=(OBJECT,))),
     r"^ppo.demos scripted records the D-Grasp-adapted controller, which commands PD targets leading the joints "
     r"by up to 0.1 0.05 0.006 \(env.action_bound x env.action_scale\) and aims the wrist itself: pass "
     r"env.wrist_guidance false with env.action_bound 100.0, or with env.action_bound 1 env.action_scale 0.1 0.05 "
     r"0.015 \(the run's: env.wrist_guidance true, env.action_bound 1.0, env.action_scale 0.001 0.01 0.015\)$"),
    (dict(env=dataclasses.replace(ENV, wrist_guidance=True)), r"aims the wrist itself: pass env.wrist_guidance false with"),
    (dict(env=dataclasses.replace(ENV, action_bound=1.0, action_scale=(0.1, 0.05, 0.005))),
     r"by up to 0.1 0.05 0.006 .*the run's: .*env.action_scale 0.1 0.05 0.005\)$"),
    (dict(stage=3), r"ppo.demos applies to stages 1-2 \(one hand\): stage 3's hands start from their warm-started "
                    r"stage runs"),
    (dict(env=dataclasses.replace(ENV, episode_steps=None)),
     r"^env.episode_steps must be at least 200 with ppo.demos scripted \(the controller's grasp and turn take 200 "
     r"steps; the run's: None\)$"),
    (dict(env=dataclasses.replace(ENV, episode_steps=199)), r"at least 200 .* the run's: 199\)$"),
    (dict(env=dataclasses.replace(ENV, episode_steps=99, articulation_prob=0.0)),
     r"at least 100 with ppo.demos scripted \(the controller's grasp takes 100 steps"),
])
def test_demonstrations_need_the_controllers_env_settings_and_a_one_hand_stage(changes, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(tiny(1), **changes).validate()


def test_demonstrations_run_at_the_unit_scale():
    dataclasses.replace(tiny(1), env=dataclasses.replace(ENV, action_bound=1.0, action_scale=UNIT_SCALE)).validate()


def test_iterations_0_needs_demonstrations():
    with pytest.raises(ValueError, match=r"iterations must be positive \(0, the warm start alone, needs ppo.demos"):
        dataclasses.replace(tiny(1), ppo=PPOConfig()).validate()


@pytest.fixture
def no_episodes(monkeypatch):
    """Running a demonstration episode at all fails the test: the checks must come first."""
    def ran(*a, **k):
        raise AssertionError("a demonstration episode ran")
    monkeypatch.setattr(demonstrations.HandEpisodes, "run", ran)


def test_cli_bad_settings_are_one_line_before_any_episode(tmp_path, no_episodes):
    for argv, message in (
            (["--stage", "1", "--env.objects", OBJECT], "hoi: error: --ppo.demos scripted records the D-Grasp-adapted "
             "controller, which commands PD targets leading the joints by up to 0.1 0.05 0.006 (--env.action-bound x "
             "--env.action-scale) and aims the wrist itself: pass --env.wrist-guidance false with --env.action-bound "
             "100.0, or with --env.action-bound 1 --env.action-scale 0.1 0.05 0.015 (the run's: --env.wrist-guidance "
             "true, --env.action-bound 1.0, --env.action-scale 0.001 0.01 0.015)"),
            (["--stage", "3", *FLAGS[:6]], "hoi: error: --ppo.demos applies to stages 1-2 (one hand)")):
        with pytest.raises(SystemExit) as info:
            main(["train", "artigrasp", "--run-dir", str(tmp_path / "run"), *WARM, *argv])
        assert str(info.value.code) == message or str(info.value.code).startswith(message), info.value.code
        assert "\n" not in str(info.value.code)
    assert not (tmp_path / "run").exists()


def _bc_error(trainer: MAPPOTrainer) -> float:
    """Mean squared error of the trainer's mean action on all its demonstrations."""
    with torch.no_grad():
        return float(trainer._bc_loss(trainer._normalized_demos(), torch.arange(len(trainer.demos[OBS]))))


def test_the_warm_start_fits_the_demonstrations(tmp_path):
    errors = {}
    for epochs in (0, 20):
        cfg = dataclasses.replace(tiny(1, bc_pretrain=epochs, lr=3e-3), iterations=1)
        with MAPPOTrainer(cfg, tmp_path / str(epochs)) as trainer:  # made: the warm start, saved as iteration 0
            errors[epochs] = _bc_error(trainer)
            assert trainer.iteration == 0 and (tmp_path / str(epochs) / CHECKPOINT).is_file()
    assert errors[20] < 0.5 * errors[0]


def test_dagger_rounds_run_the_warm_start_in_the_stage_env(tmp_path):
    with MAPPOTrainer(tiny(1, demo_dagger=1), tmp_path) as trainer:
        scripted = len(demonstrations.load_or_make(tmp_path, hand_episodes(), 1, resume=True)["obs"])
        with np.load(tmp_path / demonstrations.DAGGER_FILE) as f:
            added = len(f["obs"])
        assert added == len(hand_episodes().references) * ENV.episode_steps  # every step, succeeding or not
        assert len(trainer.demos[OBS]) == scripted + added


def test_cli_warm_start_then_resume_reuses_the_demonstrations(tmp_path, warm_runs, no_episodes, capsys):
    run = tmp_path / "s1"
    shutil.copytree(warm_runs[0], run)
    state = torch.load(run / CHECKPOINT, weights_only=False)
    assert state["iteration"] == 0 and state["config"]["ppo"]["demos"] == "scripted" and state["warm_start_s"] > 0
    made = (run / demonstrations.FILE).stat().st_mtime_ns
    # no demonstration episode runs (nor the success evaluation's, which runs HandEpisodes.run too)
    main(["train", "artigrasp", "--run-dir", str(run), "--resume", "--iterations", "1", "--eval-every", "0", "--quiet"])
    assert "trained to iteration 1" in capsys.readouterr().out
    assert (run / demonstrations.FILE).stat().st_mtime_ns == made
    row = (run / "progress.csv").read_text().splitlines()
    assert len(row) == 2 and "loss_bc" in row[0]
    method, _ = learned_method(right=run, left=warm_runs[1])  # one hand trained on, one a warm start alone
    frames = torch.load(run / CHECKPOINT, weights_only=False)["frames"]
    assert frames > 0 and method.name == f"ours (stages 1+2, {frames} frames+BC warm start)"


def test_stage_3_starts_from_warm_started_stage_runs_and_they_evaluate_in_their_settings(tmp_path, warm_runs):
    right, left = warm_runs
    cfg = ArtiGraspRun(env=dataclasses.replace(ENV, episode_steps=8), ppo=PPOConfig(hidden=(16, 16)), stage=3,
                       iterations=1, steps_per_env=8, envs_per_worker=1, workers=1, init_right=str(right),
                       init_left=str(left))
    with MAPPOTrainer(cfg, tmp_path / "s3") as trainer:
        (row,) = trainer.train(progress=False)
        assert np.isfinite(row["loss_objective"])
    method, _ = learned_method(right=right, left=left)
    assert {k: method.env_kwargs[k] for k in SCRIPTED_ENV} == SCRIPTED_ENV
    assert method.name == "ours (stages 1+2, BC warm start)"
    out = tmp_path / "table"
    main(["eval", "artigrasp", "--policy-right", str(right), "--policy-left", str(left), "--objects", OBJECT,
          "--tasks", "articulation", "--targets", "0.5", "--out", str(out)])
    result = json.loads(out.with_suffix(".json").read_text())
    assert {k: result["meta"]["env_kwargs"][method.name][k] for k in SCRIPTED_ENV} == SCRIPTED_ENV
    assert result["results"][method.name]["articulation"]["n"] == 4  # 2 test references a hand, one target


def test_saved_stage_runs_evaluate_as_their_runs(tmp_path, warm_runs):
    """``policy.save_run``'s folders (what git keeps) stand in for the runs: same row, settings, actions."""
    from hoi_agents.policy import save_run

    saved = [save_run(run, tmp_path / run.name) for run in warm_runs]
    assert not any((folder / CHECKPOINT).exists() for folder in saved)
    (method, _), (from_saved, info) = learned_method(*(None, *warm_runs)), learned_method(None, *saved)
    assert from_saved.name == method.name and from_saved.env_kwargs == method.env_kwargs
    assert info["--policy-right"]["path"] == str(saved[0])
    obs = np.random.default_rng(0).normal(size=(4, 276)).astype(np.float32)
    for agent, hand in method.policies.items():
        np.testing.assert_array_equal(from_saved.policies[agent].act(obs), hand.act(obs))
    cfg = ArtiGraspRun(env=dataclasses.replace(ENV, episode_steps=8), ppo=PPOConfig(hidden=(16, 16)), stage=3,
                       iterations=1, steps_per_env=8, envs_per_worker=1, workers=1, init_right=str(saved[0]),
                       init_left=str(saved[1]))
    with MAPPOTrainer(cfg, tmp_path / "s3") as trainer:  # stage 3 starts from the saved folders too
        (row,) = trainer.train(progress=False)
        assert np.isfinite(row["loss_objective"])
    with pytest.raises(ValueError, match=r"no checkpoint.pt \(a run\) or policy.pt \(a saved run\) in"):
        learned_method(None, tmp_path, saved[1])
