"""PPO's DAPG-style BC term (``PPOConfig.demos``): the scripted controller's held episodes as
demonstrations, kept in the run folder for a resume, pulling the mean action toward theirs."""

from __future__ import annotations

import copy
import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from hoi_agents import demonstrations, evaluate
from hoi_agents.cli import main
from hoi_agents.config import PPOConfig
from hoi_agents.models import OBS
from hoi_agents.policy import BUNDLED, load_policy
from hoi_agents.ppo import PPOTrainer
from hoi_agents.run_folder import training_cost
from hoi_gym.approach_close import ApproachClosePolicy
from hoi_gym.grasps import load_reference_set, save_references
from test_agents_cli import TINY
from test_agents_ppo import tiny

DEMOS = PPOConfig(demos="scripted", demo_seeds=1)
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mug_file(tmp_path_factory):
    """Two train and one test reference of the mug (the scripted controller holds the mug's often)."""
    refs = [r for r in load_reference_set("ycb", "right", "all") if r.object_name == "ycb/025_mug"][:3]
    path = tmp_path_factory.mktemp("refs") / "mug.npz"
    save_references(path, refs, splits=["train", "train", "test"])
    return str(path)


def demo_config(mug_file, **ppo):
    cfg = tiny(iterations=1)
    return dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, objects=(), reference_file=mug_file),
                               ppo=dataclasses.replace(DEMOS, **ppo))


def test_demonstrations_are_the_held_episodes_of_the_scripted_controller(mug_file):
    cfg = demo_config(mug_file)
    episodes = demonstrations.DGraspEpisodes(cfg.env.references("train"), cfg.env.policy_kwargs())
    demos = demonstrations.scripted_demonstrations(episodes, 2)
    assert demos["episodes"] == 4 and 1 <= demos["held"] <= 4
    assert demos["obs"].shape == (len(demos["action"]), 279) and demos["action"].shape[1] == 51
    assert len(demos["action"]) % demos["held"] == 0  # whole episodes of equal length (the protocol's)
    assert np.abs(demos["action"]).max() <= 1.0  # within the action space, as the controller acts
    assert demos["obs"].dtype == demos["action"].dtype == np.float32


def test_the_bc_term_pulls_the_mean_action_toward_the_demonstrations(mug_file, tmp_path):
    """One iteration on the same batch: a heavy BC term leaves the mean action nearer the
    demonstrations' than PPO alone does (both measured with the normalizer the update used: it
    takes the batch's statistics after the update)."""
    errors = {}
    for weight in (0.0, 1000.0):
        with PPOTrainer(demo_config(mug_file, bc_weight=weight, bc_pretrain=0, lr_schedule="fixed", lr=1e-3),
                        tmp_path / str(weight)) as trainer:
            assert (tmp_path / str(weight) / demonstrations.FILE).is_file()
            norm, before = copy.deepcopy(trainer.norm.state_dict()), _bc_error(trainer)
            (row,) = trainer.train(progress=False)
            trainer.norm.load_state_dict(norm)
            errors[weight] = _bc_error(trainer)
            assert np.isfinite(row["loss_bc"])
    assert errors[1000.0] < 0.75 * before and errors[1000.0] < 0.75 * errors[0.0]


def _bc_error(trainer: PPOTrainer) -> float:
    """Mean squared error of the trainer's mean action on all its demonstrations."""
    with torch.no_grad():
        return float(trainer._bc_loss(trainer._normalized_demos(), torch.arange(len(trainer.demos[OBS]))))


def test_a_new_run_starts_from_behaviour_cloning(mug_file, tmp_path):
    """``bc_pretrain`` epochs of the BC term alone bring the mean action onto the demonstrations'."""
    errors = {}
    for epochs in (0, 30):
        with PPOTrainer(demo_config(mug_file, bc_pretrain=epochs), tmp_path / str(epochs)) as trainer:
            errors[epochs] = _bc_error(trainer)
    assert errors[30] < 0.1 * errors[0]


