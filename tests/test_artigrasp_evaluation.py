"""The ArtiGrasp evaluation protocol (hoi_gym.artigrasp_evaluation), its scripted baselines
(hoi_gym.artigrasp_controllers) and ``hoi eval artigrasp``'s input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoi_agents.cli import main
from hoi_gym import artigrasp_evaluation as protocol
from hoi_gym import metrics
from hoi_gym.artigrasp_controllers import (SCRIPTED_ENV, UNIT_SCALE, DGraspAdaptedController, HandView, PDIKController,
                                          commanded_angle)
from hoi_gym.envs import artigrasp_v0
from hoi_gym.tasks import dgrasp

MIXER = "arctic/mixer"  # hinge limits (0, π)


@pytest.fixture(scope="module")
def pool():
    return protocol.episode_pool([MIXER, "arctic/phone"], split="train")  # train: references PD+IK turns


@pytest.fixture(scope="module")
def pdik(pool):
    """PD+IK on the mixer's first right-hand articulation reference at 1.5 and 2.0 rad (from 0.5 it
    turns the head to 1.16 and 1.52 rad; towards 1.0 only 0.2 rad, too little to test)."""
    episodes = [e for e in protocol.articulation_episodes(pool, (1.5, 2.0))
                if e.object == MIXER and e.setup == "right 0"]
    method = protocol.baseline_methods()["PD+IK"]
    return episodes, protocol.evaluate_method(method, episodes, seed=3)


def test_summary_of_constructed_tracks():
    lifted = np.linspace([0.0, 0.0, 0.5], [0.1, 0.0, 0.8], 50)  # base carried 0.3 m up to its goal
    level = np.tile([1.0, 0.0, 0.0, 0.0], (50, 1))
    reloc = metrics.artigrasp_metrics(lifted, level, np.zeros(50), lifted[-1] + [0.02, 0, 0], level[0], 0.0)
    turned = metrics.artigrasp_metrics(np.tile([0.0, 0.0, 0.5], (50, 1)), level, np.linspace(0.5, 1.4, 50),
                                       np.array([0.0, 0.0, 0.5]), level[0], 1.5)
    assert reloc["suc_g"] == 1.0 and reloc["pe"] == pytest.approx(0.02) and reloc["suc_t"] == 1.0
    assert turned["suc_a"] == 1.0 and turned["aae"] == pytest.approx(0.1) and turned["sd"] == 0.0
    nan = dict(suc_g=0.0, pe=math.nan, ae=math.nan, suc_a=0.0, aae=math.nan, sd=math.nan, suc_t=0.0)
    records = [{"kind": "relocation", "object": "a", **reloc, "frames": 49, "sim_unstable": False},
               {"kind": "relocation", "object": "b", **nan, "frames": 7, "sim_unstable": True},
               {"kind": "articulation", "object": "a", **turned, "frames": 49, "sim_unstable": False}]
    s = protocol.summarize(records)
    assert s["relocation"]["n"] == 2 and s["relocation"]["unstable"] == 1
    assert s["relocation"]["suc_g"] == 0.5  # the blow-up fails
    assert s["relocation"]["pe"] == pytest.approx(0.02)  # ... and its NaN error is left out
    assert s["articulation"]["aae"] == pytest.approx(0.1) and s["frames"] == 105
    assert s["sim_steps"] == 105 * 4 and set(s["objects"]) == {"a", "b"}
    assert "articulation" not in s["objects"]["b"]
    table = protocol.markdown_table({"M": {**s, "wall_clock_s": 1.0}}, "head")
    assert table.startswith("head\n") and "| M | 0.50 | 0.020 |" in table and "| M | b | 0.00 | nan | nan | – |" in table


def test_one_articulation_episode_per_baseline_has_finite_metrics(pool, pdik):
    _, result = pdik
    episode = [e for e in protocol.articulation_episodes(pool, (1.0,)) if e.object == MIXER][0]
    dgrasp = protocol.evaluate_method(protocol.baseline_methods()["D-Grasp-adapted"], [episode])
    for r in (result, dgrasp):
        for record in r["episodes"]:
            assert record["frames"] == protocol.ARTICULATION_STEPS and not record["sim_unstable"]
            assert all(math.isfinite(record[k]) for k in ("suc_a", "aae", "sd", "suc_t", "pe", "ae"))
        assert r["articulation"]["n"] == len(r["episodes"]) and r["frames"] == protocol.ARTICULATION_STEPS * r["articulation"]["n"]


def test_ik_articulation_turns_the_hinge_towards_the_target(pdik):
    episodes, result = pdik
    for episode, record in zip(episodes, result["episodes"]):
        assert record["target_angle"] == episode.angle
        assert record["final_angle"] > record["start_angle"] + 0.4  # turned open, well past Suc.A's 0.3 rad
        assert abs(record["final_angle"] - episode.angle) < abs(record["start_angle"] - episode.angle) - 0.3
    high, low = result["episodes"][1], result["episodes"][0]
    assert high["final_angle"] > low["final_angle"] + 0.2  # follows the target, not a fixed motion
    assert result["articulation"]["suc_a"] == 1.0


def test_workers_give_the_same_results(pdik):
    episodes, result = pdik
    two = protocol.evaluate_method(protocol.baseline_methods()["PD+IK"], episodes, seed=3, workers=2)
    assert [r["final_angle"] for r in two["episodes"]] == [r["final_angle"] for r in result["episodes"]]


def test_relocation_switches_to_motion_synthesis_and_lifts(pool):
    episode = [e for e in protocol.relocation_episodes(pool, goals=2) if e.object == "arctic/phone"
               and e.setup == "left 1"][1]
    env = artigrasp_v0.parallel_env(objects=("arctic/phone",), **protocol.EVAL_ENV, **SCRIPTED_ENV)
    policies = {agent: DGraspAdaptedController() for agent in protocol.AGENTS}
    record = protocol.run_episode(env, policies, episode, seed=0)
    assert env.cores["left_hand"].role.value == "motion"
    assert record["frames"] == protocol.RELOCATION_STEPS and record["suc_g"] == 1.0
    assert record["pe"] < 0.05  # the motion module carried the base to its goal
    assert episode.goal[0][2] - env.articulation_state().base_pos[2] < 0.05


def test_the_controller_sets_the_same_targets_at_the_unit_scale(pool):
    """At action bound 1 and UNIT_SCALE the D-Grasp-adapted controller's actions are its D-Grasp-scale
    ones over the scale ratio, and its episode is the same up to float32 rounding (then chaos)."""
    episode = protocol.articulation_episodes(pool, (1.5,))[0]
    ratio = dgrasp.action_scale(*UNIT_SCALE) / dgrasp.ACTION_SCALE
    runs = {}
    for name, kwargs in (("scripted", SCRIPTED_ENV), ("unit", dict(SCRIPTED_ENV, action_bound=1.0,
                                                                    action_scale=UNIT_SCALE))):
        env = artigrasp_v0.parallel_env(objects=(MIXER,), **protocol.EVAL_ENV, **kwargs)
        obs, _ = env.reset(seed=0, options={"object": MIXER, "roles": dict(episode.roles), "angle": episode.angle,
                                            "references": dict(episode.references)})
        agent = next(a for a, role in episode.roles.items() if role == "articulate")
        view, controller = HandView(env, agent, protocol.ARTICULATION_GRASP_STEPS), DGraspAdaptedController()
        idle = np.zeros(51, np.float32)
        actions, qpos = [], []
        for _ in range(10):
            action = controller(view, obs[agent])
            obs, *_ = env.step({a: action if a == agent else idle for a in protocol.AGENTS})
            actions.append(action * (1.0 if name == "scripted" else ratio))
            qpos.append(view.hand_qpos())
        runs[name] = np.array(actions), np.array(qpos)
    (a_scripted, q_scripted), (a_unit, q_unit) = runs["scripted"], runs["unit"]
    assert np.abs(a_scripted).max() > 10 and np.abs(a_unit / ratio).max() <= 1.0  # leads of cm, within ±1
    np.testing.assert_allclose(a_unit, a_scripted, atol=1e-3)
    np.testing.assert_allclose(q_unit, q_scripted, atol=1e-5)


def test_commanded_angle_ramps_to_the_target():
    assert commanded_angle(0.5, 1.5, 0, 100) == 0.5
    assert commanded_angle(0.5, 1.5, 50, 100) == pytest.approx(1.0)
    assert commanded_angle(0.5, 1.5, 400, 100) == 1.5


def test_bad_inputs_fail_early(pool):
    with pytest.raises(ValueError, match=r"target angle 3.5 rad is outside the hinge limits .* 'arctic/mixer'"):
        protocol.articulation_episodes(pool, (1.0, 3.5))
    with pytest.raises(ValueError, match="relative target must be a turn > 0"):
        protocol.articulation_episodes(pool, (0.0,), relative=True)
    relative = protocol.articulation_episodes(pool, (3.0,), relative=True)
    assert {e.angle for e in relative if e.object == MIXER} == {pool.assets[MIXER].limits[1]}  # 0.5 + 3.0 clipped
    with pytest.raises(ValueError, match="unknown articulated object 'arctic/nope'"):
        protocol.episode_pool(["arctic/nope"])
    with pytest.raises(ValueError, match="kind"):
        protocol.protocol_episodes([MIXER], kinds=("grasping",))
    with pytest.raises(ValueError, match="goals"):
        protocol.relocation_episodes(pool, goals=0)
    with pytest.raises(ValueError, match="policies must map each of"):
        protocol.Method("m", {"right_hand": PDIKController()})
    env = artigrasp_v0.parallel_env(objects=(MIXER,), **protocol.EVAL_ENV, **SCRIPTED_ENV)
    episode = [e for e in protocol.articulation_episodes(pool, (1.0,)) if e.roles["right_hand"] == "articulate"][0]
    short = {"left_hand": PDIKController(), "right_hand": lambda hand, obs: np.zeros(50)}
    with pytest.raises(ValueError, match=r"the policy of 'right_hand': expected shape \(51,\)"):
        protocol.run_episode(env, short, episode, seed=0)


def test_cli_checks_its_inputs_before_work(tmp_path):
    with pytest.raises(SystemExit, match="nothing to evaluate: pass --policy"):
        main(["eval", "artigrasp", "--out", str(tmp_path / "r")])
    with pytest.raises(SystemExit, match="outside the hinge limits"):
        main(["eval", "artigrasp", "--baselines", "--objects", MIXER, "--targets", "3.5", "--out", str(tmp_path / "r")])
    with pytest.raises(SystemExit, match="workers"):
        main(["eval", "artigrasp", "--baselines", "--workers", "0", "--out", str(tmp_path / "r")])
    assert not list(tmp_path.iterdir())
