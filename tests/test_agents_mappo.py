"""hoi_agents ArtiGrasp PPO (``hoi train artigrasp --stage 1|2|3``): each stage end to end, stage 3
started from the stage-1 and stage-2 runs (weights copied, wrong runs refused), exact resume, the
config's checks, and the CLI (train, plot, bad input)."""

from __future__ import annotations

import csv
import dataclasses
import math

import pytest
import torch
from tensordict import TensorDict

from hoi_agents import checkpoint
from hoi_agents.artigrasp_config import ArtiGraspRun, ArtiGraspTask
from hoi_agents.cli import main
from hoi_agents.config import PPOConfig
from hoi_agents.envs import GROUP
from hoi_agents.artigrasp_success import stage_success
from hoi_agents.mappo import MAPPOTrainer, outcomes
from hoi_agents.models import OBS_NORM, make_agent
from hoi_agents.run_folder import CHECKPOINT, PROGRESS
from hoi_gym.envs.artigrasp_hand import stage_references

STEPS = 8
ENV = ArtiGraspTask(objects=("arctic/ketchup",), episode_steps=STEPS)


def tiny(stage: int, iterations: int = 2, **kw) -> ArtiGraspRun:
    return ArtiGraspRun(env=ENV, ppo=PPOConfig(hidden=(16, 16)), stage=stage, iterations=iterations,
                        steps_per_env=STEPS, envs_per_worker=2, workers=1, checkpoint_every=1, **kw)


def train(cfg: ArtiGraspRun, run_dir, resume: bool = False) -> tuple[list[dict], MAPPOTrainer]:
    with MAPPOTrainer(cfg, run_dir, resume=resume) as trainer:
        return trainer.train(progress=False), trainer


@pytest.fixture(scope="module")
def stage_runs(tmp_path_factory):
    """The stage-1 (right hand) and stage-2 (left hand) runs, 2 iterations each, and their rows."""
    root = tmp_path_factory.mktemp("stages")
    runs = {}
    for stage in (1, 2):
        rows, _ = train(tiny(stage), root / f"s{stage}")
        runs[stage] = (root / f"s{stage}", rows)
    return runs


def _finite(row: dict, keys) -> None:
    for key in keys:
        assert math.isfinite(row[key]), (key, row[key])


PPO_KEYS = ("loss_objective", "loss_critic", "kl", "lr", "std", "step_reward", "episode_return", "success")


def test_stages_1_and_2_train_one_hand_end_to_end(stage_runs):
    for stage, (run, rows) in stage_runs.items():
        assert [r["iteration"] for r in rows] == [1, 2] and rows[-1]["frames"] == 2 * 2 * STEPS
        for row in rows:
            _finite(row, PPO_KEYS)
            assert row["episodes"] == 2 and 0 <= row["success"] <= 1
        assert (run / CHECKPOINT).is_file() and any((run / "tb").iterdir())
        state = torch.load(run / CHECKPOINT, weights_only=True)
        assert state["task"] == "artigrasp" and state["algorithm"] == "mappo" and state["config"]["stage"] == stage
        assert (state["obs_dim"], state["act_dim"]) == (276, 51)


@pytest.mark.parametrize("critic", ["central", "local"])
def test_stage_3_trains_both_hands_with_a_central_or_local_critic(tmp_path, critic):
    rows, trainer = train(tiny(3, critic=critic), tmp_path)
    assert rows[-1]["frames"] == 2 * 2 * STEPS  # env steps, each of both hands
    for row in rows:
        _finite(row, PPO_KEYS + ("episode_return_left_hand", "episode_return_right_hand",
                                 "angle_error", "angle_error_right_hand"))
        assert math.isnan(row["angle_error_left_hand"])  # the left hand grasps (ω̄ 0): no articulation error
        # the mean over the hands of each hand's figures
        assert row["episode_return"] == pytest.approx((row["episode_return_left_hand"]
                                                       + row["episode_return_right_hand"]) / 2, rel=1e-5)
    # independent actors: each hand's MLP its own; the critic sees both observations only when central
    nets, scale = trainer.actor.module[0].module
    assert not nets.share_params and scale.state_independent_scale.shape == (2, 51)
    critic_net = trainer.critic.module
    assert critic_net.centralized == (critic == "central") and not critic_net.share_params
    obs = torch.randn(3, 2, 276)
    td = trainer.critic(TensorDict({(GROUP, OBS_NORM): obs}, [3]))
    changed = obs.clone()
    changed[:, 0] += 1.0  # the left hand's observation changes: the right hand's value only if central
    td2 = trainer.critic(TensorDict({(GROUP, OBS_NORM): changed}, [3]))
    moved = not torch.allclose(td[GROUP, "state_value"][:, 1], td2[GROUP, "state_value"][:, 1])
    assert moved == (critic == "central")


