"""D-Grasp task equations (hoi_gym.tasks.dgrasp) against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.grasps import GraspReference
from hoi_gym.grasps import load_reference_set
from hoi_gym.hand import joint_limits, open_pose
from hoi_gym.tasks import dgrasp as dg
from hoi_gym.tasks import imitation as im

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
BASE_W, TIP_W = 63 / 108, 4 * 63 / 108  # 16 keypoints x 3 at 1 + 5 tips x 3 at 4 = 108


def rot_z(angle: float) -> np.ndarray:
    return frames.quat_from_euler_xyz([0.0, 0.0, angle])


def make_goal(**changes) -> dg.DGraspGoal:
    rng = np.random.default_rng(0)
    values = dict(keypoints=rng.uniform(-0.1, 0.1, (21, 3)), finger_pose=np.full(45, 0.1),
                  wrist_pos=np.array([0.0, -0.08, 0.0]), wrist_quat=IDENTITY,
                  target_contacts=np.isin(np.arange(16), [0, 3, 6, 15]))
    return dg.DGraspGoal(**{**values, **changes})


def make_state(goal: dg.DGraspGoal, **changes) -> dg.DGraspState:
    """Hand exactly at the goal: object at (0.1, 0.1, 0.6) turned 90° about z, wrist likewise."""
    object_pos, object_quat = np.array([0.1, 0.1, 0.6]), rot_z(np.pi / 2)
    values = dict(
        qpos=np.concatenate([np.zeros(6), goal.finger_pose]), wrist_vel=np.zeros(6),
        finger_vel=np.zeros(45), wrist_pos=frames.to_world(goal.wrist_pos, object_pos, object_quat),
        wrist_quat=object_quat, object_pos=object_pos, object_quat=object_quat, object_vel=np.zeros(6),
        link_forces=np.zeros(16), keypoints=frames.to_world(goal.keypoints, object_pos, object_quat),
    )
    return dg.DGraspState(**{**values, **changes})


def block(features: np.ndarray, name: str) -> np.ndarray:
    return features[dg.FEATURE_LAYOUT[name]]


# ----------------------------------------------------------------------------------- weights

def test_keypoint_weights_sum_63_tips_4x():
    w = im.keypoint_weights().reshape(21, 3)
    assert np.isclose(w.sum(), 63.0)
    np.testing.assert_allclose(w[:16], BASE_W)
    np.testing.assert_allclose(w[16:], TIP_W)


# ----------------------------------------------------------------------------------- rewards

def test_position_reward_one_keypoint_one_cm():
    offsets = np.zeros((21, 3))
    offsets[3, 1] = 0.01  # a joint
    assert np.isclose(im.position_reward(offsets), -BASE_W * 1e-4)
    offsets[3, 1], offsets[18, 2] = 0.0, -0.01  # a tip, flat layout accepted too
    assert np.isclose(im.position_reward(offsets.ravel()), -TIP_W * 1e-4)
    assert im.position_reward(np.ones((21, 3))) == -10.0  # clipped
    with pytest.raises(ValueError, match="offsets"):
        im.position_reward(np.zeros((20, 3)))


def test_pose_reward_is_norm_not_squared_and_clipped():
    err = np.zeros(48)
    err[[0, 10]] = [3.0, 4.0]
    assert im.pose_reward(err) == -5.0
    assert im.pose_reward(np.full(48, 10.0)) == -10.0


def test_contact_and_impulse_rewards():
    target = np.isin(np.arange(16), [0, 3, 6, 15])
    forces = np.zeros(16)
    forces[[0, 3, 15]] = [0.2, 0.4, 0.6]
    forces[5] = 9.0  # not a target link: counts for neither term
    assert im.contact_reward(target, forces) == 0.75
    assert im.contact_reward(np.zeros(16, bool), forces) == 0.0
    assert np.isclose(im.impulse_reward(target, forces, object_mass=1.0), 1.2)
    assert np.isclose(im.impulse_reward(target, forces, object_mass=0.1), 0.5)  # capped at 5 m_o
    np.testing.assert_array_equal(im.matched_contacts(target, forces), np.isin(np.arange(16), [0, 3, 15]))
    with pytest.raises(ValueError, match="link_forces"):
        im.contact_reward(target, np.zeros(15))


def test_reward_terms_and_weighted_total():
    goal = make_goal()
    forces = np.zeros(16)
    forces[[0, 3]] = 0.3
    state = make_state(goal, object_vel=[0.3, 0.4, 0, 5, 5, 5], wrist_vel=[1, 0, 0, 0, 2, 0],
                       link_forces=forces)
    terms = dg.reward_terms(state, goal, object_mass=0.2)
    expected = dict(position=0.0, pose=0.0, contact=0.5, impulse=0.6, object_velocity=-0.25,
                    wrist_linear_velocity=-1.0, wrist_angular_velocity=-4.0)
    assert terms.keys() == expected.keys() and tuple(terms) == dg.REWARD_TERMS
    for name, value in expected.items():
        assert np.isclose(terms[name], value, atol=1e-12), name
    total, info = dg.reward(terms)
    assert set(info) == {f"reward_{n}" for n in dg.REWARD_TERMS}
    assert np.isclose(info["reward_impulse"], 2.0 * 0.6)
    assert np.isclose(info["reward_wrist_angular_velocity"], 0.5 * -4.0)
    assert np.isclose(total, 1.0 * 0.5 + 2.0 * 0.6 - 0.25 - 0.5 - 2.0)
    total, info = dg.reward(terms, dg.RewardWeights(contact=0.0, impulse=0.0))  # w/o contact reward
    assert info["reward_contact"] == info["reward_impulse"] == 0.0
    assert np.isclose(total, -2.75)
    with pytest.raises(ValueError, match="reward terms"):
        dg.reward({"position": 0.0})


def test_reward_weight_defaults_match_spec():
    assert dg.RewardWeights() == dg.RewardWeights(2.0, 0.1, 1.0, 2.0, 1.0, 0.5, 0.5)


# ---------------------------------------------------------------------------------- features

def test_feature_layout_follows_spec_order_and_sizes():
    sizes = [(n, s.stop - s.start) for n, s in dg.FEATURE_LAYOUT.items()]
    assert [s for _, s in sizes] == [51, 6, 45, 63, 48, 3, 6, 16, 16, 16, 3, 3, 3]
    assert sum(s for _, s in sizes) == dg.FEATURE_DIM == 279
    starts = [s.start for s in dg.FEATURE_LAYOUT.values()]
    stops = [s.stop for s in dg.FEATURE_LAYOUT.values()]
    assert starts == [0] + stops[:-1]
    assert dg.FEATURE_LAYOUT["keypoint_goal"] == slice(102, 165)
    assert dg.FEATURE_LAYOUT["pose_goal"] == slice(165, 213)


def test_features_at_goal_and_known_rotation():
    goal = make_goal()
    forces = np.zeros(16)
    forces[[3, 5]] = [1.5, 2.5]
    state = make_state(goal, object_vel=[0, 1, 0, 0, 0, 2], wrist_vel=[1, 0, 0, 0, 0, 3],
                       link_forces=forces, finger_vel=np.arange(45.0))
    phi = dg.dgrasp_features(state, goal, object_start_pos=[0.1, 0.0, 0.6], table_height=0.5)
    assert phi.shape == (279,) and phi.dtype == np.float32
    np.testing.assert_allclose(block(phi, "qpos"), state.qpos, atol=1e-7)
    # wrist turned +90° about z: world +x is wrist -y, world +y is wrist +x
    np.testing.assert_allclose(block(phi, "wrist_velocity"), [0, -1, 0, 0, 0, 3], atol=1e-7)
    np.testing.assert_allclose(block(phi, "finger_velocity"), np.arange(45.0))
    np.testing.assert_allclose(block(phi, "keypoint_goal"), 0.0, atol=1e-7)  # hand at the label
    np.testing.assert_allclose(block(phi, "pose_goal"), 0.0, atol=1e-7)
    np.testing.assert_allclose(block(phi, "wrist_object_position"), goal.wrist_pos, atol=1e-7)
    np.testing.assert_allclose(block(phi, "object_velocity"), [1, 0, 0, 0, 0, 2], atol=1e-7)
    np.testing.assert_array_equal(block(phi, "target_contacts"), goal.target_contacts)
    np.testing.assert_array_equal(block(phi, "link_forces"), forces)
    np.testing.assert_array_equal(block(phi, "matched_contacts"), np.isin(np.arange(16), [3]))
    np.testing.assert_allclose(block(phi, "object_displacement"), [0.1, 0, 0], atol=1e-7)
    wrist_z = state.wrist_pos[2]
    np.testing.assert_allclose(block(phi, "height_above_table"), [0, 0, wrist_z - 0.5], atol=1e-7)
    np.testing.assert_allclose(block(phi, "object_euler"), 0.0, atol=1e-7)  # wrist and object aligned


def test_feature_goal_blocks_for_a_displaced_hand():
    goal = make_goal()
    at_goal = make_state(goal)
    keypoints = at_goal.keypoints.copy()
    keypoints[3] += [0.01, 0.0, 0.0]  # one joint 1 cm along world +x
    tilt = Rotation.from_euler("x", np.pi / 2)  # wrist tilted 90° about x on top of its 90° about z
    wrist_quat = frames.quat_of(frames.rotation(at_goal.wrist_quat) * Rotation.from_euler("z", 0.3))
    state = make_state(goal, keypoints=keypoints, wrist_quat=wrist_quat,
                       qpos=np.zeros(51))
    phi = dg.dgrasp_features(state, goal, object_start_pos=state.object_pos, table_height=0.5)
    g_x = block(phi, "keypoint_goal").reshape(21, 3)
    expected = frames.rotation(wrist_quat).inv().apply([-0.01, 0.0, 0.0])  # x̄ − x, wrist frame
    np.testing.assert_allclose(g_x[3], expected, atol=1e-7)
    np.testing.assert_allclose(np.delete(g_x, 3, axis=0), 0.0, atol=1e-7)
    g_q = block(phi, "pose_goal")
    np.testing.assert_allclose(g_q[:3], [0, 0, -0.3], atol=1e-6)  # wrist 0.3 rad too far about z
    np.testing.assert_allclose(g_q[3:], 0.1, atol=1e-7)  # fingers 0.1 short of the label
    np.testing.assert_allclose(block(phi, "object_euler"), [0, 0, -0.3], atol=1e-6)
    np.testing.assert_allclose(block(phi, "object_displacement"), 0.0, atol=1e-7)
    tilted = make_state(goal, wrist_quat=frames.quat_of(tilt), object_quat=frames.quat_of(tilt))
    phi = dg.dgrasp_features(tilted, goal, object_start_pos=tilted.object_pos, table_height=0.5)
    height = tilted.wrist_pos[2] - 0.5  # the wrist's y axis is world z
    np.testing.assert_allclose(block(phi, "height_above_table"), [0, height, 0], atol=1e-7)
    terms = dg.reward_terms(state, goal, object_mass=0.1)
    assert np.isclose(terms["position"], -BASE_W * 1e-4)
    assert np.isclose(terms["pose"], -np.sqrt(0.3 ** 2 + 45 * 0.1 ** 2))


def test_pose_error_wraps_the_wrist_angle():
    goal = make_goal(wrist_quat=rot_z(3.0))
    wrist = frames.rotation(rot_z(np.pi / 2)) * Rotation.from_euler("z", -3.0)
    state = make_state(goal, wrist_quat=frames.quat_of(wrist))
    # object-relative wrist at -3.0 rad about z, target +3.0: the short way is 6 - 2 pi
    np.testing.assert_allclose(dg.pose_error(state, goal)[:3], [0, 0, 6.0 - 2 * np.pi], atol=1e-9)


def test_raw_features_layout():
    goal = make_goal()
    state = make_state(goal, object_vel=np.arange(6.0))
    raw = dg.raw_features(state)
    assert raw.shape == (dg.RAW_DIM,) == (138,) and raw.dtype == np.float32
    assert sum(s.stop - s.start for s in dg.RAW_LAYOUT.values()) == 138
    np.testing.assert_allclose(raw[dg.RAW_LAYOUT["object_pose"]],
                               np.concatenate([state.object_pos, state.object_quat]), atol=1e-7)
    np.testing.assert_allclose(raw[dg.RAW_LAYOUT["object_velocity"]], np.arange(6.0))


def test_state_and_goal_shapes_are_checked():
    goal = make_goal()
    with pytest.raises(ValueError, match="DGraspState.keypoints"):
        make_state(goal, keypoints=np.zeros((20, 3)))
    with pytest.raises(ValueError, match="DGraspGoal.finger_pose"):
        make_goal(finger_pose=np.zeros(48))
    with pytest.raises(ValueError, match="object_start_pos"):
        dg.dgrasp_features(make_state(goal), goal, object_start_pos=np.zeros(2), table_height=0.5)


def test_goal_from_reference_is_object_relative():
    object_pos, object_quat = np.array([0.2, 0.1, 0.7]), rot_z(np.pi / 2)
    wrist_quat = frames.quat_of(frames.rotation(object_quat) * Rotation.from_euler("x", 0.4))
    ref = GraspReference("right", "ycb/025_mug", np.full(45, 0.2), [0.2, 0.2, 0.7], wrist_quat,
                         object_pos, object_quat, np.zeros((21, 3)), np.eye(16, dtype=bool)[15])
    goal = dg.DGraspGoal.from_reference(ref)
    np.testing.assert_allclose(goal.wrist_pos, [0.1, 0.0, 0.0], atol=1e-12)  # world +y = object +x
    np.testing.assert_allclose(frames.euler_xyz_from_quat(goal.wrist_quat), [0.4, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(goal.target_contacts, ref.target_contacts)


# ----------------------------------------------------------------------------------- actions

def test_wrist_guidance_follows_the_object():
    wrist_obj = np.array([0.1, 0.0, 0.0])
    np.testing.assert_allclose(dg.wrist_guidance_target(wrist_obj, [1, 2, 3], IDENTITY), [1.1, 2, 3])
    moved = dg.wrist_guidance_target(wrist_obj, [1.0, 2.5, 3.0], rot_z(np.pi / 2))
    np.testing.assert_allclose(moved, [1.0, 2.6, 3.0], atol=1e-12)


def test_pd_targets_scale_and_clip():
    limits = joint_limits("right")
    qpos = (limits[:, 0] + limits[:, 1]) / 2
    base = dg.action_base(qpos, wrist=[0.1, 0.2, 0.3])
    np.testing.assert_array_equal(base[:3], [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(base[3:], qpos[3:])
    q_ref = dg.pd_targets(np.ones(51), base, limits)
    np.testing.assert_allclose(q_ref - base, np.r_[[0.001] * 3, [0.01] * 3, [0.015] * 45], atol=1e-12)
    np.testing.assert_allclose(dg.pd_targets(np.full(51, -7.0), base, limits) - base,
                               -dg.ACTION_SCALE, atol=1e-12)  # actions clipped to [-1, 1]
    at_upper = dg.pd_targets(np.ones(51), limits[:, 1], limits)
    np.testing.assert_array_equal(at_upper, limits[:, 1])  # targets clipped to the joint limits
    np.testing.assert_allclose(dg.pd_targets(np.full(51, -7.0), base, limits, bound=5.0) - base,
                               -5.0 * dg.ACTION_SCALE, atol=1e-12)  # a wider action space
    np.testing.assert_allclose(dg.pd_targets(np.full(51, 7.0), base, limits, bound=20.0) - base,
                               7.0 * dg.ACTION_SCALE, atol=1e-12)
    with pytest.raises(ValueError, match="bound"):
        dg.pd_targets(np.zeros(51), base, limits, bound=0.0)
    np.testing.assert_allclose(dg.action_scale(wrist_pos=0.01)[:3], 0.01)  # w/o wrist guidance
    with pytest.raises(ValueError, match="NaN"):
        dg.pd_targets(np.full(51, np.nan), base, limits)
    with pytest.raises(ValueError, match="action"):
        dg.pd_targets(np.zeros(50), base, limits)
    with pytest.raises(ValueError, match="wrist"):
        dg.action_base(qpos, wrist=np.zeros(4))


# -------------------------------------------------------------------------- motion synthesis

def test_motion_ramps():
    assert dg.motion_ramps(0) == (0.0, 0.0)
    assert dg.motion_ramps(500) == pytest.approx((0.5, 0.25))
    assert dg.motion_ramps(1000) == pytest.approx((1.0, 0.5))
    assert dg.motion_ramps(5000) == (1.0, 1.0)
    with pytest.raises(ValueError):
        dg.motion_ramps(-1)


def test_motion_synthesis_target_moves_wrist_with_object_delta():
    wrist_pos, wrist_quat = np.array([0.0, -0.1, 0.7]), frames.quat_from_euler_xyz([0.3, -0.2, 1.0])
    object_pos, object_quat = np.array([0.0, 0.0, 0.65]), rot_z(0.5)
    goal_pos = object_pos + [0.1, 0.0, 0.2]
    goal_quat = frames.quat_of(Rotation.from_euler("y", 0.4) * frames.rotation(object_quat))

    def target(k):
        return dg.motion_synthesis_target(wrist_pos, wrist_quat, object_pos, object_quat, goal_pos,
                                          goal_quat, k)

    pos, quat = target(1000)
    np.testing.assert_allclose(pos, wrist_pos + [0.1, 0.0, 0.2], atol=1e-12)  # β_p = 1
    expected = Rotation.from_euler("y", 0.2) * frames.rotation(wrist_quat)  # β_r = 0.5: half of 0.4 rad
    assert frames.geodesic_angle(quat, frames.quat_of(expected)) < 1e-9
    pos, quat = target(2000)
    # at β = 1 the object, rigid in the hand, would end at its goal orientation
    carried = frames.rotation(quat) * frames.rotation(wrist_quat).inv() * frames.rotation(object_quat)
    assert frames.geodesic_angle(frames.quat_of(carried), goal_quat) < 1e-9
    pos, quat = target(0)
    np.testing.assert_allclose(pos, wrist_pos)
    assert frames.geodesic_angle(quat, wrist_quat) < 1e-9
    # the object already at its goal orientation: the wrist keeps its own
    _, quat = dg.motion_synthesis_target(wrist_pos, wrist_quat, object_pos, object_quat, goal_pos, object_quat, 1500)
    assert frames.geodesic_angle(quat, wrist_quat) < 1e-12
    with pytest.raises(ValueError, match="goal_quat"):
        dg.motion_synthesis_target(wrist_pos, wrist_quat, object_pos, object_quat, goal_pos, np.zeros(4), 10)


def test_motion_wrist_targets_are_the_module_target_as_rate_limited_euler_angles():
    wrist_pos, euler = np.array([0.0, -0.1, 0.7]), np.array([0.3, -0.2, 1.0])
    object_pos, object_quat = np.array([0.0, 0.0, 0.65]), rot_z(0.5)
    goal_pos, goal_quat = object_pos + [0.1, 0.0, 0.2], frames.quat_of(Rotation.from_euler("y", 0.4)
                                                                       * frames.rotation(object_quat))
    wrist_quat = frames.quat_from_euler_xyz(euler)
    targets = dg.motion_wrist_targets(wrist_pos, wrist_quat, object_pos, object_quat, goal_pos, goal_quat, 1000, euler)
    np.testing.assert_allclose(targets[:3], wrist_pos + [0.1, 0.0, 0.2], atol=1e-12)  # β_p = 1
    # the module turns the wrist 0.2 rad (β_r = 0.5): each Euler target moves at most 0.05 rad
    assert np.all(np.abs(targets[3:] - euler) <= dg.MAX_WRIST_TURN + 1e-12) and np.any(targets[3:] != euler)
    still = dg.motion_wrist_targets(wrist_pos, wrist_quat, object_pos, object_quat, goal_pos, goal_quat, 0, euler)
    np.testing.assert_allclose(still, np.concatenate([wrist_pos, euler]), atol=1e-9)


def test_euler_xyz_near_picks_the_closest_solution():
    euler = np.array([0.5, 2.0, -0.4])  # middle angle beyond pi/2: scipy returns the other solution
    quat = frames.quat_from_euler_xyz(euler)
    assert not np.allclose(frames.euler_xyz_from_quat(quat), euler)
    np.testing.assert_allclose(dg.euler_xyz_near(quat, euler + 0.05), euler, atol=1e-9)
    wrapped = np.array([3.0, 0.1, -3.0])
    near = dg.euler_xyz_near(frames.quat_from_euler_xyz(wrapped), [-3.1, 0.1, 3.1])
    np.testing.assert_allclose(near, wrapped + [-2 * np.pi, 0, 2 * np.pi], atol=1e-9)


def test_grasp_success_needs_the_thumb_and_half_the_targets():
    achieved = np.zeros(16, bool)
    achieved[[0, 3]] = True
    assert not dg.grasp_success(achieved, 1.0)  # no thumb link
    achieved[15] = True
    assert dg.grasp_success(achieved, 0.5) and not dg.grasp_success(achieved, 0.49)


def test_start_pose_rules():
    ref = load_reference_set("ycb", "right", "train")[0]
    limits = joint_limits("right")
    start = ref.qpos.copy()
    start[:3] += (0.0, 0.04, 0.0)
    ref = ref.replace(start_qpos=start)
    rng = np.random.default_rng(0)
    q = dg.start_pose("pregrasp", ref, ref.object_pos, limits, rng, noise_pos=0.02, noise_rot=0.05, lift=0.01)
    assert q[2] == pytest.approx(start[2] + 0.01)
    assert np.all(np.abs(q[:2] - start[:2]) <= 0.02) and np.all(np.abs(q[3:] - np.clip(start, *limits.T)[3:]) <= 0.05 + 1e-12)
    assert np.abs(q[6:] - start[6:]).max() > 0  # the fingers get noise too
    centre = ref.wrist_pos + np.array([0.0, 0.0, -0.1])  # the object 10 cm below the wrist
    q = dg.start_pose("open", ref, centre, limits, rng, noise_pos=0.0, noise_rot=0.0, distance=0.1)
    np.testing.assert_allclose(q[:3], ref.qpos[:3] + [0.0, 0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(q[6:], np.clip(open_pose(), *limits[6:].T))


def test_sample_goal_stays_in_its_set():
    rng = np.random.default_rng(1)
    pos, quat = np.array([0.1, 0.2, 0.5]), np.array([1.0, 0.0, 0.0, 0.0])
    for name, r in dg.GOAL_RANGES.items():
        for _ in range(200):
            goal, turn = dg.sample_goal(rng, pos, quat, name)
            assert np.hypot(*(goal - pos)[:2]) <= r["xy"] + 1e-12 and r["z"][0] <= goal[2] - pos[2] <= r["z"][1]
            assert frames.geodesic_angle(turn, quat) <= r["rotation"] + 1e-9


def test_rate_limited_euler():
    np.testing.assert_allclose(dg.rate_limited_euler(np.zeros(3), np.array([0.2, -0.01, -3.0])), [0.05, -0.01, -0.05])
