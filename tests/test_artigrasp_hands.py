"""The batched per-step work of the ArtiGrasp hands (HandsReader, tasks.artigrasp_hands) gives the
per-hand functions' values to the bit, on the parallel env's states and on random ones."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.envs import artigrasp_v0
from hoi_gym.envs.artigrasp_core import ArticulationReader
from hoi_gym.envs.hand_state import HandReader, HandsReader
from hoi_gym.tasks import artigrasp as task
from hoi_gym.tasks import artigrasp_hands as hands
from hoi_gym.tasks import dgrasp
from hoi_gym.tasks.dgrasp import DGraspState

def _stack(states: list[DGraspState]) -> hands.HandsState:
    return hands.HandsState(*[np.stack([getattr(s, name) for s in states]) for name in hands.HandsState._fields])


def _random_state(rng: np.random.Generator, like: DGraspState) -> DGraspState:
    """A state near ``like`` (a real one: keypoints near the hand), every value moved at random."""
    quats = [frames.quat_of(frames.rotation(q) * Rotation.from_rotvec(rng.normal(0, 0.5, 3)))
             for q in (like.wrist_quat, like.object_quat)]
    forces = np.where(rng.uniform(size=16) < 0.5, 0.0, rng.uniform(0, 0.2, 16))
    return DGraspState(qpos=like.qpos + rng.normal(0, 0.1, 51), wrist_vel=rng.normal(0, 0.3, 6),
                       finger_vel=rng.normal(0, 1, 45), wrist_pos=like.wrist_pos + rng.normal(0, 0.02, 3),
                       wrist_quat=quats[0], object_pos=like.object_pos + rng.normal(0, 0.02, 3), object_quat=quats[1],
                       object_vel=rng.normal(0, 0.3, 6), link_forces=forces,
                       keypoints=like.keypoints + rng.normal(0, 0.01, (21, 3)))


@pytest.fixture(scope="module")
def episode():
    """The parallel env after some steps of random actions, both roles' contact bodies, the per-hand readers."""
    env = artigrasp_v0.parallel_env(objects=("arctic/ketchup",))
    env.reset(seed=3, options={"roles": {"left_hand": "grasp", "right_hand": "articulate"}})
    rng = np.random.default_rng(3)
    for _ in range(40):
        env.step({a: rng.uniform(-1, 1, 51).astype(np.float32) for a in env.agents})
    cores = [env.cores[a] for a in env.possible_agents]
    readers = [HandReader(env.scene, c.side, c.part_body, c.contact_bodies) for c in cores]
    yield env, cores, readers
    env.close()


def test_hands_reader_reads_each_hand_as_its_hand_reader_and_the_object_as_its_reader(episode):
    env, cores, readers = episode
    articulation = ArticulationReader(env.scene, cores[0].asset)
    both = HandsReader(env.scene, [c.side for c in cores], [c.part_body for c in cores],
                       [c.contact_bodies for c in cores], articulation.index)
    (state, values), singles = both.state(), [r.state() for r in readers]
    for name in hands.HandsState._fields:
        np.testing.assert_array_equal(getattr(state, name), np.stack([getattr(s, name) for s in singles]), name)
        assert getattr(state, name).flags.c_contiguous, name
    np.testing.assert_array_equal(both.joints, [c.scene.hands[c.side].qpos for c in cores])
    read, expected = articulation.state_of(values), articulation.state()
    for name in ("base_pos", "base_quat", "base_vel", "angle", "angle_velocity", "hinge_point", "hinge_axis", "mass"):
        np.testing.assert_array_equal(getattr(read, name), getattr(expected, name), name)
    assert HandsReader(env.scene, ["left"], [cores[0].part_body], [cores[0].contact_bodies]).state()[1] is None


@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_batched_goal_errors_features_and_reward_terms_equal_the_per_hand_ones(episode, seed):
    env, cores, readers = episode
    singles = [r.state() for r in readers]
    if seed is not None:
        rng = np.random.default_rng(seed)
        singles = [_random_state(rng, s) for s in singles]
    obj, goals = env.articulation_state(), [c.goal for c in cores]
    for roles in ((task.Role.GRASP, task.Role.ARTICULATE), (task.Role.HOLD_STATIC, task.Role.MOTION)):
        goal, state = hands.HandsGoal.of(goals, roles), _stack(singles)
        errors = hands.goal_errors(state, goal)
        per_hand = [dgrasp.goal_errors(s, g.grasp) for s, g in zip(singles, goals)]
        for field, value in zip(errors._fields, errors):
            np.testing.assert_array_equal(value, np.stack([getattr(e, field) for e in per_hand]), field)
        np.testing.assert_array_equal(hands.features(state, goal, obj, errors),
                                      [task.artigrasp_features(s, g, obj, e) for s, g, e in zip(singles, goals, per_hand)])
        ratios = hands.contact_ratios(goal, errors)
        assert ratios == [task.imitation.contact_reward_unchecked(g.grasp.target_contacts, e.matched)
                          for g, e in zip(goals, per_hand)]
        starts = [c.base_start + 0.01 for c in cores]
        terms = hands.reward_terms(state, goal, obj, [s.tolist() for s in starts], 5.0, errors, ratios)
        assert terms == [task.reward_terms_unchecked(r, s, g, obj, b, 5.0, e)
                         for r, s, g, b, e in zip(roles, singles, goals, starts, per_hand)]
        assert [t == task.NO_TERMS for t in terms] == [r is task.Role.HOLD_STATIC for r in roles]


def test_a_mid_episode_change_of_a_hand_restacks_its_task(episode):
    env, cores, _ = episode
    right = env.cores["right_hand"]
    grasp = env.pool.references(right.asset.name, "right", "grasp")[0]
    env.set_reference("right_hand", grasp, "grasp")  # contacts on both parts now, reward terms of GRASP, guided
    _, rewards, _, _, infos = env.step({a: np.zeros(51, np.float32) for a in env.agents})
    hand = HandReader(env.scene, "right", right.part_body, right.contact_bodies).state()
    expected = task.reward_terms_unchecked(task.Role.GRASP, hand, right.goal, env.articulation_state(), right.base_start,
                                           env.config.impulse_cap_per_kg, dgrasp.goal_errors(hand, right.grasp_goal))
    total, weighted = task.reward_unchecked(expected, task.weight_values(env.config.reward_weights))
    assert rewards["right_hand"] == total and infos["right_hand"]["reward_angle"] == 0.0
    assert {k: infos["right_hand"][k] for k in weighted} == weighted