def test_outcomes_of_the_last_steps():
    out = outcomes(torch.tensor([1.0, 0.0, 1.0, 0.0]), torch.tensor([0.1, float("nan"), 0.9, 0.0]),
                   torch.tensor([0.0, 1.0, 1.2, 0.0]))
    assert out["success"] == 0.5 and out["angle_error"] == pytest.approx(0.3)  # NaN (a blow-up) left out
    assert math.isnan(outcomes(torch.ones(2), torch.zeros(2), torch.zeros(2))["angle_error"])


def test_stage_3_starts_each_hand_from_its_stage_run(tmp_path, stage_runs):
    (right_run, _), (left_run, _) = stage_runs[1], stage_runs[2]
    cfg = tiny(3, iterations=1, init_right=str(right_run), init_left=str(left_run / CHECKPOINT))
    trainer = MAPPOTrainer(cfg, tmp_path)
    try:
        nets, scale = trainer.actor.module[0].module
        for agent, run in ((1, right_run), (0, left_run)):  # the group's order: left_hand, right_hand
            state = torch.load(run / CHECKPOINT, weights_only=True)
            norm, actor, _ = make_agent(276, 51, PPOConfig(hidden=(16, 16)))
            norm.load_state_dict(state["norm"])
            actor.load_state_dict(state["actor"])
            net, single_scale = actor.module[0].module
            for key, value in TensorDict.from_module(net).items(True, True):
                assert torch.equal(nets.params[key][agent], value), (agent, key)
            assert torch.equal(scale.state_independent_scale[agent], single_scale.state_independent_scale)
            for name in ("mean", "var", "count"):
                assert torch.equal(getattr(trainer.norm.module, name)[agent], getattr(norm.module, name))
            assert float(norm.module.count) > 0  # the stage run's statistics, not fresh ones
            # the hand acts as its stage policy did, on any observation
            obs = torch.randn(4, 276) * 3
            single = actor(norm(TensorDict({"observation": obs}, [4])))["loc"]
            both = torch.randn(4, 2, 276)
            both[:, agent] = obs
            group = trainer.actor(trainer.norm(TensorDict({(GROUP, "observation"): both}, [4])))[GROUP, "loc"]
            torch.testing.assert_close(group[:, agent], single)
        rows = trainer.train(progress=False)
        _finite(rows[-1], PPO_KEYS)
    finally:
        trainer.close()


def test_stage_3_refuses_runs_of_the_wrong_stage_or_network(tmp_path, stage_runs):
    (right_run, _), (left_run, _) = stage_runs[1], stage_runs[2]
    swapped = tiny(3, init_right=str(left_run), init_left=str(right_run))
    with pytest.raises(ValueError, match=r"init_right \(--init-right\): .*s2 is a stage-2 run \(left_hand\); "
                                         r"the right_hand starts from a stage-1 run"):
        MAPPOTrainer(swapped, tmp_path / "a")
    wide = dataclasses.replace(tiny(3, init_right=str(right_run), init_left=str(left_run)), ppo=PPOConfig(hidden=(32,)))
    with pytest.raises(ValueError, match=r"init_right .*ppo.hidden is \(16, 16\) in .*\(32,\) asked"):
        MAPPOTrainer(wide, tmp_path / "b")
    scaled = tiny(3, init_right=str(right_run), init_left=str(left_run))
    scaled = dataclasses.replace(scaled, env=dataclasses.replace(ENV, action_bound=2.0))
    with pytest.raises(ValueError, match=r"env.action_bound is 1.0 in .*2.0 asked"):
        MAPPOTrainer(scaled, tmp_path / "c")
    rescaled = dataclasses.replace(scaled, env=dataclasses.replace(ENV, action_scale=(0.1, 0.05, 0.015)))
    with pytest.raises(ValueError, match=r"env.action_scale is \(0.001, 0.01, 0.015\) in .*\(0.1, 0.05, 0.015\) asked"):
        MAPPOTrainer(rescaled, tmp_path / "c")
    unguided = dataclasses.replace(scaled, env=dataclasses.replace(ENV, wrist_guidance=not ENV.wrist_guidance))
    guided = ENV.wrist_guidance
    with pytest.raises(ValueError, match=rf"env.wrist_guidance is {guided} in .*{not guided} asked"):
        MAPPOTrainer(unguided, tmp_path / "c")
    with pytest.raises(ValueError, match=r"init_left \(--init-left\): no checkpoint at"):
        MAPPOTrainer(tiny(3, init_right=str(right_run), init_left=str(tmp_path / "none")), tmp_path / "d")
    checkpoint.save_atomic({"task": "dgrasp", "config": {}}, tmp_path / "dgrasp.pt")
    with pytest.raises(ValueError, match=r"init_left \(--init-left\): .*dgrasp.pt is not an ArtiGrasp run "
                                         r"\(hoi train artigrasp --stage 2\)"):
        MAPPOTrainer(tiny(3, init_right=str(right_run), init_left=str(tmp_path / "dgrasp.pt")), tmp_path / "e")
    assert not (tmp_path / "a").exists()  # refused before anything was written