def test_a_resumed_run_keeps_its_demonstrations_and_weights(mug_file, tmp_path, monkeypatch):
    with PPOTrainer(demo_config(mug_file, bc_pretrain=5), tmp_path) as trainer:
        trainer.train(progress=False)
        saved = {k: v.clone() for k, v in trainer.demos.items()}
        weights = {k: v.clone() for k, v in trainer.actor.state_dict().items()}
    monkeypatch.setattr(ApproachClosePolicy, "__call__", lambda *a: pytest.fail("demonstrations regenerated"))
    cfg = dataclasses.replace(demo_config(mug_file, bc_pretrain=5), iterations=2)
    with PPOTrainer(cfg, tmp_path, resume=True) as resumed:  # and not pretrained again
        assert all(torch.equal(saved[k], resumed.demos[k]) for k in saved)
        assert all(torch.equal(v, resumed.actor.state_dict()[k]) for k, v in weights.items())


def test_a_new_run_reuses_demonstrations_made_from_the_same_sources_only(mug_file, tmp_path, monkeypatch):
    cfg = demo_config(mug_file)
    refs, kwargs = cfg.env.references("train"), cfg.env.policy_kwargs()
    episodes = demonstrations.DGraspEpisodes(refs, kwargs)
    made = demonstrations.load_or_make(tmp_path, episodes, 1, resume=False)
    monkeypatch.setattr(demonstrations, "scripted_demonstrations", lambda *a: pytest.fail("regenerated"))
    again = demonstrations.load_or_make(tmp_path, episodes, 1, resume=False)  # e.g. a copy in a new run's folder
    assert made.keys() == again.keys() and all(np.array_equal(made[k], again[k]) for k in made)
    with pytest.raises(ValueError, match="made from other references, seeds or env settings"):
        demonstrations.load_or_make(tmp_path, episodes, 2, resume=True)  # a resume never remakes them
    monkeypatch.setattr(demonstrations, "scripted_demonstrations", lambda *a: {"obs": np.zeros((1, 279))})
    assert demonstrations.load_or_make(tmp_path, episodes, 2, resume=False)["obs"].shape == (1, 279)

    def key(refs, seeds, kwargs):
        return demonstrations.source_key(demonstrations.DGraspEpisodes(refs, kwargs), seeds)
    assert key(refs[:1], 2, kwargs) != key(refs, 2, kwargs) != key(refs, 2, {**kwargs, "features": "raw"})
    assert key(refs, 2, kwargs) != key([dataclasses.replace(refs[0], quality={"pinch": 1.0}), refs[1]], 2, kwargs)


def test_dagger_labels_the_policys_own_states_with_the_controllers_actions(mug_file):
    cfg = demo_config(mug_file)
    episodes = demonstrations.DGraspEpisodes(cfg.env.references("train"), cfg.env.policy_kwargs())
    still = lambda env, obs: np.zeros(51, np.float32)  # noqa: E731 - a policy that never closes the hand
    states = demonstrations.dagger_states(still, episodes, 1, 1)
    assert states["episodes"] == 2 and states["held"] == 0 and len(states["obs"]) == len(states["action"]) > 0
    assert np.abs(states["action"][:, 6:]).max() > 0.1  # the controller would have closed the fingers


def test_dagger_rounds_add_the_policys_states_and_a_resume_keeps_them(mug_file, tmp_path):
    with PPOTrainer(demo_config(mug_file, demo_dagger=1, bc_pretrain=2), tmp_path) as trainer:
        episodes = demonstrations.DGraspEpisodes(trainer.cfg.env.references("train"), trainer.cfg.env.policy_kwargs())
        scripted = len(demonstrations.load_or_make(tmp_path, episodes, 1, resume=True)["obs"])
        with np.load(tmp_path / demonstrations.DAGGER_FILE) as f:
            added = len(f["obs"])
        assert added > 0 and len(trainer.demos[OBS]) == scripted + added
        trainer.train(progress=False)
        used = {k: v.clone() for k, v in trainer.demos.items()}
    cfg = dataclasses.replace(demo_config(mug_file, demo_dagger=1, bc_pretrain=2), iterations=2)
    with PPOTrainer(cfg, tmp_path, resume=True) as resumed:
        assert all(torch.equal(used[k], resumed.demos[k]) for k in used)
    (tmp_path / demonstrations.DAGGER_FILE).unlink()
    with pytest.raises(FileNotFoundError, match="dagger.npz is missing"):
        PPOTrainer(cfg, tmp_path, resume=True)


