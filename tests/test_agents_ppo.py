"""hoi_agents PPO: the pieces (normalizer, LR schedule, config round trip), a short end-to-end run,
checkpoint resume equality, and policy export / loading."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import shutil
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch

from hoi_agents import checkpoint, evaluate
from hoi_gym import evaluation as hoi_evaluation
from hoi_agents.config import PRESETS, DGraspTask, PPOConfig, TrainConfig, from_dict, to_dict
from hoi_agents.envs import make_env
from hoi_agents.models import RunningNorm, make_agent
from hoi_agents.policy import export_policy, load_policy, save_run
from hoi_agents.ppo import PPOTrainer, adapt_lr
from hoi_agents.run_folder import CHECKPOINT, POLICY, PROGRESS, training_cost

MUG = ("ycb/025_mug",)
OLDER_POLICY = Path(__file__).parent / "data" / "policy_before_tasks.pt"  # the bundled policy of sessions 1-14


def tiny(workers: int = 1, iterations: int = 2, **kw) -> TrainConfig:
    env = DGraspTask(objects=MUG, max_episode_steps=12)
    return TrainConfig(env=env, iterations=iterations, steps_per_env=12, envs_per_worker=2, workers=workers,
                       checkpoint_every=1, **{"eval_every": 0, **kw})


def test_running_norm_matches_batch_statistics():
    rng = np.random.default_rng(0)
    a, b = rng.normal(3.0, 2.0, (50, 4)), rng.normal(-1.0, 0.5, (70, 4))
    norm = RunningNorm(4)
    norm.update(torch.tensor(a, dtype=torch.float32))
    norm.update(torch.tensor(b, dtype=torch.float32))
    both = np.concatenate([a, b])
    np.testing.assert_allclose(norm.mean.numpy(), both.mean(0), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(norm.var.numpy(), both.var(0), rtol=1e-4)
    z = norm(torch.tensor(both, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-4)
    assert float(norm(torch.full((1, 4), 1e9)).max()) == norm.clip  # clipped


def test_adaptive_kl_schedule():
    assert adapt_lr(1e-3, 0.05, 0.01) == pytest.approx(1e-3 / 1.2)
    assert adapt_lr(1e-3, 0.001, 0.01) == pytest.approx(1.2e-3)
    assert adapt_lr(1e-3, 0.01, 0.01) == 1e-3
    assert adapt_lr(1e-3, 0.0, 0.01) == 1e-3  # no information, no change
    assert adapt_lr(1e-5, 1.0, 0.01) == 1e-5 and adapt_lr(1e-2, 0.0001, 0.01) == 1e-2  # bounds


def test_agent_defaults_follow_the_reference():
    norm, actor, critic = make_agent(279, 51, PPOConfig())
    linears = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)]
    assert [l.out_features for l in linears] == [128, 128, 51]
    assert any(isinstance(m, torch.nn.LeakyReLU) for m in actor.modules())
    w = linears[0].weight.detach()
    gram = w @ w.T / 2.0  # orthogonal rows with gain sqrt(2)
    np.testing.assert_allclose(gram.numpy(), np.eye(128), atol=1e-4)
    from tensordict import TensorDict
    td = actor(TensorDict({"observation_norm": torch.zeros(3, 279)}, [3]))
    np.testing.assert_allclose(td["scale"].detach().numpy(), 1.0, atol=1e-6)  # std init 1.0
    with torch.no_grad():
        for p in actor.parameters():
            if p.ndim == 1 and p.shape[0] == 51:
                p.fill_(-10.0)  # push the log-std far down: the floor holds
    td = actor(TensorDict({"observation_norm": torch.zeros(1, 279)}, [1]))
    assert float(td["scale"].detach().min()) == pytest.approx(0.2, rel=1e-5)


def test_config_round_trip_and_unknown_keys():
    cfg = tiny()
    assert from_dict(TrainConfig, to_dict(cfg)) == cfg
    with pytest.raises(ValueError, match="unknown config keys"):
        from_dict(TrainConfig, {**to_dict(cfg), "lr": 1.0})
    assert from_dict(TrainConfig, {**to_dict(cfg), "log_every": 1}) == cfg  # removed field of older checkpoints


def test_configs_of_older_runs_load():
    """Their EnvConfig keys are DGraspTask's fields; a field added later gets the value those runs
    had (start_pose 'open'), every other one its default: the env they trained on."""
    from hoi_gym.envs.dgrasp import DGraspConfig, DGraspEnv
    from hoi_gym.tasks.dgrasp import RewardWeights

    old = {"env": {"side": "left", "collection": "ycb", "split": "train", "objects": [], "features": "raw",
                   "goal_space": False, "contact_reward": True, "wrist_guidance": True, "flat": False,
                   "max_episode_steps": 0},
           "ppo": to_dict(PPOConfig()), "iterations": 3, "log_every": 1}
    cfg = from_dict(TrainConfig, old)
    assert cfg == TrainConfig(env=DGraspTask(side="left", features="raw", goal_space=False, start_pose="open"),
                              iterations=3)
    # what gym.make("HOI/DGrasp-v0") gets: the saved values, the env's defaults, and the id's own episode_steps
    assert cfg.env.env_kwargs() == {**DGraspEnv.config_kwargs(DGraspConfig()), "side": "left", "features": "raw",
                                    "goal_space": False, "start_pose": "open", "episode_steps": None}
    older = load_policy(OLDER_POLICY).config  # saved before start_pose, action_bound, object_inertia existed
    assert older.env.start_pose == "open" and older.env.action_bound == 1.0 and older.ppo.reward_scale == 0.01
    weighted = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, reward_weights=RewardWeights(pose=0.5)))
    assert from_dict(TrainConfig, to_dict(weighted)) == weighted  # nested configs round-trip


def test_every_env_option_reaches_the_env():
    """frame_skip too, which TorchRL's GymEnv would take as its own (repeating each action)."""
    env = make_env(DGraspTask(objects=MUG, frame_skip=10, max_episode_steps=3, start_pose="open"))
    try:
        made = env.base_env._env.unwrapped
        assert (made.frame_skip, made.start_pose, env.base_env.frame_skip) == (10, "open", 1)
        steps = env.rollout(4, break_when_any_done=False)["next", "step_count"].squeeze(-1).tolist()
        assert steps == [1, 2, 3, 1]  # one env step per action; the TimeLimit at 3
    finally:
        env.close()


