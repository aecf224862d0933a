"""Bad input to the ArtiGrasp envs (``HOI/ArtiGraspHand-v0``, ``artigrasp_v0.parallel_env``): kwargs
at construction, reset options, steps after the end. Each raises ValueError / TypeError naming the
argument before the simulation changes."""

import numpy as np
import pytest

from hoi_gym.envs import ArtiGraspHandEnv, artigrasp_v0
from hoi_gym.grasps import load_reference_set
from hoi_gym.tasks.dgrasp import RewardWeights


@pytest.fixture(scope="module")
def hand():
    env = ArtiGraspHandEnv()
    env.reset(seed=0)
    return env


@pytest.fixture(scope="module")
def par():
    env = artigrasp_v0.parallel_env(episode_steps=3)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"stage": 3}, ValueError, "stage"),
    ({"roles": {}}, TypeError, "unexpected keyword argument 'roles'"),  # the parallel env's
    ({"angle_range": (1.5, 0.5)}, ValueError, "angle_range"),
    ({"articulation_prob": 1.5}, ValueError, "articulation_prob"),
    ({"objects": "arctic/ketchup"}, TypeError, "objects must be a non-empty sequence"),
    ({"objects": ("arctic/laptop",)}, ValueError, "no 'grasp' reference of the right hand on 'arctic/laptop'"),
    ({"split": "val"}, ValueError, "split must be one of"),
    ({"objects": ("arctic/kettle",)}, ValueError, "kettle"),
    ({"reward_weights": RewardWeights()}, TypeError, "hoi_gym.tasks.artigrasp.RewardWeights"),  # D-Grasp's
    ({"frame_skip": 0}, ValueError, "frame_skip"),
    ({"hold_kp": -1.0}, ValueError, "hold_kp"),
    ({"action_scale": (0.1, 0.05)}, ValueError, r"action_scale must be three positive lead scales .* got \(0.1, 0.05\)"),
    ({"action_scale": (0.1, 0.0, 0.015)}, ValueError, "action_scale must be three positive"),
    ({"action_scale": (0.1, float("nan"), 0.015)}, ValueError, "action_scale must be three positive"),
    ({"render_mode": "video"}, ValueError, "render_mode"),
    ({"width": 5000}, ValueError, "width must be <="),
])
def test_hand_env_kwargs_are_checked_at_construction(kwargs, error, match):
    with pytest.raises(error, match=match):
        ArtiGraspHandEnv(**kwargs)


def test_hand_env_with_only_one_kind_needs_only_that_kind():
    refs = load_reference_set("arctic", "right", "all")
    grasps = [r for r in refs if r.kind == "grasp"]
    env = ArtiGraspHandEnv(articulation_prob=0.0, references=grasps)
    assert env.reset(seed=0)[1]["target_angle"] == 0.0
    with pytest.raises(ValueError, match="no 'articulate' reference"):
        ArtiGraspHandEnv(references=grasps)
    with pytest.raises(ValueError, match="reference of the left hand"):  # stage 2 given right references
        ArtiGraspHandEnv(stage=2, references=refs)


@pytest.mark.parametrize(("options", "error", "match"), [
    ({"kind": "open"}, ValueError, "kind"),
    ({"object": "arctic/box"}, ValueError, "object"),
    ({"angle": 9.0}, ValueError, "angle"),
    ({"reference": 99, "kind": "grasp"}, ValueError, "reference"),
    ({"reference": True}, TypeError, "reference"),
    ({"reference": load_reference_set("arctic", "left", "all")[0]}, ValueError, "left hand"),
    ({"start_qpos": np.zeros(3)}, ValueError, "start_qpos"),
    ({"goal": 1}, ValueError, "unknown keys"),
    ("all", TypeError, "options must be a dict"),
])
def test_hand_env_bad_reset_options(hand, options, error, match):
    before = hand.reference
    with pytest.raises(error, match=match):
        hand.reset(options=options)
    assert hand.reference is before


def test_hand_env_bad_actions(hand):
    for action, match in ((np.zeros(50), r"shape \(51,\)"), (np.full(51, np.nan), "NaN")):
        with pytest.raises(ValueError, match=match):
            hand.step(action)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"roles": {"left_hand": "wave"}}, ValueError, r"roles\['left_hand'\]"),
    ({"roles": {"hand": "grasp"}}, ValueError, "roles key"),
    ({"roles": ["grasp"]}, TypeError, "roles must be a dict"),
    ({"articulation_prob": 0.5}, TypeError, "articulation_prob"),
    ({"fixed_base": 1}, TypeError, "fixed_base"),
    ({"render_mode": "video"}, ValueError, "render_mode"),
    ({"objects": ("arctic/laptop",)}, ValueError, "arctic/laptop"),
])
def test_parallel_env_kwargs_are_checked_at_construction(kwargs, error, match):
    with pytest.raises(error, match=match):
        artigrasp_v0.parallel_env(**kwargs)


@pytest.mark.parametrize(("options", "error", "match"), [
    ({"references": {"left_hand": load_reference_set("arctic", "right", "all")[0]}}, ValueError, "left hand"),
    ({"references": {"left_hand": 99}}, ValueError, r"options\['references'\]\['left_hand'\]"),
    ({"references": ["a"]}, TypeError, "references"),
    ({"roles": {"right_hand": "wave"}}, ValueError, "options\\['roles'\\]"),
    ({"start_qpos": {"right_hand": np.zeros(2)}}, ValueError, "start_qpos"),
    ({"start_qpos": {"head": np.zeros(51)}}, ValueError, "start_qpos"),
    ({"motion_goal": (np.zeros(3), np.zeros(4))}, ValueError, "motion_goal"),
    ({"motion_goal": np.zeros(7)}, ValueError, "motion_goal"),
    ({"object": "arctic/laptop"}, ValueError, "object"),
    ({"angle": -1.0}, ValueError, "angle"),
])
def test_parallel_env_bad_reset_options(par, options, error, match):
    before = {agent: core.reference for agent, core in par.cores.items()}
    with pytest.raises(error, match=match):
        par.reset(options=options)
    assert {agent: core.reference for agent, core in par.cores.items()} == before


def test_parallel_env_options_must_be_a_dict_and_state_needs_a_reset(par):
    with pytest.raises(TypeError, match="options must be a dict"):
        par.reset(options=["object"])
    with pytest.raises(RuntimeError, match="reset"):
        artigrasp_v0.parallel_env().state()


def test_parallel_env_warns_about_an_unknown_reset_option(par):
    with pytest.warns(UserWarning, match="ignoring unknown options \\['colour'\\]"):
        par.reset(seed=0, options={"colour": "red"})


def test_parallel_env_actions_must_match_the_agents_and_the_episode(par):
    par.reset(seed=0)
    with pytest.raises(ValueError, match="one per agent"):
        par.step({"right_hand": np.zeros(51)})
    with pytest.raises(ValueError, match="one per agent"):
        par.step({agent: np.zeros(51) for agent in (*par.agents, "head")})
    with pytest.raises(ValueError, match="one per agent"):
        par.step([np.zeros(51)] * 2)
    while par.agents:
        par.step({agent: np.zeros(51) for agent in par.agents})
    with pytest.raises(RuntimeError, match="reset"):
        par.step({})