def test_bc_weight_decays_geometrically():
    assert demonstrations.bc_weight(2.0, 0.5, 0) == 2.0 and demonstrations.bc_weight(2.0, 0.5, 3) == 0.25


@pytest.mark.parametrize("ppo, message", [
    ({"demos": "expert"}, "ppo.demos must be one of none, scripted"),
    ({"demo_seeds": 0}, "ppo.demo_seeds must be positive"),
    ({"bc_weight": -1.0}, "ppo.bc_weight must be 0 or positive"),
    ({"bc_decay": 1.5}, r"ppo.bc_decay must be in \[0, 1\]"),
    ({"bc_pretrain": -1}, "ppo.bc_pretrain must be 0 or positive"),
    ({"demo_dagger": -1}, "ppo.demo_dagger must be 0 or positive"),
])
def test_bad_demonstration_settings_are_refused(ppo, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(tiny(), ppo=PPOConfig(**ppo)).validate()


@pytest.mark.parametrize("env", [{"base_controller": "approach_close"}, {"gym_id": "Pendulum-v1"}])
def test_demonstrations_need_a_d_grasp_env_of_its_own_actions(env):
    cfg = tiny()
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, **env), ppo=DEMOS)
    with pytest.raises(ValueError, match="ppo.demos scripted needs a D-Grasp env of its own actions"):
        cfg.validate()


def test_a_resumed_run_with_demonstrations_reproduces_the_uninterrupted_one(mug_file, tmp_path):
    cfg = demo_config(mug_file, bc_pretrain=2, demo_dagger=1)
    with PPOTrainer(dataclasses.replace(cfg, iterations=2), tmp_path / "a") as straight:
        rows_a = straight.train(progress=False)
        weights_a = {k: v.clone() for k, v in straight.actor.state_dict().items()}
    with PPOTrainer(cfg, tmp_path / "b") as first:
        first.train(progress=False)
    with PPOTrainer(dataclasses.replace(cfg, iterations=2), tmp_path / "b", resume=True) as resumed:
        rows_b = resumed.train(progress=False)
        assert all(torch.equal(v, resumed.actor.state_dict()[k]) for k, v in weights_a.items())
    assert [r["loss_bc"] for r in rows_a[1:]] == [r["loss_bc"] for r in rows_b]


def test_the_warm_start_is_saved_as_iteration_0_and_a_resume_trains_on_from_it(mug_file, tmp_path, monkeypatch):
    cfg = demo_config(mug_file, bc_pretrain=3)
    with PPOTrainer(cfg, tmp_path / "straight") as straight:  # warm start, then one PPO iteration
        straight.train(progress=False)
        weights = {k: v.clone() for k, v in straight.actor.state_dict().items()}
    with PPOTrainer(dataclasses.replace(cfg, iterations=0), tmp_path / "warm") as warm:
        warm_start = {k: v.clone() for k, v in warm.actor.state_dict().items()}
    monkeypatch.setattr(ApproachClosePolicy, "__call__", lambda *a: pytest.fail("demonstrations regenerated"))
    with PPOTrainer(cfg, tmp_path / "warm", resume=True) as resumed:
        assert resumed.iteration == 0 and all(torch.equal(v, resumed.actor.state_dict()[k]) for k, v in warm_start.items())
        resumed.train(progress=False)
        assert all(torch.equal(v, resumed.actor.state_dict()[k]) for k, v in weights.items())


def test_iterations_0_is_the_warm_start_alone_and_needs_demonstrations(mug_file, tmp_path, capsys):
    message = r"iterations must be positive \(0, the warm start alone, needs ppo.demos and ppo.bc_pretrain epochs\)"
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(tiny(), iterations=0).validate()
    with pytest.raises(ValueError, match=message):  # nothing fitted: no warm start
        dataclasses.replace(tiny(), iterations=0, ppo=dataclasses.replace(DEMOS, bc_pretrain=0)).validate()
    run = tmp_path / "run"
    main(["train", "dgrasp", "--run-dir", str(run), "--iterations", "0", "--ppo.demos", "scripted",
          "--ppo.demo-seeds", "1", "--ppo.bc-pretrain", "2", "--quiet", "--env.reference-file", mug_file,
          *TINY[2:]])
    assert "holds the warm start alone (iteration 0)" in capsys.readouterr().out
    assert torch.load(run / "checkpoint.pt", weights_only=False)["iteration"] == 0 and (run / "config.json").is_file()
    assert not (run / "progress.csv").exists()