def test_short_run_end_to_end(tmp_path):
    cfg = tiny(iterations=2)
    cfg.ppo.reward_scale = 0.01
    trainer = PPOTrainer(cfg, tmp_path)
    try:
        rows = trainer.train(progress=False)
    finally:
        trainer.close()
    assert [r["iteration"] for r in rows] == [1, 2] and rows[-1]["frames"] == 2 * 2 * 12
    for r in rows:
        for key in ("loss_objective", "loss_critic", "kl", "lr", "std", "step_reward"):
            assert math.isfinite(r[key]), (key, r[key])
    assert rows[0]["episodes"] == 2 and math.isfinite(rows[0]["episode_return"])
    # logs are unscaled: 12 steps of mean reward make the episode return
    assert rows[0]["episode_return"] == pytest.approx(12 * rows[0]["step_reward"], rel=1e-4)
    assert (tmp_path / CHECKPOINT).is_file() and any((tmp_path / "tb").iterdir())
    with (tmp_path / PROGRESS).open() as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [1, 2]
    with pytest.raises(FileExistsError):  # never overwrite a run by accident
        PPOTrainer(tiny(), tmp_path)
    with pytest.raises(ValueError, match=r"other settings \(workers: 1 in the run, 2 asked, ppo.gamma: 0.996 in the run, 0.9 asked"):
        PPOTrainer(tiny(workers=2, ppo=PPOConfig(gamma=0.9)), tmp_path, resume=True)  # resume changes nothing
    with PPOTrainer(dataclasses.replace(cfg, iterations=5), tmp_path, resume=True) as resumed:  # a longer run may continue
        assert resumed.iteration == 2 and not resumed.workers_started  # no worker before the first batch


