"""ArtiGrasp's trained hands as per-hand policies (hoi_agents.artigrasp_policy): a stage-3 run's
hands and the stage-1 / stage-2 runs' act as the trainer's mean actions, run through the
evaluation protocol in the env settings they were trained with; bad runs refused naming the flag;
``hoi eval artigrasp --policy``."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from test_agents_mappo import ENV, tiny, train

from hoi_agents import checkpoint, evaluate_artigrasp
from hoi_agents.artigrasp_config import ArtiGraspRun, ArtiGraspTask
from hoi_agents.artigrasp_policy import learned_method, variants
from hoi_agents.cli import main, parser
from hoi_agents.envs import GROUP
from hoi_agents.mappo import AGENTS
from hoi_agents.policy import TrainedPolicy, export_policy
from hoi_agents.run_folder import CHECKPOINT
from hoi_gym import artigrasp_evaluation as protocol
from hoi_gym.artigrasp_controllers import SCRIPTED_ENV, UNIT_SCALE
from hoi_gym.tasks import dgrasp

KETCHUP = "arctic/ketchup"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """stage -> (run folder, its trainer after 1 iteration) for stages 1, 2 and 3."""
    root = tmp_path_factory.mktemp("runs")
    return {stage: (root / f"s{stage}", train(tiny(stage, iterations=1), root / f"s{stage}")[1]) for stage in (1, 2, 3)}


def _mean_actions(trainer, obs: torch.Tensor) -> np.ndarray:
    """The trainer's deterministic actor output (the Gaussian mean) on ``obs`` ((N, 276), stage 3 (N, 2, 276))."""
    key = (GROUP, "observation") if obs.ndim == 3 else "observation"
    td = trainer.actor(trainer.norm(TensorDict({key: obs}, obs.shape[:1])))
    return td[(GROUP, "loc") if obs.ndim == 3 else "loc"].detach().numpy()


def test_stage_3_hands_act_as_the_trainers_mean(runs, tmp_path):
    run, trainer = runs[3]
    assert (trainer.norm.module.count > 0).all()  # trained statistics: the normalizer must come along
    obs = torch.randn(5, 2, 276) * 3
    expected = _mean_actions(trainer, obs)
    exported = export_policy(run / CHECKPOINT, tmp_path / "policy.pt")
    for source in (run, run / CHECKPOINT, exported):
        method, info = learned_method(source)
        assert method.name == f"ours (stage 3, {trainer.frames} frames, w/o curriculum)"  # from scratch
        assert info == {"--policy": {"path": str(source), "iteration": 1, "frames": trainer.frames}}
        assert dict(method.env_kwargs) == ENV.policy_kwargs() == {"wrist_guidance": True, "articulation_info": True,
                                                                  "action_bound": 1.0,
                                                                  "action_scale": (0.001, 0.01, 0.015),
                                                                  "timestep": 0.0025, "frame_skip": 4}
        for i, agent in enumerate(AGENTS):
            np.testing.assert_allclose(method.policies[agent](None, obs[:, i].numpy()), expected[:, i],
                                       rtol=1e-5, atol=1e-6)
            one = method.policies[agent](None, obs[0, i].numpy())
            assert one.shape == (51,) and one.dtype == np.float32
            np.testing.assert_array_equal(one, method.policies[agent](None, obs[0, i].numpy()))  # the mean, no sampling
    # each hand its own actor: on the same observation the two act differently
    same = obs[:, :1].expand(5, 2, 276)
    assert not np.allclose(_mean_actions(trainer, same)[:, 0], _mean_actions(trainer, same)[:, 1])
    with pytest.raises(ValueError, match="several agents .*hand_policies"):
        TrainedPolicy(checkpoint.load(run / CHECKPOINT))


def test_stage_runs_give_the_right_and_the_left_hand(runs):
    (right, right_trainer), (left, left_trainer) = runs[1], runs[2]
    method, info = learned_method(right=right, left=left / CHECKPOINT)
    assert method.name == f"ours (stages 1+2, {right_trainer.frames}+{left_trainer.frames} frames)"
    assert set(info) == {"--policy-right", "--policy-left"} and dict(method.env_kwargs) == ENV.policy_kwargs()
    obs = torch.randn(4, 276) * 3
    for agent, trainer in (("right_hand", right_trainer), ("left_hand", left_trainer)):
        np.testing.assert_allclose(method.policies[agent](None, obs.numpy()), _mean_actions(trainer, obs),
                                   rtol=1e-5, atol=1e-6)


