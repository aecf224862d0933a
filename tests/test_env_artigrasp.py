"""The ArtiGrasp envs (SPEC §2): ``HOI/ArtiGraspHand-v0`` (Gymnasium, stages 1–2) and
``artigrasp_v0.parallel_env`` (PettingZoo, stage 3), on the bundled 'arctic' references: the
Gymnasium / PettingZoo / TorchRL conformance checks, seeding, pickling, roles, a bad action per
agent. Bad kwargs and reset options: tests/bad_input/test_artigrasp_envs.py."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hoi_gym  # noqa: F401  (registers the ids)
from hoi_gym.envs import ArtiGraspHandEnv, artigrasp_v0
from hoi_gym.envs.artigrasp_core import reference_base_pose
from hoi_gym.envs.artigrasp_episodes import ReferencePool, episode_start
from hoi_gym.grasps.reference_sets import (ARCTIC_ARTICULATION_OBJECTS, ARCTIC_OBJECTS, ARCTIC_TEST, ARCTIC_TRAIN,
                                           ARTICULATE_ANGLES)
from hoi_gym.synthesis.articulated import ARTICULATE_ANGLE
from hoi_gym.sim import hands_penetration
from hoi_gym.tasks import artigrasp as task

SHORT = dict(episode_steps=20)  # the conformance runs need a few steps, not an episode


@pytest.fixture(scope="module")
def par():
    env = artigrasp_v0.parallel_env(render_mode="rgb_array")
    yield env
    env.close()


@pytest.fixture(scope="module")
def hand():
    env = ArtiGraspHandEnv(render_mode="rgb_array")
    yield env
    env.close()


def _random_actions(env, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {agent: rng.uniform(-1, 1, 51).astype(np.float32) for agent in env.agents}


# ------------------------------------------------------------------ HOI/ArtiGraspHand-v0

def test_hand_env_passes_check_env_without_warnings():
    env = gym.make("HOI/ArtiGraspHand-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == 300
    assert env.unwrapped.metadata["render_fps"] == round(1 / env.unwrapped.dt) == 100
    assert env.observation_space.shape == (task.FEATURE_DIM,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (51,) and np.all(env.action_space.high == 1.0)
    env.close()


def test_hand_env_stages_kinds_and_target_angles(hand):
    assert hand.side == "right" and ArtiGraspHandEnv(stage=2, objects=("arctic/ketchup",)).side == "left"
    kinds, angles = set(), []
    for seed in range(12):  # half articulation, half grasp references
        _, info = hand.reset(seed=seed)
        kinds.add(hand.reference.kind)
        assert hand.core.role.value == hand.reference.kind  # grasp -> GRASP, articulate -> ARTICULATE
        if hand.reference.kind == "articulate":
            angles.append(info["target_angle"])
        else:
            assert info["target_angle"] == 0.0
    assert kinds == {"grasp", "articulate"} and all(0.5 <= a <= 1.5 for a in angles)
    _, info = hand.reset(seed=0, options={"object": "arctic/phone", "kind": "articulate", "reference": 1, "angle": 1.2})
    assert hand.reference is hand.pool.references("arctic/phone", "right", "articulate")[1]
    assert info["target_angle"] == 1.2 and info["angle"] == pytest.approx(hand.reference.angle, abs=1e-9)
    # the base welded at the pose the reference was made in
    pos, quat = reference_base_pose(hand.core.asset, hand.reference)
    state = hand.articulation_state()
    np.testing.assert_allclose(state.base_pos, pos, atol=1e-9)
    assert state.base_mass == 0.0  # a fixed base counts 0 kg, as the reference's stage 1


def test_hand_env_wrist_is_learned_when_articulating_and_guided_when_grasping(hand):
    for kind, guided in (("articulate", False), ("grasp", True)):
        hand.reset(seed=1, options={"object": "arctic/ketchup", "kind": kind})
        q = hand.core.hand_qpos()
        hand.hands.set_targets(np.zeros((1, 51)))
        wrist = hand.data.ctrl[hand.scene.hands["right"].actuators[:3]]
        assert np.allclose(wrist, q[:3]) != guided  # zero action: the current wrist, or the guidance target


def test_hand_env_rewards_and_info(hand):
    hand.reset(seed=2, options={"kind": "articulate"})
    for _ in range(3):
        _, reward, terminated, truncated, info = hand.step(hand.action_space.sample())
    terms = {k: v for k, v in info.items() if k.startswith("reward_")}
    assert set(terms) == {f"reward_{name}" for name in task.REWARD_TERMS}
    assert reward == pytest.approx(np.clip(sum(terms.values()), -10, 10))
    assert terms["reward_angle"] < 0 and not terminated and not truncated and not info["sim_unstable"]
    frame = hand.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8 and frame.std() > 0


# ------------------------------------------------------------------ artigrasp_v0.parallel_env

def test_parallel_env_passes_pettingzoo_api_test():
    from pettingzoo.test import parallel_api_test

    env = artigrasp_v0.parallel_env(**SHORT)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "reset: ignoring unknown options")  # the test passes {"options": 1}
        parallel_api_test(env, num_cycles=50)
    assert env.metadata["name"] == "artigrasp_v0" and env.possible_agents == ["left_hand", "right_hand"]
    env.close()


def test_parallel_env_spaces_state_and_roles(par):
    for agent in par.possible_agents:
        assert par.observation_space(agent) is par.observation_space(agent)
        assert par.action_space(agent) is par.action_space(agent)
        assert par.observation_space(agent).shape == (task.FEATURE_DIM,)
    observations, infos = par.reset(seed=0)
    state = par.state()
    assert state.shape == par.state_space.shape == (2 * task.FEATURE_DIM,) and state.dtype == np.float32
    np.testing.assert_array_equal(state, np.concatenate([observations["left_hand"], observations["right_hand"]]))
    assert par.state_space.contains(state)
    cores = par.cores
    assert cores["right_hand"].role is task.Role.ARTICULATE and cores["right_hand"].reference.part == "top"
    assert cores["left_hand"].role is task.Role.GRASP and infos["left_hand"]["target_angle"] == 0.0
    assert 0.5 <= infos["right_hand"]["target_angle"] <= 1.5
    assert par.articulation_state().base_mass > 0  # stage 3: a free base
    frame = par.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8 and frame.std() > 0


def test_parallel_env_draws_again_while_the_hands_start_inside_each_other(par):
    # these two ketchup-bottle references start the hands 3 cm inside each other
    pair = {"object": "arctic/ketchup", "references": {"left_hand": 3, "right_hand": 1}}
    par.reset(seed=0, options=pair)  # both given: kept as asked
    hands = par.scene.hands
    assert hands_penetration(par.sim.model, par.sim.data, hands["left"], hands["right"]) > 0.005
    overlapping = par.cores["right_hand"].reference
    par.reset(seed=1, options={**pair, "references": {"left_hand": 0}})
    assert par.cores["right_hand"].reference is overlapping  # seed 1 draws it first
    for seed in range(4):  # the right hand's drawn: drawn again until the hands start apart
        par.reset(seed=seed, options={**pair, "references": {"left_hand": 3}})
        assert hands_penetration(par.sim.model, par.sim.data, hands["left"], hands["right"]) <= 0.002
        assert par.cores["right_hand"].reference is not overlapping


def test_parallel_env_same_seed_same_episode_bit_for_bit():
    def episode(env):
        observations, _ = env.reset(seed=7)
        rng, steps = np.random.default_rng(7), [observations]
        for _ in range(100):
            steps.append(env.step(_random_actions(env, rng)))
        return steps

    first, second = (episode(artigrasp_v0.parallel_env(episode_steps=100)) for _ in range(2))
    for agent in ("left_hand", "right_hand"):
        np.testing.assert_array_equal(first[0][agent], second[0][agent])
        for a, b in zip(first[1:], second[1:]):
            np.testing.assert_array_equal(a[0][agent], b[0][agent])
            assert a[1][agent] == b[1][agent] and a[3][agent] == b[3][agent]
            for key, value in a[4][agent].items():
                np.testing.assert_array_equal(value, b[4][agent][key])
    assert first[-1][3]["left_hand"] and not first[-2][3]["left_hand"]  # truncated at episode_steps


def test_parallel_env_torchrl_wrapper_specs():
    pytest.importorskip("torchrl")
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    from torchrl.envs.utils import MarlGroupMapType

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "PettingZoo in TorchRL is tested using version")
        env = PettingZooWrapper(artigrasp_v0.parallel_env(**SHORT), return_state=True)
        # both hands in one group, as TorchRL's MultiAgentMLP and MAPPO take them
        grouped = PettingZooWrapper(artigrasp_v0.parallel_env(**SHORT), return_state=True,
                                    group_map=MarlGroupMapType.ALL_IN_ONE_GROUP)
    check_env_specs(env)
    rollout = env.rollout(3)
    assert rollout["right_hand", "observation"].shape[-1] == task.FEATURE_DIM
    assert rollout["state"].shape[-1] == 2 * task.FEATURE_DIM
    check_env_specs(grouped)
    rollout = grouped.rollout(3)
    assert rollout["agents", "observation"].shape == (3, 2, task.FEATURE_DIM)
    assert rollout["next", "agents", "info", "reward_angle"].shape == (3, 2)
    env.close()
    grouped.close()


def test_parallel_and_hand_envs_pickle(par, hand):
    for env, reset in ((par, lambda e: e.reset(seed=3)[0]["right_hand"]), (hand, lambda e: e.reset(seed=3)[0])):
        copy = pickle.loads(pickle.dumps(env))
        np.testing.assert_array_equal(reset(copy), reset(env))
        copy.close()


def test_parallel_env_bad_action_names_the_agent_and_changes_nothing(par):
    par.reset(seed=0)
    ctrl = par.sim.data.ctrl.copy()
    good = {agent: np.zeros(51) for agent in par.agents}
    for agent in par.possible_agents:
        for bad in (np.zeros(50), np.full(51, np.inf)):
            with pytest.raises(ValueError, match=agent):
                par.step({**good, agent: bad})
    with pytest.raises(ValueError, match="left_hand"):
        par.step({"right_hand": np.zeros(51)})
    np.testing.assert_array_equal(par.sim.data.ctrl, ctrl)


def test_parallel_env_hold_static_and_motion_roles(par):
    _, infos = par.reset(seed=4, options={"roles": {"left_hand": "hold_static", "right_hand": "motion"}})
    left, right = par.cores["left_hand"], par.cores["right_hand"]
    wrist = par.scene.hands["left"].actuators[:3]
    assert np.all(par.sim.model.actuator_gainprm[wrist, 0] == 500.0)  # the unused hand held at kp 500
    np.testing.assert_allclose(left.hand_qpos(), par.scene.home["left"])
    goal = right.motion_goal
    assert goal is not None and goal[0][2] > par.articulation_state().base_pos[2]  # lifted
    _, rewards, _, _, infos = par.step({agent: np.ones(51) for agent in par.agents})
    assert rewards["left_hand"] == 0.0 and not infos["left_hand"]["is_success"]
    np.testing.assert_array_equal(par.sim.data.ctrl[par.scene.hands["left"].actuators], par.scene.home["left"])
    par.reset(seed=4)  # the default roles again: the gains put back
    assert np.all(par.sim.model.actuator_gainprm[wrist, 0] != 500.0)


# ------------------------------------------------------------------ references and the episode start

def test_bundled_references_cover_both_hands_and_kinds():
    pool = ReferencePool(ARCTIC_OBJECTS, {"left": ("grasp", "articulate"), "right": ("grasp", "articulate")})
    for name in ARCTIC_OBJECTS:
        asset = pool.assets[name]
        grasp, articulate = pool.references(name, "left", "grasp")[0], pool.references(name, "right", "articulate")[0]
        base_pos, base_quat, angle, _ = episode_start(asset, [grasp, articulate])
        assert angle == articulate.angle and articulate.part == "top"
        np.testing.assert_allclose(base_pos, reference_base_pose(asset, grasp)[0], atol=1e-6)
        moved = articulate.replace(object_pos=articulate.object_pos + [0.0, 0.0, 0.05])
        with pytest.raises(ValueError, match="different base poses"):
            episode_start(asset, [grasp, moved])
        with pytest.raises(ValueError, match="different base poses"):  # at construction
            ReferencePool((name,), {"right": ("articulate",)}, references=[articulate, moved, grasp])
    with pytest.raises(ValueError, match="no 'grasp' reference of the left hand"):
        ReferencePool(ARCTIC_OBJECTS, {"left": ("grasp",)},
                      references=pool.references("arctic/phone", "right", "grasp"))


def test_bundled_split_holds_articulation_references_on_every_stand_in():
    needs = {"left": ("articulate",), "right": ("articulate",)}
    train, test = (ReferencePool(ARCTIC_ARTICULATION_OBJECTS, needs, split=split) for split in ("train", "test"))
    grasps = ReferencePool(ARCTIC_OBJECTS, {"left": ("grasp",), "right": ("grasp",)}, split="test")
    for name in ARCTIC_ARTICULATION_OBJECTS:
        angle = ARTICULATE_ANGLES.get(name, ARTICULATE_ANGLE)
        for side in ("left", "right"):
            kept, held_out = train.references(name, side, "articulate"), test.references(name, side, "articulate")
            assert 1 <= len(kept) <= ARCTIC_TRAIN and 1 <= len(held_out) <= ARCTIC_TEST
            assert all(r.part == "top" and r.angle == pytest.approx(angle) for r in kept + held_out)
            assert not any(r.allclose(k) for r in held_out for k in kept)  # held out: none of them in train
            if name in ARCTIC_OBJECTS:
                assert grasps.references(name, side, "grasp")[0].part == "base"


def test_hand_env_articulates_every_stand_in():
    env = ArtiGraspHandEnv(objects=ARCTIC_ARTICULATION_OBJECTS, articulation_prob=1.0)
    _, info = env.reset(seed=0, options={"object": "arctic/capsulemachine"})
    assert info["angle"] == pytest.approx(ARTICULATE_ANGLES["arctic/capsulemachine"], abs=1e-6)
    assert env.reference.kind == "articulate" and env.reference.object_name == "arctic/capsulemachine"
    observation, reward, *_ = env.step(np.zeros(51, dtype=np.float32))
    assert observation.shape == (276,) and np.isfinite(reward)
    env.close()


def test_without_articulation_info_only_i_art_is_zeroed_and_the_episode_is_the_same():
    def episode(**kwargs):
        env = artigrasp_v0.parallel_env(episode_steps=10, **kwargs)
        observations, _ = env.reset(seed=4)
        rng, steps = np.random.default_rng(4), [observations]
        for _ in range(10):
            steps.append(env.step(_random_actions(env, rng))[0])
        return steps

    with_info, without = episode(), episode(articulation_info=False)
    keep = np.setdiff1d(np.arange(task.FEATURE_DIM), task.ART_INFO_FEATURES)
    assert len(task.ART_INFO_FEATURES) == 9
    for a, b in zip(with_info, without):
        for agent in ("left_hand", "right_hand"):
            np.testing.assert_array_equal(a[agent][keep], b[agent][keep])
            assert not b[agent][task.ART_INFO_FEATURES].any() and a[agent][task.ART_INFO_FEATURES].any()
    with pytest.raises(TypeError, match="articulation_info"):
        artigrasp_v0.parallel_env(articulation_info="no")