def _weights(trainer: PPOTrainer) -> dict:
    return {**{f"a.{k}": v.clone() for k, v in trainer.actor.state_dict().items()},
            **{f"c.{k}": v.clone() for k, v in trainer.critic.state_dict().items()},
            **{f"n.{k}": v.clone() for k, v in trainer.norm.state_dict().items()}}


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_resume_reproduces_the_uninterrupted_run(tmp_path, workers):
    """In-process and two collector processes: 4 iterations straight vs 2 + resume to 4."""
    straight = PPOTrainer(tiny(workers=workers, iterations=4), tmp_path / "a")
    try:
        rows_a = straight.train(progress=False)
        weights_a = _weights(straight)
    finally:
        straight.close()
    first = PPOTrainer(tiny(workers=workers, iterations=2), tmp_path / "b")
    try:
        first.train(progress=False)
    finally:
        first.close()
    resumed = PPOTrainer(tiny(workers=workers, iterations=4), tmp_path / "b", resume=True)
    assert resumed.iteration == 2
    try:
        rows_b = resumed.train(progress=False)
        weights_b = _weights(resumed)
    finally:
        resumed.close()
    for key in ("episode_return", "step_reward", "loss_objective", "loss_critic", "kl", "lr"):
        assert [r[key] for r in rows_a[2:]] == [r[key] for r in rows_b], key
    for k, v in weights_a.items():
        assert torch.equal(v, weights_b[k]), k
    with (tmp_path / "b" / PROGRESS).open() as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [1, 2, 3, 4]


def test_success_is_evaluated_while_training_on_a_fixed_held_out_slice(tmp_path):
    """eval_every: the success of the current policy's mean action on the test slice, through the
    evaluation protocol, in progress.csv (NaN between evaluations); the same as evaluating the
    saved policy afterwards."""
    cfg = tiny(iterations=2, eval_every=2, eval_references=1)
    cfg.env = dataclasses.replace(cfg.env, base_controller="approach_close")
    with PPOTrainer(cfg, tmp_path) as trainer:
        rows = trainer.train(progress=False)
        refs = trainer.evaluation_references()
    assert len(refs) == 1 and {r.object_name for r in refs} == set(MUG)
    test = [r.qpos.tobytes() for r in cfg.env.references("test")]
    assert all(r.qpos.tobytes() in test for r in refs)  # from the held-out split
    assert math.isnan(rows[0]["eval_success"]) and 0.0 <= rows[1]["eval_success"] <= 1.0
    assert load_policy(tmp_path / CHECKPOINT).env_kwargs["base_controller"] == "approach_close"  # acts as trained
    # hoi eval dgrasp on the same (first) test reference: the policy's row is the in-training figure,
    # and --baselines adds the scripted controller's row, run without a base controller under it
    table = evaluate.evaluate_dgrasp(tmp_path / CHECKPOINT, splits=("test",), baselines=True, limit=1,
                                     out=tmp_path / "table")
    results = json.loads(table.with_suffix(".json").read_text())["results"]
    assert set(results) == {evaluate.POLICY_ROW, "Label+PD", "Label+IK", evaluate.SCRIPTED_ROW}
    assert results[evaluate.POLICY_ROW]["test"]["success"] == rows[1]["eval_success"]
    scripted = hoi_evaluation.evaluate(hoi_evaluation.ApproachClosePolicy(), refs, seed=0)
    assert results[evaluate.SCRIPTED_ROW]["test"]["success"] == scripted[0]["success"]


def test_stratified_batches_put_every_label_in_the_same_number_of_envs():
    task = DGraspTask(objects=MUG, stratified=True)
    refs = task.references("train")
    held = [task.env_kwargs(i)["references"] for i in range(2 * len(refs))]
    assert [h[0].qpos.tobytes() for h in held] == [r.qpos.tobytes() for r in refs] * 2 and {len(h) for h in held} == {1}
    assert len(task.env_kwargs()["references"]) == len(refs)  # the probe env of a run: every label
    TrainConfig(env=task, workers=2, envs_per_worker=len(refs)).validate()
    with pytest.raises(ValueError, match=rf"must be a multiple of the {len(refs)} labels, e.g. envs_per_worker"):
        TrainConfig(env=task, workers=1, envs_per_worker=len(refs) + 1).validate()


