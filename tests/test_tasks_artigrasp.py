"""ArtiGrasp task equations (hoi_gym.tasks.artigrasp) and metrics (hoi_gym.metrics, SPEC §2)
against hand-computed cases."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoi_gym import frames, metrics
from hoi_gym.objects import load_articulated
from hoi_gym.sim import ArticulatedObject, build_scene
from hoi_gym.tasks import artigrasp as ag
from hoi_gym.tasks import dgrasp as dg

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
TARGETS = [0, 3, 6, 15]  # target contact links of the test goal
MASSES = dict(top_mass=0.3, base_mass=0.9)


def rot(axis: str, angle: float) -> np.ndarray:
    return frames.quat_of(Rotation.from_euler(axis, angle))


def make_obj(**changes) -> ag.ArticulationState:
    """A lid: base at (0.1, 0.2, 0.5) turned 90° about z, hinge along base −y through
    (−0.1, 0, 0.05), open 0.6 rad, at rest."""
    values = dict(base_pos=np.array([0.1, 0.2, 0.5]), base_quat=rot("z", np.pi / 2), base_vel=np.zeros(6),
                  angle=0.6, angle_velocity=0.0, axis=np.array([0.0, -1.0, 0.0]),
                  anchor=np.array([-0.1, 0.0, 0.05]), **MASSES)
    return ag.ArticulationState(**{**values, **changes})


def top_pose(obj: ag.ArticulationState) -> tuple[np.ndarray, np.ndarray]:
    return ag.part_pose("top", obj.base_pos, obj.base_quat, obj.axis, obj.anchor, obj.angle)


def make_goal(angle: float = 0.6) -> ag.ArtiGraspGoal:
    rng = np.random.default_rng(0)
    grasp = dg.DGraspGoal(keypoints=rng.uniform(-0.1, 0.1, (21, 3)), finger_pose=np.full(45, 0.1),
                          wrist_pos=np.array([0.0, -0.08, 0.02]), wrist_quat=rot("x", 0.4),
                          target_contacts=np.isin(np.arange(16), TARGETS))
    return ag.ArtiGraspGoal(grasp, "top", angle)


def make_hand(goal: ag.ArtiGraspGoal, obj: ag.ArticulationState, **changes) -> dg.DGraspState:
    """The hand exactly at its goal on the lid (the top), everything at rest, no contact."""
    pos, quat = top_pose(obj)
    g = goal.grasp
    wrist_quat = frames.quat_of(frames.rotation(quat) * frames.rotation(g.wrist_quat))
    values = dict(qpos=np.concatenate([np.zeros(6), g.finger_pose]), wrist_vel=np.zeros(6), finger_vel=np.zeros(45),
                  wrist_pos=frames.to_world(g.wrist_pos, pos, quat), wrist_quat=wrist_quat, object_pos=pos,
                  object_quat=quat, object_vel=np.zeros(6), link_forces=np.zeros(16),
                  keypoints=frames.to_world(g.keypoints, pos, quat))
    return dg.DGraspState(**{**values, **changes})


def block(features: np.ndarray, name: str) -> np.ndarray:
    return features[ag.FEATURE_LAYOUT[name]]


def in_frame(vector, quat) -> np.ndarray:
    """A world vector in the frame of orientation ``quat``, by scipy."""
    return frames.rotation(quat).inv().apply(vector)


# ------------------------------------------------------------------------------------ geometry

def test_hinge_line_turns_and_moves_with_the_base():
    point, axis = ag.hinge_line([1.0, 2.0, 3.0], rot("z", np.pi / 2), [1.0, 0.0, 0.0], [0.1, 0.0, 0.0])
    np.testing.assert_allclose(point, [1.0, 2.1, 3.0], atol=1e-12)
    np.testing.assert_allclose(axis, [0.0, 1.0, 0.0], atol=1e-12)


def test_part_pose_base_is_the_base_and_the_top_turns_about_the_hinge():
    base_pos, base_quat = np.array([1.0, 2.0, 3.0]), rot("z", 0.3)
    pos, quat = ag.part_pose("base", base_pos, base_quat, [0, 0, 1], [0.1, 0, 0], 1.0)
    np.testing.assert_allclose(pos, base_pos)
    np.testing.assert_allclose(quat, base_quat)
    pos, quat = ag.part_pose("top", base_pos, base_quat, [0, 0, 1], [0.1, 0, 0], 0.0)
    np.testing.assert_allclose(pos, base_pos, atol=1e-12)
    assert frames.geodesic_angle(quat, base_quat) < 1e-9
    # base at the origin: the top's origin swings 90° about the vertical line x = 0.1
    pos, quat = ag.part_pose("top", np.zeros(3), IDENTITY, [0, 0, 1], [0.1, 0, 0], np.pi / 2)
    np.testing.assert_allclose(pos, [0.1, -0.1, 0.0], atol=1e-12)
    assert frames.geodesic_angle(quat, rot("z", np.pi / 2)) < 1e-9
    with pytest.raises(ValueError, match="part"):
        ag.part_pose("lid", np.zeros(3), IDENTITY, [0, 0, 1], [0, 0, 0], 0.0)


def test_part_pose_is_the_simulated_top_body():
    asset = load_articulated("arctic/laptop")
    base_pos, base_quat = np.array([0.2, -0.1, 0.6]), rot("xyz", [0.3, -0.2, 1.1])
    scene = build_scene([ArticulatedObject(asset, pos=tuple(base_pos), quat=tuple(base_quat), fixed_base=True)])
    idx = scene.parts[asset.name]
    scene.data.qpos[idx.hinge_qpos] = 1.2
    mujoco.mj_kinematics(scene.model, scene.data)
    pos, quat = ag.part_pose("top", base_pos, base_quat, asset.axis, asset.anchor, 1.2)
    np.testing.assert_allclose(pos, scene.data.xpos[idx.top], atol=1e-9)
    assert frames.geodesic_angle(quat, scene.data.xquat[idx.top]) < 1e-7


def test_base_pose_inverts_part_pose():
    # by hand: the top of a base at the origin, 90° open about the line x = 0.1, is at (0.1, -0.1, 0)
    pos, quat = ag.base_pose("top", [0.1, -0.1, 0.0], rot("z", np.pi / 2), [0, 0, 1], [0.1, 0, 0], np.pi / 2)
    np.testing.assert_allclose(pos, np.zeros(3), atol=1e-12)
    assert frames.geodesic_angle(quat, IDENTITY) < 1e-9
    base_pos, base_quat = np.array([0.2, -0.1, 0.6]), rot("xyz", [0.3, -0.2, 1.1])
    axis, anchor = np.array([0.0, -1.0, 0.0]), np.array([-0.1, 0.0, 0.05])
    for part in ("base", "top"):
        pos, quat = ag.base_pose(part, *ag.part_pose(part, base_pos, base_quat, axis, anchor, 0.8), axis, anchor, 0.8)
        np.testing.assert_allclose(pos, base_pos, atol=1e-12)
        assert frames.geodesic_angle(quat, base_quat) < 1e-9
    with pytest.raises(ValueError, match="part"):
        ag.base_pose("lid", np.zeros(3), IDENTITY, axis, anchor, 0.0)


def test_target_angle_is_uniform_for_the_articulating_hand_and_zero_otherwise():
    rng = np.random.default_rng(0)
    angles = [ag.target_angle(rng, "articulate", (0.0, np.pi)) for _ in range(200)]
    assert 0.5 <= min(angles) and max(angles) <= 1.5 and np.std(angles) > 0.2
    assert ag.target_angle(rng, ag.Role.ARTICULATE, (0.0, 1.0)) <= 1.0  # clipped into the limits
    assert all(ag.target_angle(rng, role, (0.0, np.pi)) == 0.0 for role in ("grasp", "hold_static", "motion"))
    with pytest.raises(ValueError, match="role"):
        ag.target_angle(rng, "open", (0.0, np.pi))
    with pytest.raises(ValueError, match="low <= high"):
        ag.target_angle(rng, "articulate", (0.0, np.pi), (1.5, 0.5))


def test_closest_point_on_axis_by_hand():
    np.testing.assert_allclose(ag.closest_point_on_axis([1.0, 2.0, 3.0], [0, 0, 1], [0, 0, 1]), [0, 0, 3])
    diagonal = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    np.testing.assert_allclose(ag.closest_point_on_axis([1.0, 0.0, 0.0], [0, 0, 0], diagonal), [0.5, 0.5, 0.0],
                               atol=1e-12)
    with pytest.raises(ValueError, match="unit"):
        ag.closest_point_on_axis([1.0, 0.0, 0.0], [0, 0, 0], [1.0, 1.0, 0.0])


def test_hinge_in_wrist_turns_with_the_wrist():
    wrist = np.array([0.3, 0.4, 0.5])
    axis, to_axis, distance = ag.hinge_in_wrist(wrist, IDENTITY, np.zeros(3), [0, 0, 1])
    np.testing.assert_allclose(axis, [0, 0, 1])
    np.testing.assert_allclose(to_axis, [-0.3, -0.4, 0.0])
    assert distance == pytest.approx(0.5)  # sqrt(0.3² + 0.4²)
    # the wrist turned +90° about x sees world z as its +y, and (x, y, z) as (x, z, −y)
    axis, to_axis, distance = ag.hinge_in_wrist(wrist, rot("x", np.pi / 2), np.zeros(3), [0, 0, 1])
    np.testing.assert_allclose(axis, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(to_axis, [-0.3, 0.0, 0.4], atol=1e-12)
    assert distance == pytest.approx(0.5)
    # any turn: R_wᵀ a; the distance is the point-line distance |(w − p) × a|
    quat, a = rot("xyz", [0.7, -0.4, 2.0]), np.array([2.0, -1.0, 2.0]) / 3
    point = np.array([0.1, 0.0, -0.2])
    axis, to_axis, distance = ag.hinge_in_wrist(wrist, quat, point, a)
    np.testing.assert_allclose(axis, in_frame(a, quat), atol=1e-12)
    assert distance == pytest.approx(np.linalg.norm(np.cross(wrist - point, a)))
    np.testing.assert_allclose(np.linalg.norm(to_axis), distance)
    assert abs(frames.rotation(quat).apply(to_axis).dot(a)) < 1e-12  # at right angles to the hinge


def test_articulation_state_checks_and_derives_the_world_hinge():
    obj = make_obj()
    np.testing.assert_allclose(obj.hinge_axis, [1.0, 0.0, 0.0], atol=1e-12)  # base −y, turned 90° about z
    np.testing.assert_allclose(obj.hinge_point, [0.1, 0.1, 0.55], atol=1e-12)
    assert obj.mass == pytest.approx(1.2)
    with pytest.raises(ValueError, match="axis.*unit"):
        make_obj(axis=[0.0, -2.0, 0.0])
    with pytest.raises(ValueError, match="top_mass"):
        make_obj(top_mass=-0.1)
    with pytest.raises(ValueError, match="base_vel"):
        make_obj(base_vel=np.zeros(3))
    asset = load_articulated("arctic/laptop")
    from_asset = ag.ArticulationState.from_asset(asset, np.zeros(3), IDENTITY, np.zeros(6), 0.5, 0.0)
    assert (from_asset.top_mass, from_asset.base_mass) == (asset.top.mass, asset.base.mass)
    np.testing.assert_allclose(from_asset.hinge_axis, asset.axis)


def test_trusted_state_and_unchecked_terms_equal_the_checked_ones():
    obj = make_obj(base_vel=np.arange(6) * 0.1, angle_velocity=0.3)
    fields = ("base_pos", "base_quat", "base_vel", "angle", "angle_velocity", "axis", "anchor", "top_mass", "base_mass")
    trusted = ag.ArticulationState.trusted(*(getattr(obj, f) for f in fields[:2]), frames.matrix(obj.base_quat),
                                           *(getattr(obj, f) for f in fields[2:]))
    for name in (*fields, "hinge_point", "hinge_axis"):  # bit for bit
        assert np.array_equal(getattr(trusted, name), getattr(obj, name)), name
    goal = make_goal()
    forces = np.where(np.isin(np.arange(16), TARGETS[:2]), 0.4, 0.0)
    hand = make_hand(goal, obj, link_forces=forces, wrist_vel=np.full(6, 0.2), object_vel=np.full(6, -0.1))
    errors = dg.goal_errors(hand, goal.grasp)
    start = obj.base_pos - [0.05, 0.0, 0.0]
    for role in ag.Role:
        terms = ag.reward_terms(role, hand, goal, obj, start)
        unchecked = ag.reward_terms_unchecked(role, hand, goal, obj, start, ag.IMPULSE_CAP_PER_KG, errors)
        assert tuple(terms.values()) == unchecked and tuple(terms) == ag.REWARD_TERMS
        assert ag.reward(terms) == ag.reward_unchecked(unchecked, ag.weight_values(ag.RewardWeights()))
    assert any(ag.reward_terms_unchecked(ag.Role.ARTICULATE, hand, goal, obj, start, 5.0, errors))


def test_goal_checks_its_part_and_angle():
    grasp = make_goal().grasp
    with pytest.raises(ValueError, match="part"):
        ag.ArtiGraspGoal(grasp, "lid", 0.5)
    with pytest.raises(ValueError, match="angle"):
        ag.ArtiGraspGoal(grasp, "top", float("nan"))
    with pytest.raises(TypeError, match="DGraspGoal"):
        ag.ArtiGraspGoal(None, "top", 0.5)


# ------------------------------------------------------------------------------------- features

def test_feature_layout_is_contiguous_and_276_long():
    slices = list(ag.FEATURE_LAYOUT.values())
    assert slices[0].start == 0 and slices[-1].stop == ag.FEATURE_DIM == 276
    assert all(a.stop == b.start for a, b in zip(slices, slices[1:]))
    sizes = {name: s.stop - s.start for name, s in ag.FEATURE_LAYOUT.items()}
    assert sizes["finger_qpos"] == sizes["finger_velocity"] == 45 and sizes["keypoint_goal"] == 63
    assert sizes["pose_goal"] == 48 and sizes["angle_goal"] == 1
    obj, goal = make_obj(), make_goal()
    features = ag.artigrasp_features(make_hand(goal, obj), goal, obj)
    assert features.shape == (276,) and features.dtype == np.float32


def test_features_at_the_goal():
    obj, goal = make_obj(), make_goal(angle=1.1)
    hand = make_hand(goal, obj)
    f = ag.artigrasp_features(hand, goal, obj)
    np.testing.assert_allclose(block(f, "keypoint_goal"), 0.0, atol=1e-6)
    np.testing.assert_allclose(block(f, "pose_goal"), 0.0, atol=1e-6)
    np.testing.assert_allclose(block(f, "finger_qpos"), 0.1, rtol=1e-6)
    assert block(f, "angle_goal")[0] == pytest.approx(0.5) and block(f, "angle")[0] == pytest.approx(0.6)
    np.testing.assert_array_equal(block(f, "target_contacts"), np.isin(np.arange(16), TARGETS))
    np.testing.assert_array_equal(block(f, "contact_goal"), np.isin(np.arange(16), TARGETS))  # none touching
    assert (block(f, "top_mass")[0], block(f, "base_mass")[0]) == pytest.approx((0.3, 0.9))
    # the wrist sits at the goal's wrist in the top frame: wrist − top = R_g (0, −0.08, 0.02) seen from the wrist
    np.testing.assert_allclose(block(f, "wrist_part_position"),
                               in_frame(goal.grasp.wrist_pos, goal.grasp.wrist_quat), atol=1e-6)


def test_features_blocks_by_hand():
    obj, goal = make_obj(angle_velocity=0.7), make_goal()
    rest = make_hand(goal, obj)
    wrist_vel, part_vel = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 2.0]), np.array([0.0, 0.0, 1.0, 0.5, 0.0, 0.0])
    forces = np.zeros(16)
    forces[[3, 5]] = [2.0, 1.0]
    hand = make_hand(goal, obj, wrist_vel=wrist_vel, object_vel=part_vel, link_forces=forces,
                     wrist_pos=rest.wrist_pos + [0.01, 0.0, 0.0], keypoints=rest.keypoints + [0.01, 0.0, 0.0])
    f = ag.artigrasp_features(hand, goal, obj)
    part_quat = hand.object_quat
    np.testing.assert_allclose(block(f, "wrist_velocity"),
                               np.concatenate([in_frame(wrist_vel[:3], part_quat), in_frame(wrist_vel[3:], part_quat)]),
                               atol=1e-6)
    relative = part_vel - wrist_vel
    np.testing.assert_allclose(block(f, "part_velocity"), np.concatenate(
        [in_frame(relative[:3], hand.wrist_quat), in_frame(relative[3:], hand.wrist_quat)]), atol=1e-6)
    np.testing.assert_allclose(block(f, "wrist_part_position"),
                               in_frame(hand.wrist_pos - hand.object_pos, hand.wrist_quat), atol=1e-6)
    assert block(f, "angle_velocity")[0] == pytest.approx(0.7)
    np.testing.assert_allclose(block(f, "link_forces"), forces)
    axis, to_axis, distance = ag.hinge_in_wrist(hand.wrist_pos, hand.wrist_quat, obj.hinge_point, obj.hinge_axis)
    np.testing.assert_allclose(block(f, "axis_direction"), axis, atol=1e-6)
    np.testing.assert_allclose(block(f, "wrist_to_axis"), to_axis, atol=1e-6)
    assert block(f, "axis_distance")[0] == pytest.approx(distance, rel=1e-6)
    # the hand moved 1 cm along world x: every keypoint target is 1 cm behind, seen from the wrist
    offsets = block(f, "keypoint_goal").reshape(21, 3)
    np.testing.assert_allclose(offsets, np.tile(in_frame([-0.01, 0.0, 0.0], hand.wrist_quat), (21, 1)), atol=1e-6)
    # c̄ − c: +1 where a target link does not touch, 0 where it does (3), −1 where another link does (5)
    expected = np.isin(np.arange(16), TARGETS).astype(float)
    expected[5] = -1.0
    expected[3] = 0.0
    np.testing.assert_array_equal(block(f, "contact_goal"), expected)


def test_features_take_goal_errors_once_computed():
    obj, goal = make_obj(), make_goal()
    hand = make_hand(goal, obj, wrist_pos=make_hand(goal, obj).wrist_pos + 0.02)
    errors = dg.goal_errors(hand, goal.grasp)
    np.testing.assert_array_equal(ag.artigrasp_features(hand, goal, obj, errors), ag.artigrasp_features(hand, goal, obj))


# -------------------------------------------------------------------------------------- rewards

def touching_targets() -> np.ndarray:
    forces = np.zeros(16)
    forces[TARGETS] = 0.5
    return forces


def test_reward_weights_are_specs():
    w = ag.RewardWeights()
    assert (w.position, w.pose, w.contact, w.impulse) == (3.0, 0.2, 1.5, 1.5)
    assert (w.object_velocity, w.wrist_linear_velocity, w.wrist_angular_velocity) == (0.5, 0.5, 0.2)
    assert (w.angle, w.base_displacement) == (1.5, 0.2)
    assert all(0.2 <= v <= 0.5 for v in (w.angle_velocity, w.base_linear_velocity, w.base_angular_velocity))
    assert ag.REWARD_TERMS[:len(ag.IMITATION_TERMS)] == ag.IMITATION_TERMS


def test_reward_terms_at_the_goal():
    obj, goal = make_obj(), make_goal(angle=0.6)
    hand = make_hand(goal, obj, link_forces=touching_targets())
    terms = ag.reward_terms("articulate", hand, goal, obj, obj.base_pos)
    assert list(terms) == list(ag.REWARD_TERMS)
    assert terms["position"] == pytest.approx(0.0, abs=1e-12)
    assert terms["pose"] == pytest.approx(0.0, abs=1e-9)
    assert terms["contact"] == 1.0 and terms["impulse"] == pytest.approx(2.0)  # 4 links x 0.5, under the cap
    for name in ag.REWARD_TERMS[4:]:
        assert terms[name] == 0.0, name


def test_reward_terms_signs_by_hand():
    obj = make_obj(angle=0.2, angle_velocity=2.0, base_vel=[1.0, 2.0, 2.0, 0.0, 0.0, 3.0])
    goal = make_goal(angle=0.6)
    hand = make_hand(goal, obj, wrist_vel=[0.0, 3.0, 0.0, 0.0, 1.0, 0.0], object_vel=[0.0, 3.0, 2.0, 0.0, 0.0, 0.0])
    terms = ag.reward_terms(ag.Role.ARTICULATE, hand, goal, obj, obj.base_pos - [0.1, 0.0, 0.0])
    assert terms["angle"] == pytest.approx(-0.4)
    assert terms["angle_velocity"] == pytest.approx(-4.0)
    assert terms["base_displacement"] == pytest.approx(-0.01)
    assert terms["base_linear_velocity"] == pytest.approx(-9.0) and terms["base_angular_velocity"] == pytest.approx(-9.0)
    assert terms["object_velocity"] == pytest.approx(-4.0)  # part − wrist = (0, 0, 2)
    assert terms["wrist_linear_velocity"] == pytest.approx(-9.0) and terms["wrist_angular_velocity"] == pytest.approx(-1.0)
    assert terms["contact"] == 0.0 and terms["impulse"] == 0.0
    # the same error the other way round costs the same; a huge one is clipped at −10
    assert ag.reward_terms("articulate", hand, make_goal(angle=-0.2), obj, obj.base_pos)["angle"] == pytest.approx(-0.4)
    assert ag.reward_terms("articulate", hand, make_goal(angle=30.0), obj, obj.base_pos)["angle"] == -10.0


def test_impulse_is_capped_at_five_times_both_masses():
    obj, goal = make_obj(), make_goal()
    forces = np.zeros(16)
    forces[TARGETS] = 100.0
    forces[1] = 1000.0  # not a target link: does not count
    terms = ag.reward_terms("grasp", make_hand(goal, obj, link_forces=forces), goal, obj, obj.base_pos)
    assert terms["impulse"] == pytest.approx(5.0 * (0.3 + 0.9))


def test_roles_choose_their_terms():
    obj = make_obj(angle=0.2, angle_velocity=1.0, base_vel=np.ones(6))
    goal = make_goal(angle=0.6)
    rest = make_hand(goal, obj)
    hand = make_hand(goal, obj, wrist_vel=np.ones(6), object_vel=np.full(6, 2.0), link_forces=touching_targets(),
                     keypoints=rest.keypoints + 0.01, qpos=rest.qpos + 0.1)
    start = obj.base_pos + 0.1
    nonzero = {role: {n for n, v in ag.reward_terms(role, hand, goal, obj, start).items() if v != 0.0} for role in ag.Role}
    assert nonzero[ag.Role.ARTICULATE] == set(ag.REWARD_TERMS)
    assert nonzero[ag.Role.GRASP] == set(ag.REWARD_TERMS) - {"angle", "angle_velocity"}
    assert nonzero[ag.Role.MOTION] == set(ag.IMITATION_TERMS)
    assert nonzero[ag.Role.HOLD_STATIC] == set()
    assert {role: frozenset(terms) for role, terms in nonzero.items()} == ag.ROLE_TERMS
    with pytest.raises(ValueError, match="role"):
        ag.reward_terms("wave", hand, goal, obj, start)


def test_reward_weights_terms_and_clips_the_total():
    zero = dict.fromkeys(ag.REWARD_TERMS, 0.0)
    total, weighted = ag.reward({**zero, "position": -1.0, "contact": 1.0, "angle": -0.5})
    assert total == pytest.approx(-3.0 + 1.5 - 0.75)
    assert weighted["reward_position"] == -3.0 and weighted["reward_angle"] == -0.75
    assert set(weighted) == {f"reward_{n}" for n in ag.REWARD_TERMS}
    assert ag.reward({**zero, "impulse": 100.0})[0] == 10.0
    assert ag.reward(dict.fromkeys(ag.REWARD_TERMS, -10.0))[0] == -10.0
    assert ag.reward({**zero, "pose": -1.0}, ag.RewardWeights(pose=2.0))[0] == -2.0
    with pytest.raises(ValueError, match="keys"):
        ag.reward({"position": 0.0})


# --------------------------------------------------------------------------- evaluation targets

def test_articulation_targets_and_relocation_goals():
    assert ag.ARTICULATION_TARGETS == (0.5, 0.75, 1.0, 1.25, 1.5)
    pos, quat = np.array([0.0, 0.1, 0.5]), rot("z", 0.4)
    goal_pos, goal_quat = ag.relocation_goals(7, pos, quat)
    assert goal_pos.shape == (30, 3) and goal_quat.shape == (30, 4)
    again = ag.relocation_goals(7, pos, quat)
    np.testing.assert_array_equal(goal_pos, again[0])
    np.testing.assert_array_equal(goal_quat, again[1])
    assert not np.allclose(goal_pos, ag.relocation_goals(8, pos, quat)[0])
    r = ag.RELOCATION_RANGE
    assert np.all(np.linalg.norm(goal_pos[:, :2] - pos[:2], axis=1) <= r["xy"])
    assert np.all((goal_pos[:, 2] - pos[2] >= r["z"][0]) & (goal_pos[:, 2] - pos[2] <= r["z"][1]))
    assert all(frames.geodesic_angle(q, quat) <= r["rotation"] + 1e-9 for q in goal_quat)
    assert np.all(goal_pos[:, 2] - pos[2] > metrics.LIFT_M)  # every goal is a lift Suc.G can see


# -------------------------------------------------------------------------------------- metrics

def heights(*z: float) -> np.ndarray:
    """A base track that only moves up and down."""
    return np.column_stack([np.zeros(len(z)), np.zeros(len(z)), z])


def test_lift_success():
    assert metrics.lift_success(heights(0.0, 0.05, 0.2, 0.2))
    assert not metrics.lift_success(heights(0.0, 0.05, 0.1, 0.1))  # exactly 0.1 m is not more than 0.1
    assert not metrics.lift_success(heights(0.5, 0.7, 0.7, 0.5))  # dropped at the last step
    assert metrics.lift_success(heights(0.5, 0.7, 0.55, 0.7))  # judged at the end, as the reference
    assert not metrics.lift_success(heights(0.0))
    with pytest.raises(ValueError, match="base_pos"):
        metrics.lift_success(np.zeros((0, 3)))


def test_articulation_success_and_slip():
    assert metrics.articulation_success([0.0, 0.2, 0.31])
    assert not metrics.articulation_success([0.0, 0.2, 0.3])  # exactly 0.3 rad is not more than 0.3
    assert metrics.articulation_success([1.0, 0.8, 0.6])  # closing counts the same
    assert metrics.articulation_success([0.2, 0.8, 0.9])  # from its start angle
    # slips: fell back at the last step, fell open past 2 rad, base knocked 0.5 m away
    assert metrics.articulation_slipped([0.0, 0.9, 0.1]) and not metrics.articulation_success([0.0, 0.9, 0.1])
    assert metrics.articulation_slipped([0.0, 1.5, 2.1])
    assert metrics.articulation_success([0.0, 1.5, 2.0])
    knocked = np.array([[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.5, 0.0, 0.5]])
    assert metrics.articulation_slipped([0.0, 0.5, 0.9], knocked)
    assert not metrics.articulation_slipped([0.0, 0.5, 0.9], knocked * [0.7, 1.0, 1.0])  # 0.35 m
    assert not metrics.articulation_slipped([0.0, 0.5, 0.9])  # a fixed base: no base track
    assert metrics.articulation_success([0.0, 0.9, 0.1, 0.6])  # fell back, re-opened by the end
    with pytest.raises(ValueError, match="base_pos"):
        metrics.articulation_slipped([0.0, 0.5], knocked)


def test_angle_error_displacement_and_task_success():
    assert metrics.articulation_angle_error([0.0, 0.7, 1.2], 1.5) == pytest.approx(0.3)
    assert metrics.articulation_angle_error([0.0, 1.7], 1.5) == pytest.approx(0.2)
    track = np.array([[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.0, 0.2, 0.5], [0.0, 0.0, 0.5]])
    assert metrics.base_displacement(track) == pytest.approx((0.0 + 0.1 + 0.2 + 0.0) / 4)
    assert metrics.task_success(0.049, 0.19, 0.49)
    assert not metrics.task_success(0.05, 0.1, 0.1)
    assert not metrics.task_success(0.01, 0.2, 0.1)
    assert not metrics.task_success(0.01, 0.1, 0.5)


def test_artigrasp_metrics_of_one_episode():
    T = 5
    base_pos = np.column_stack([np.linspace(0.0, 0.3, T), np.zeros(T), np.linspace(0.5, 0.8, T)])
    base_quat = np.array([rot("z", a) for a in np.linspace(0.0, 0.5, T)])
    angles = np.linspace(0.0, 1.2, T)
    m = metrics.artigrasp_metrics(base_pos, base_quat, angles, goal_pos=[0.3, 0.03, 0.8], goal_quat=rot("z", 0.6),
                                  target_angle=1.5, free_base=False)
    assert m["suc_g"] == 1.0 and m["suc_a"] == 1.0
    assert m["pe"] == pytest.approx(0.03) and m["ae"] == pytest.approx(0.1) and m["aae"] == pytest.approx(0.3)
    assert m["sd"] == pytest.approx(np.mean(np.linspace(0.0, 0.3, T)) * np.sqrt(2))
    assert m["suc_t"] == 1.0
    # with a free base the 0.42 m the base travelled counts as knocked away
    assert metrics.artigrasp_metrics(base_pos, base_quat, angles, [0.3, 0.03, 0.8], rot("z", 0.6), 1.5)["suc_a"] == 0.0
    with pytest.raises(ValueError, match="angles"):
        metrics.artigrasp_metrics(base_pos, base_quat, angles[:3], [0.3, 0.0, 0.8], IDENTITY, 1.5)