def test_the_protocol_runs_the_hands_in_their_training_env(runs):
    method, _ = learned_method(runs[3][0])
    episodes = protocol.protocol_episodes([KETCHUP], (1.0,), goals=1)
    both = [e for e in episodes if e.kind == "relocation" and e.setup == "both 0"]
    assert len(both) == 1
    seen = []

    def recording(agent):
        def policy(hand, obs):
            seen.append((agent, hand.action_bound, obs.shape))
            return method.policies[agent](hand, obs)
        return policy

    recorded = protocol.Method(method.name, {agent: recording(agent) for agent in AGENTS}, method.env_kwargs)
    result = protocol.evaluate_artigrasp({method.name: recorded}, both)[method.name]
    (record,) = result["episodes"]
    assert not record["sim_unstable"] and record["frames"] == protocol.RELOCATION_STEPS
    for key in ("suc_g", "pe", "ae", "suc_t"):
        assert math.isfinite(result["relocation"][key]), key
    # both hands consulted every step, in the env of their training (bound 1, not the scripted controllers')
    assert len(seen) == 2 * protocol.RELOCATION_STEPS
    assert {s[1:] for s in seen} == {(ENV.action_bound, (276,))} and ENV.action_bound != SCRIPTED_ENV["action_bound"]


def test_bad_runs_are_refused_naming_the_flag(runs, tmp_path):
    s1, s2, s3 = (runs[stage][0] for stage in (1, 2, 3))
    checkpoint.save_atomic({"task": "dgrasp", "config": {}}, tmp_path / "dgrasp.pt")
    for kwargs, message in (
            (dict(policy=tmp_path / "dgrasp.pt"), r"--policy: .*dgrasp.pt is not an ArtiGrasp run .*task 'dgrasp'"),
            (dict(policy=tmp_path / "none"), r"--policy: no checkpoint at .*none"),
            (dict(policy=s1), r"--policy: .*s1 is a stage-1 run \(right_hand\); --policy takes a stage-3 run"),
            (dict(right=s1, left=s1), r"--policy-left: .*s1 is a stage-1 run \(right_hand\); --policy-left takes a "
                                      r"stage-2 run \(left_hand\)"),
            (dict(right=s3, left=s2), r"--policy-right: .*s3 is a stage-3 run \(both hands\)"),
            (dict(right=s1), "--policy-right and --policy-left come together"),
            (dict(policy=s3, left=s2), "not both")):
        with pytest.raises(ValueError, match=message):
            learned_method(**kwargs)
    wide = dataclasses.replace(tiny(2, iterations=1), env=dataclasses.replace(ENV, action_bound=2.0))
    train(wide, tmp_path / "wide")
    with pytest.raises(ValueError, match=r"different env settings \(action_bound 1.0 vs 2.0, right vs left\)"):
        learned_method(right=s1, left=tmp_path / "wide")


def test_cli_evaluates_ours_alone_or_beside_the_baselines(runs, tmp_path, capsys):
    s1, s3 = runs[1][0], runs[3][0]
    out = tmp_path / "eval"
    flags = ["--objects", KETCHUP, "--tasks", "articulation", "--targets", "1.0", "--out", str(out)]
    args = parser().parse_args(["eval", "artigrasp", "--policy", str(s3), "--baselines", *flags])
    methods, episodes, _, sources = evaluate_artigrasp.prepare_args(args)
    ours = f"ours (stage 3, {runs[3][1].frames} frames, w/o curriculum)"
    assert list(methods) == [ours, "PD+IK", "D-Grasp-adapted"] and set(sources) == {"--policy"}
    assert dict(methods[ours].env_kwargs) == ENV.policy_kwargs() and methods["PD+IK"].env_kwargs == SCRIPTED_ENV

    main(["eval", "artigrasp", "--policy", str(s3), *flags])
    table = out.with_suffix(".md").read_text()
    assert f"| {ours} |" in table and "PD+IK" not in table and f"--policy {s3}" in table
    saved = json.loads(out.with_suffix(".json").read_text())
    result = saved["results"][ours]
    assert result["articulation"]["n"] == len(episodes) and math.isfinite(result["articulation"]["aae"])
    assert saved["meta"]["policies"]["--policy"]["path"] == str(s3)
    assert saved["meta"]["env_kwargs"][ours] == json.loads(json.dumps(ENV.policy_kwargs()))  # tuples as lists
    capsys.readouterr()

    bad = tmp_path / "bad"
    for argv, message in ((["--policy-right", str(s1), "--policy-left", str(s1)], "hoi: error: --policy-left: "),
                          (["--policy", str(tmp_path / "none"), "--baselines"], "hoi: error: --policy: no checkpoint"),
                          (["--policy-left", str(s1)], "hoi: error: --policy-right and --policy-left come together")):
        with pytest.raises(SystemExit) as info:
            main(["eval", "artigrasp", *argv, "--objects", KETCHUP, "--out", str(bad)])
        assert str(info.value.code).startswith(message), info.value.code
    assert not bad.with_suffix(".md").exists() and not bad.with_suffix(".json").exists()