def test_ctrl_c_in_the_warm_start_keeps_the_demonstrations_and_says_so(mug_file, tmp_path, capsys, monkeypatch):
    """Ctrl-C while fitting the warm start: exit 130 with one line (no traceback); the demonstrations
    made before it stay in the run folder and the same command reuses them (none made again)."""
    from hoi_agents import demonstrations, ppo

    def interrupted(self):
        raise KeyboardInterrupt
    monkeypatch.setattr(ppo.PPOTrainer, "_pretrain", interrupted)
    run = tmp_path / "run"
    argv = ["train", "dgrasp", "--run-dir", str(run), "--iterations", "0", "--ppo.demos", "scripted",
            "--ppo.demo-seeds", "1", "--ppo.bc-pretrain", "2", "--quiet", "--env.reference-file", mug_file, *TINY[2:]]
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 130 and "Traceback" not in err
    assert ("interrupted before training started; no checkpoint yet; the same command reuses the demonstrations "
            f"saved in {run / demonstrations.FILE}") in err
    made = (run / demonstrations.FILE).stat().st_mtime_ns
    monkeypatch.undo()
    main(argv)
    assert (run / demonstrations.FILE).stat().st_mtime_ns == made and (run / "checkpoint.pt").is_file()


def test_the_export_script_ships_a_warm_start_alone_with_its_cost(mug_file, tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("export_bundled_policy", ROOT / "scripts" / "export_bundled_policy.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    monkeypatch.setattr(script, "POLICIES", tmp_path / "policies")
    monkeypatch.setattr(script, "SAVED_RUN", tmp_path / "saved")
    (tmp_path / "policies").mkdir()
    (tmp_path / "saved").mkdir()
    stale = [tmp_path / "policies" / BUNDLED.replace(".pt", "_curves.png"), tmp_path / "saved" / "progress.csv"]
    for path in stale:
        path.write_bytes(b"an older run's")
    run = tmp_path / "run"
    with PPOTrainer(dataclasses.replace(demo_config(mug_file, bc_pretrain=2), iterations=0), run) as warm:
        actor = {k: v.clone() for k, v in warm.actor.state_dict().items()}
        assert warm.warm_start_s > 0
    state = torch.load(run / "checkpoint.pt", weights_only=False)
    torch.save({**state, "warm_start_s": 5400.0}, run / "checkpoint.pt")  # as if it had taken 1.5 h
    (run / "config.json").write_text("{}")
    script.export(run)
    script.save_run(run)
    meta = json.loads((tmp_path / "policies" / BUNDLED).with_suffix(".json").read_text())["meta"]
    assert meta["iterations"] == 0 and meta["frames"] == 0 and meta["final_episode_return_mean20"] is None
    assert meta["wall_clock_h"] == meta["warm_start_h"] == 1.5
    shipped = torch.load(tmp_path / "policies" / BUNDLED, weights_only=False)
    assert all(torch.equal(v, shipped["actor"][k]) for k, v in actor.items())
    assert not any(path.exists() for path in stale)  # no PPO iteration: no curves, no progress
    table = evaluate.evaluate_dgrasp(tmp_path / "policies" / BUNDLED, splits=("test",), limit=1, out=tmp_path / "table")
    assert set(json.loads(table.with_suffix(".json").read_text())["results"]) == {evaluate.WARM_START_ROW}
    # one PPO iteration on: its collection and update add to the warm start's 1.5 h
    with PPOTrainer(demo_config(mug_file, bc_pretrain=2), run, resume=True) as resumed:
        resumed.train(progress=False)
    cost = training_cost(run)
    assert cost["iterations"] == 1 and cost["warm_start_h"] == 1.5 and cost["hours"] >= 1.5
    (run / "progress.csv").unlink()  # a run of iterations without its record: refused, nothing removed
    (tmp_path / "saved" / "progress.csv").write_text("kept")
    with pytest.raises(SystemExit, match="progress.csv is missing: nothing saved"):
        script.save_run(run)
    assert (tmp_path / "saved" / "progress.csv").read_text() == "kept"
    with pytest.raises(FileNotFoundError, match="progress.csv is missing"):
        script.export(run)


def test_the_evaluation_keeps_the_policys_row_beside_baselines_and_motion(tmp_path, monkeypatch):
    """Every row gets every split and the motion table its own two rows (stubbed episodes: each
    summary names the call that made it)."""
    calls = []
    monkeypatch.setattr(evaluate, "evaluate", lambda policy, refs, **kw: calls.append(kw.get("desc")) or [calls[-1]])
    monkeypatch.setattr(evaluate, "evaluate_motion", lambda policy, refs, goal_range, goals, seed, desc, **kw: [desc])
    episode = {"object": "o", "success": 1.0, "sim_dist": 1.0, "drop_m": 0.0, "interpenetration_cm3": 0.0,
               "contact_ratio": 0.5, "mpe": 0.1, "geodesic": 0.1, "sim_unstable": False}
    summarize = evaluate.summarize
    monkeypatch.setattr(evaluate, "summarize", lambda episodes: {**summarize([episode]), "from": episodes[0]})
    policy = load_policy()  # the bundled warm start
    evaluate.run(policy, "bundled", ("train", "test"), True, True, 1, 1, tmp_path / "t", 0, None, None)
    result = json.loads((tmp_path / "t.json").read_text())
    ours = evaluate.WARM_START_ROW
    assert {split: row["from"] for split, row in result["results"][ours].items()} == {"train": "policy train",
                                                                                      "test": "policy test"}
    assert set(result["results"]) == {ours, "Label+PD", "Label+IK", evaluate.SCRIPTED_ROW}
    assert all(set(row) == {"train", "test"} for row in result["results"].values())
    assert set(result["motion"]) == {ours, evaluate.STATIC_ROW}
    assert result["motion"][ours]["easy"]["from"] == f"{ours} easy"


def test_critic_warmup_trains_the_critic_alone_first(mug_file, tmp_path):
    cfg = dataclasses.replace(demo_config(mug_file, bc_pretrain=2, critic_warmup=1), iterations=2)
    with PPOTrainer(cfg, tmp_path) as trainer:
        before = [copy.deepcopy(m.state_dict()) for m in (trainer.actor, trainer.norm, trainer.critic)]
        row = trainer.step()  # iteration 1: the warmup
        after = [m.state_dict() for m in (trainer.actor, trainer.norm, trainer.critic)]
        same = [all(torch.equal(v, b[k]) for k, v in a.items()) for a, b in zip(after, before)]
        assert same == [True, True, False] and np.isnan(row["loss_bc"])
        row = trainer.step()  # iteration 2: PPO on the actor too
        assert not all(torch.equal(v, before[0][k]) for k, v in trainer.actor.state_dict().items())
        assert np.isfinite(row["loss_bc"])


def test_a_normalizer_kept_keeps_the_warm_starts_statistics(mug_file, tmp_path):
    for update_norm in (True, False):
        cfg = demo_config(mug_file, bc_pretrain=2, update_norm=update_norm)
        with PPOTrainer(cfg, tmp_path / str(update_norm)) as trainer:
            before = copy.deepcopy(trainer.norm.state_dict())
            trainer.step()
            kept = all(torch.equal(v, before[k]) for k, v in trainer.norm.state_dict().items())
        assert kept is not update_norm


def test_the_source_key_of_d_grasp_runs_is_the_one_their_saved_demonstrations_carry():
    """The key of D-Grasp's demonstrations as the code before ArtiGrasp's demonstrations made it
    (recorded from commit 7800347): a run's demonstrations.npz made then is still its own."""
    from hoi_agents.config import DGraspTask

    env = DGraspTask(objects=("ycb/025_mug",))
    episodes = demonstrations.DGraspEpisodes(env.references("train")[:2], env.policy_kwargs())
    assert demonstrations.source_key(episodes, 3) == "314d5aa99bc51a5ee259122cc85805e8b918b911fb00cf30e500805918b3cbb3"


def test_only_a_flat_rl_config_asks_its_evaluation_for_the_flat_env():
    from hoi_agents.config import DGraspTask

    assert DGraspTask(flat=True).policy_kwargs()["flat"] is True
    assert "flat" not in DGraspTask().policy_kwargs()