def _weights(trainer: MAPPOTrainer) -> dict:
    return {f"{part}.{k}": v.clone() for part in ("actor", "critic", "norm")
            for k, v in getattr(trainer, part).state_dict().items()}


@pytest.mark.parametrize("stage", [1, 3])
def test_resume_reproduces_the_uninterrupted_run(tmp_path, stage):
    """4 iterations straight vs 2, then resumed to 4: the same rows and weights, bit for bit."""
    rows_a, straight = train(tiny(stage, iterations=4), tmp_path / "a")
    train(tiny(stage, iterations=2), tmp_path / "b")
    rows_b, resumed = train(tiny(stage, iterations=4), tmp_path / "b", resume=True)
    assert [r["iteration"] for r in rows_b] == [3, 4]
    for key in ("episode_return", "step_reward", "success", "loss_objective", "loss_critic", "kl", "lr"):
        assert [r[key] for r in rows_a[2:]] == [r[key] for r in rows_b], key
    a, b = _weights(straight), _weights(resumed)
    for k, v in a.items():
        assert torch.equal(v, b[k]), k
    with (tmp_path / "b" / PROGRESS).open() as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [1, 2, 3, 4]
    with pytest.raises(ValueError, match=r"other settings \(.*stage: 1 in the run, 2 asked"
                       if stage == 1 else r"other settings \(.*critic: 'central' in the run, 'local' asked"):
        MAPPOTrainer(tiny(2) if stage == 1 else tiny(3, critic="local"), tmp_path / "b", resume=True)


def test_success_is_evaluated_on_a_held_out_slice_of_the_test_split(tmp_path):
    rows, trainer = train(tiny(1, eval_every=1, eval_references=3), tmp_path / "s1")
    assert [0 <= r["eval_success"] <= 1 for r in rows] == [True, True]
    again = stage_success(ENV, 1, trainer.state_dict(), 3, 1)  # the last weights, the same slice and seeds
    assert again == rows[-1]["eval_success"]
    references = stage_references(stage=1, **dataclasses.replace(ENV, split="test").env_options())
    train_refs = stage_references(stage=1, **ENV.env_options())
    pose = lambda refs: {(tuple(r.wrist_pos), tuple(r.finger_pose)) for r in refs}  # noqa: E731
    assert references and not pose(references) & pose(train_refs)
    rows, _ = train(tiny(3, iterations=1, eval_every=5, eval_references=2), tmp_path / "s3")
    assert 0 <= rows[-1]["eval_success"] <= 1  # the last iteration evaluates too
    rows, _ = train(tiny(1, iterations=1, eval_every=0), tmp_path / "none")
    assert math.isnan(rows[-1]["eval_success"])