def test_rollout_runs_the_trained_hands_in_their_env_settings(runs, tmp_path, monkeypatch):
    from hoi_agents import rollout_artigrasp
    from hoi_gym import artigrasp_sequence as seq
    from hoi_gym.envs import artigrasp_v0

    made = []  # the env kwargs of every parallel env the rollout makes
    original = artigrasp_v0.parallel_env
    monkeypatch.setattr(artigrasp_v0, "parallel_env", lambda **kw: made.append(kw) or original(**kw))
    monkeypatch.setattr(rollout_artigrasp, "VIDEO_EVERY", 50)  # few frames: software rendering is slow
    args = parser().parse_args(["rollout", "artigrasp", "--policy", str(runs[3][0]), "--object", KETCHUP,
                                "--references", "left0:right0", "--size", "32", "24", "--out", str(tmp_path / "ro")])
    prepared = rollout_artigrasp.prepare_args(args)
    trained = runs[3][1].cfg.env.policy_kwargs()
    assert prepared[2].env_kwargs == trained and trained["action_bound"] != SCRIPTED_ENV["action_bound"]
    policies, env_kwargs = rollout_artigrasp.sequence_setup(prepared[2])
    assert all(p.bound == trained["action_bound"] for p in policies.values())  # the trained hands' own bound
    obs = np.full(276, 50.0, np.float32)
    assert np.abs(policies["left_hand"](None, obs)).max() <= trained["action_bound"]
    result = rollout_artigrasp.run_args(args, prepared)
    assert result["hands"].startswith("ours (stage 3") and len(made) == 1
    assert made[0] == {**made[0], **trained, "action_bound": SCRIPTED_ENV["action_bound"], "split": "train"}
    track = seq.load_track(tmp_path / "ro" / "rollout.npz")
    assert track.objects == [KETCHUP] and len(track) == result["steps"] > 0
    assert (tmp_path / "ro" / "rollout.gif").stat().st_size > 0
    # hands trained at the bound 1 with wrist guidance, here still (zero residuals): the sequence's scripted
    # release still backs the wrist off (in an env of the hands' bound it cannot lead the joints: not reached)
    args = parser().parse_args(["rollout", "artigrasp", "--object", "arctic/phone", "--references", "left1:right1",
                                "--size", "16", "12", "--out", str(tmp_path / "still")])
    still = protocol.Method("still", {agent: lambda hand, obs: np.zeros(51) for agent in AGENTS}, trained)
    phases = rollout_artigrasp.run_args(args, (*rollout_artigrasp.prepare_args(args)[:2], still))["rollout"].phases
    assert [r.reached for r in phases if r.phase == "release"] == [True]


def test_variants_name_the_thesis_ablations():
    assert variants(ArtiGraspRun(stage=3)) == ["w/o curriculum"]
    assert variants(ArtiGraspRun(stage=3, init_right="r", init_left="l")) == []
    assert variants(ArtiGraspRun(stage=1, env=ArtiGraspTask(articulation_info=False))) == ["w/o I_art"]
    assert variants(ArtiGraspRun(stage=3, env=ArtiGraspTask(articulation_info=False))) == ["w/o curriculum",
                                                                                           "w/o I_art"]


def test_rollout_maps_hands_of_the_unit_scale_to_the_scripted_one():
    from hoi_agents import rollout_artigrasp

    def beyond(hand, obs):
        return np.full(51, 2.0, np.float32)  # beyond the bound 1: clipped first

    hands = protocol.Method("unit", dict.fromkeys(AGENTS, beyond), dict(SCRIPTED_ENV, action_bound=1.0,
                                                                        action_scale=UNIT_SCALE))
    policies, env_kwargs = rollout_artigrasp.sequence_setup(hands)
    assert env_kwargs["action_bound"] == SCRIPTED_ENV["action_bound"]
    assert env_kwargs["action_scale"] == dgrasp.ACTION_SCALE_GROUPS
    action = policies["right_hand"](None, None)  # the same leads: 0.1 m, 0.05 rad, 0.015 rad
    np.testing.assert_allclose(action * dgrasp.ACTION_SCALE, dgrasp.action_scale(*UNIT_SCALE))


def test_rollout_refuses_a_controller_with_trained_hands_and_bad_runs(runs, tmp_path):
    out = tmp_path / "ro"
    for flags, message in ((["--policy", str(runs[3][0]), "--controller", "PD+IK"], "--controller PD\\+IK drives scripted"),
                           (["--policy", str(tmp_path / "nothing")], "--policy"),
                           (["--policy-right", str(runs[1][0])], "come together")):
        with pytest.raises(SystemExit, match=message):
            main(["rollout", "artigrasp", *flags, "--out", str(out)])
    assert not out.exists()