def test_eval_seeds_repeat_the_slice_from_other_reset_noise(tmp_path, monkeypatch):
    """eval_seeds K: the slice evaluated K times, repeat r of reference i seeded r · n + i."""
    import hoi_gym.evaluation

    calls = []
    monkeypatch.setattr(hoi_gym.evaluation, "evaluate", lambda policy, refs, seed, **kw: calls.append((refs, seed)) or
                        [{"success": float(i % 2)} for i in range(len(refs))])
    with PPOTrainer(tiny(iterations=1, eval_every=1, eval_references=2, eval_seeds=3), tmp_path) as trainer:
        slice_ = trainer.evaluation_references()
        assert trainer.evaluate_success() == 0.5
    (refs, seed), = calls
    assert seed == 0 and [r.qpos.tobytes() for r in refs] == [r.qpos.tobytes() for r in slice_] * 3
    with pytest.raises(ValueError, match="eval_seeds must be positive"):
        tiny(eval_seeds=0).validate()


def test_label_noise_trains_and_evaluates_on_the_baselines_perturbed_labels():
    """--env.label-noise s: reference i of a split is perturb(ref, s, seed=i), as
    scripts/evaluate_baselines.py --perturb s has it, before the object selection; the env gets them."""
    from hoi_gym.grasps import load_reference_set, perturb

    full = load_reference_set("ycb", "right", "test")
    noisy = DGraspTask(label_noise=1.0)
    refs = noisy.references("test")
    for i in (0, len(full) - 1):
        expected = perturb(full[i], 1.0, seed=i)
        np.testing.assert_array_equal(refs[i].qpos, expected.qpos)
        assert np.abs(refs[i].qpos - full[i].qpos).max() > 0.01 and np.array_equal(refs[i].start_qpos, full[i].start_qpos)
    mug = DGraspTask(objects=MUG, label_noise=1.0).references("test")
    assert [r.qpos.tobytes() for r in mug] == [r.qpos.tobytes() for r in refs if r.object_name in MUG]
    assert [r.qpos.tobytes() for r in DGraspTask(label_noise=1.0, split="test").env_kwargs()["references"]] == \
        [r.qpos.tobytes() for r in refs]
    assert "references" not in DGraspTask().env_kwargs()  # no noise: the env's own bundled set
    with pytest.raises(ValueError, match=r"env.label_noise must be in \[0.0, 10.0\], got -1.0"):
        TrainConfig(env=DGraspTask(label_noise=-1.0)).validate()


def test_the_recipe_presets():
    """--preset residual: residual actions on the scripted controller, the success protocol's
    episode whole in each batch, a small std; --preset reference: stratified batches."""
    residual = PRESETS["residual"](TrainConfig())
    residual.validate()
    assert residual.env.env_id() == "HOI/DGraspMotion-v0" and residual.env.goal_range == "hold"
    assert residual.steps_per_env == gymnasium.spec("HOI/DGraspMotion-v0").max_episode_steps == 234
    assert residual.env.base_controller == "approach_close" and residual.ppo.init_std < TrainConfig().ppo.init_std
    with pytest.raises(ValueError, match="episode_steps is not an option of HOI/DGraspMotion-v0"):
        dataclasses.replace(residual.env, episode_steps=10).validate()
    with pytest.raises(ValueError, match="goal_range is not an option of HOI/DGrasp-v0"):
        DGraspTask(goal_range="hold").validate()
    reference = PRESETS["reference"](TrainConfig(env=DGraspTask(objects=MUG)))
    assert reference.env.stratified and dataclasses.replace(reference, env=DGraspTask(objects=MUG)) == \
        TrainConfig(env=DGraspTask(objects=MUG))  # nothing else changes