@pytest.mark.parametrize("changes, message", [
    (dict(stage=4), r"stage must be 1 \(right hand\), 2 \(left hand\) or 3 \(both hands\), got 4"),
    (dict(stage=1, critic="local"), "critic applies to stage 3 only"),
    (dict(stage=3, critic="shared"), "critic must be central or local"),
    (dict(stage=2, init_right="runs/s1"), "init_right applies to stage 3 only"),
    (dict(stage=3, init_right="runs/s1"), "init_left must come with the right hand's run"),
    (dict(stage=3, env=dataclasses.replace(ENV, articulation_prob=0.2)),
     r"env.articulation_prob is not an option of stage 3's env \(artigrasp_v0.parallel_env\)"),
    (dict(stage=1, env=dataclasses.replace(ENV, fixed_base=True)), "env.fixed_base is not an option of stage 1"),
    (dict(stage=3, env=dataclasses.replace(ENV, right_role="dance")), "right_role"),
    (dict(env=dataclasses.replace(ENV, articulation_prob=2.0)), "env.articulation_prob"),
    (dict(env=dataclasses.replace(ENV, episode_steps=None)), "eval_every needs env.episode_steps"),
    (dict(eval_references=0), "eval_references must be positive"),
])
def test_bad_settings_are_named(changes, message):
    with pytest.raises((ValueError, TypeError), match=message):
        dataclasses.replace(tiny(1), **changes).validate()


def test_cli_trains_stage_3_from_the_stage_runs_and_plots(tmp_path, stage_runs, capsys):
    (right_run, _), (left_run, _) = stage_runs[1], stage_runs[2]
    run = tmp_path / "s3"
    flags = ["--env.objects", "arctic/ketchup", "--env.episode-steps", str(STEPS), "--steps-per-env", str(STEPS),
             "--envs-per-worker", "1", "--workers", "1", "--ppo.hidden", "16", "16", "--quiet"]
    main(["train", "artigrasp", "--stage", "3", "--init-right", str(right_run), "--init-left", str(left_run),
          "--run-dir", str(run), "--iterations", "1", *flags])
    main(["train", "artigrasp", "--run-dir", str(run), "--resume", "--iterations", "2", "--quiet"])
    assert "trained to iteration 2" in capsys.readouterr().out
    state = torch.load(run / CHECKPOINT, weights_only=True)
    assert state["config"]["init_right"] == str(right_run) and state["config"]["critic"] == "central"
    main(["plot", str(run)])
    assert (run / "curves.png").stat().st_size > 10_000


def test_cli_bad_input_is_one_line(tmp_path, stage_runs):
    right_run, _ = stage_runs[1]
    for argv, message in (
            (["--stage", "4"], "hoi: error: --stage must be 1 (right hand), 2 (left hand) or 3 (both hands), got 4"),
            (["--stage", "1", "--critic", "local"], "hoi: error: --critic applies to stage 3 only"),
            (["--stage", "3", "--init-right", str(right_run), "--init-left", str(right_run)],
             f"hoi: error: init_left (--init-left): {right_run} is a stage-1 run (right_hand); the left_hand "
             "starts from a stage-2 run"),
            (["--stage", "3", "--init-right", str(right_run)], "hoi: error: --init-left must come with the right")):
        with pytest.raises(SystemExit) as info:
            main(["train", "artigrasp", "--run-dir", str(tmp_path / "run"), *argv, "--env.objects", "arctic/ketchup",
                  "--ppo.hidden", "16", "16"])
        assert str(info.value.code).startswith(message), info.value.code
    assert not (tmp_path / "run").exists()


def test_the_training_env_steps_as_torchrls_wrapper_with_the_infos_cut_to_what_training_reads():
    import warnings

    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    from hoi_agents.envs import make_parallel_env
    from hoi_agents.mappo import INFO_KEYS

    task = ArtiGraspTask(episode_steps=4)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "PettingZoo in TorchRL is tested using version")
        plain = PettingZooWrapper(task.parallel_env(), return_state=True, group_map={GROUP: ["left_hand", "right_hand"]})
    ours = make_parallel_env(task, info_keys=INFO_KEYS)
    runs = []
    for env in (plain, ours):
        env.set_seed(3)
        torch.manual_seed(0)
        runs.append(env.rollout(6, break_when_any_done=False))  # past an episode's end: a reset inside
    a, b = runs
    assert sorted(b[GROUP, "info"].keys()) == sorted(INFO_KEYS) and len(a[GROUP, "info"].keys()) > len(INFO_KEYS)
    for key in ((GROUP, "observation"), (GROUP, "action"), ("next", GROUP, "reward"), ("next", GROUP, "done"),
                ("next", "state")):
        assert torch.equal(a[key], b[key]), key
    for key in INFO_KEYS:
        assert torch.equal(a["next", GROUP, "info", key], b["next", GROUP, "info", key]), key
    assert ours.base_env.agents == ours.base_env._env.agents and ours.base_env.state().shape == (552,)