def test_checkpoint_errors_are_clear(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        PPOTrainer(tiny(), tmp_path / "missing", resume=True)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable"):
        PPOTrainer(tiny(), bad, resume=True)
    assert (bad / CHECKPOINT).read_bytes() == b"not a checkpoint"  # left as it was


def test_checkpoints_record_their_task_and_older_ones_load_as_dgrasp(tmp_path):
    """A run's checkpoint and its exported policy name the registry task (``hoi train <task>``);
    checkpoints saved before they did (the policy bundled until session 15) load as "dgrasp"; ``hoi eval dgrasp``
    refuses a policy of another task."""
    trainer = PPOTrainer(tiny(), tmp_path / "run")
    try:
        saved = trainer.save()
    finally:
        trainer.close()
    assert torch.load(saved, weights_only=True)["task"] == "dgrasp"  # in the file, not only a default
    policy_file = export_policy(saved, tmp_path / "policy.pt")
    assert torch.load(policy_file, weights_only=True)["task"] == "dgrasp" and load_policy(policy_file).task == "dgrasp"
    older = torch.load(OLDER_POLICY, weights_only=True)
    assert "task" not in older and load_policy(OLDER_POLICY).task == "dgrasp"
    checkpoint.save_atomic({**older, "task": "artigrasp"}, tmp_path / "other.pt")
    assert load_policy(tmp_path / "other.pt").task == "artigrasp"
    with pytest.raises(ValueError, match="was trained on task 'artigrasp'"):
        evaluate.prepare(tmp_path / "other.pt", out=tmp_path / "out")


def test_eval_on_a_references_file_of_objects_the_policy_never_saw(tmp_path):
    """``--references FILE``: the policy (trained on the mug) is evaluated on the file's references of
    its hand, here a banana's; a file without them, or no file, fails before any episode."""
    from hoi_gym.grasps import load_reference_set, save_references

    with PPOTrainer(tiny(iterations=1), tmp_path / "run") as trainer:
        trainer.train(progress=False)
    policy_file = tmp_path / "run" / CHECKPOINT
    banana = next(r for r in load_reference_set("ycb", "right", "test") if r.object_name == "ycb/011_banana")
    left = load_reference_set("ycb", "left", "test")[0]
    save_references(tmp_path / "unseen.npz", [banana, left], splits=["test", "train"])
    evaluate.evaluate_dgrasp(policy_file, splits=("test",), limit=1, out=tmp_path / "ycb_table")  # its own collection
    table = evaluate.evaluate_dgrasp(policy_file, splits=("test",), out=tmp_path / "table",
                                     references=tmp_path / "unseen.npz")
    saved = json.loads(table.with_suffix(".json").read_text())
    policy = load_policy(policy_file)
    expected = hoi_evaluation.summarize(hoi_evaluation.evaluate(policy, [banana], seed=0, **policy.env_kwargs))
    assert saved["results"][evaluate.POLICY_ROW]["test"] == pytest.approx(expected, nan_ok=True)
    assert saved["meta"]["references"] == str(tmp_path / "unseen.npz")
    with pytest.raises(ValueError, match="holds no train references of the right hand"):
        evaluate.prepare(policy_file, splits=("train",), out=tmp_path / "x", references=tmp_path / "unseen.npz")
    with pytest.raises(FileNotFoundError, match="--references: no references file"):
        evaluate.prepare(policy_file, out=tmp_path / "x", references=tmp_path / "missing.npz")
    arctic = Path(evaluate.__file__).parents[1] / "hoi_gym" / "grasps" / "data" / "arctic_right.npz"
    with pytest.raises(ValueError, match="on a part of 'arctic/.*' \\(articulated\\)"):
        evaluate.prepare(policy_file, out=tmp_path / "x", references=arctic)
    with pytest.raises(ValueError, match="was measured on its policy collection, not on --references"):
        evaluate.prepare(policy_file, splits=("test",), out=tmp_path / "x", references=tmp_path / "unseen.npz",
                         compare=table.with_name("ycb_table.json"))
    assert evaluate.prepare(policy_file, splits=("test",), out=tmp_path / "x", references=tmp_path / "unseen.npz",
                            compare=table.with_suffix(".json"))[1] is not None  # made on the same file


def test_exported_policy_acts_like_the_trainer(tmp_path):
    cfg = tiny(iterations=1)
    cfg.env = dataclasses.replace(cfg.env, action_bound=5.0)
    trainer = PPOTrainer(cfg, tmp_path / "run")
    try:
        assert float(trainer.collector.env.action_spec.space.high.max()) == 5.0
        trainer.train(progress=False)
    finally:
        trainer.close()
    out = export_policy(tmp_path / "run" / CHECKPOINT, tmp_path / "policy.pt", meta={"note": "test"})
    policy = load_policy(out)
    assert policy.meta == {"note": "test"} and policy.config.env.objects == MUG
    # evaluation builds its env with the training's observation and action settings
    assert policy.env_kwargs == dict(features="dgrasp", goal_space=True, wrist_guidance=True, action_bound=5.0,
                                     base_controller="none",
                                     object_inertia="real", frame_skip=13)
    obs = np.random.default_rng(0).normal(size=(5, 279)).astype(np.float32) * 3
    from tensordict import TensorDict
    with torch.no_grad():
        expected = trainer.policy(TensorDict({"observation": torch.from_numpy(obs)}, [5]))["loc"].numpy()
    np.testing.assert_allclose(policy.act(obs), expected, rtol=1e-6)
    with pytest.raises(ValueError, match="features"):
        policy.act(np.zeros(138))


def test_a_saved_run_holds_the_policy_and_the_cost_of_its_run(tmp_path):
    trainer = PPOTrainer(tiny(iterations=2), tmp_path / "run")
    try:
        trainer.train(progress=False)
    finally:
        trainer.close()
    with pytest.raises(FileNotFoundError, match="checkpoint.pt is missing"):
        save_run(tmp_path / "nothing", tmp_path / "bad")
    (tmp_path / "no_record").mkdir()
    shutil.copy2(tmp_path / "run" / CHECKPOINT, tmp_path / "no_record" / CHECKPOINT)
    with pytest.raises(FileNotFoundError, match="progress.csv is missing"):
        save_run(tmp_path / "no_record", tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
    (tmp_path / "saved").mkdir()
    (tmp_path / "saved" / "config.json").write_text("{}")  # another run's
    saved = save_run(tmp_path / "run", tmp_path / "saved")
    assert sorted(f.name for f in saved.iterdir()) == [POLICY, PROGRESS]  # no config.json: the CLI writes it
    with pytest.raises(FileExistsError, match="holds a training run"):
        save_run(tmp_path / "run", tmp_path / "no_record")
    state = checkpoint.load(saved / POLICY)
    assert training_cost(saved, state) == training_cost(tmp_path / "run") and state["iteration"] == 2
    obs = np.random.default_rng(1).normal(size=(3, 279)).astype(np.float32)
    np.testing.assert_array_equal(load_policy(saved / POLICY).act(obs), load_policy(tmp_path / "run" / CHECKPOINT).act(obs))


@pytest.mark.slow
def test_ppo_learns_a_small_control_task(tmp_path):
    """The trainer with the reference PPO defaults (γ 0.99 for the 200-step task) raises the return
    of Pendulum-v1 by a clear margin within about a minute: the learning machinery works end to end.
    (On HOI/DGrasp-v0 a rise takes far more frames than a test allows: see the bundled policy's curve.)"""
    cfg = TrainConfig(env=DGraspTask(gym_id="Pendulum-v1"), ppo=PPOConfig(reward_scale=0.1, gamma=0.99),
                      iterations=50, steps_per_env=200, envs_per_worker=8, workers=1, checkpoint_every=1000)
    trainer = PPOTrainer(cfg, tmp_path)
    try:
        returns = [r["episode_return"] for r in trainer.train(progress=False)]
    finally:
        trainer.close()
    first, last = np.mean(returns[:5]), np.mean(returns[-5:])
    assert first < -900 and last > first + 400, (first, last)


def test_disk_full_while_checkpointing_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    import errno

    saves = []
    real_save = torch.save

    def save(obj, f, *a, **k):
        saves.append(obj["iteration"])
        if len(saves) > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_save(obj, f, *a, **k)

    monkeypatch.setattr(torch, "save", save)
    with PPOTrainer(tiny(iterations=2), tmp_path) as trainer, pytest.raises(OSError, match="No space left"):
        trainer.train(progress=False)
    assert saves == [1, 2] and trainer.saved_iteration == 1
    monkeypatch.setattr(torch, "save", real_save)
    assert torch.load(tmp_path / CHECKPOINT, weights_only=False)["iteration"] == 1
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_a_failed_save_keeps_the_previous_checkpoint(tmp_path):
    path = checkpoint.save_atomic({"config": {}, "iteration": 1}, tmp_path / CHECKPOINT)

    class Unpicklable:
        def __reduce__(self):
            raise RuntimeError("killed mid-save")

    with pytest.raises(RuntimeError, match="killed mid-save"):
        checkpoint.save_atomic({"config": {}, "iteration": 2, "x": Unpicklable()}, path)
    assert checkpoint.load(path)["iteration"] == 1
    assert [p.name for p in tmp_path.iterdir()] == [CHECKPOINT]  # no temporary file left behind
