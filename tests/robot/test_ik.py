"""Delta end-effector pose actions, differential IK (dls and mink) and the joint PD that tracks it, with
the controller's defaults and with the settings HOI/Handover-v0 uses."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoi_gym.frames import geodesic_angle, quat_from_rpy
from hoi_gym.envs.handover import IK_ITERATIONS, IK_LM_DAMPING
from hoi_gym.robot import PandaController, action_to_delta, action_to_target, gripper_targets, target_to_action
from hoi_gym.robot.ik import (MAX_ROTATION, MAX_TRANSLATION, bounded_step, keeps_clear, log_jacobian,
                              pose_error)
from hoi_gym.robot.layout import ACTION_PERIOD, FINGER_OPEN, TIMESTEP
from hoi_gym.robot.panda import FINGER_CLOSED, JOINT_LIMITS

STEPS = round(ACTION_PERIOD / TIMESTEP)
ENV = {"iterations": IK_ITERATIONS, "lm_damping": IK_LM_DAMPING}
SETTINGS = {"defaults": {}, "handover_env": ENV, "mink": {"solver": "mink"},
            "mink_handover_env": {**ENV, "solver": "mink"}}
settings = pytest.mark.parametrize("settings", SETTINGS.values(), ids=SETTINGS.keys())


def test_action_scales_to_the_reference_bounds_and_clips():
    dpos, dquat = action_to_delta(np.array([1.0, -0.5, 0.0, 1.0, 0.0, -1.0]))
    np.testing.assert_allclose(dpos, [0.06, -0.03, 0.0])
    np.testing.assert_allclose(dquat, quat_from_rpy([np.pi / 6, 0.0, -np.pi / 6]))
    clipped = action_to_delta(np.array([3.0, -0.5, 0.0, 1.5, 0.0, -9.0]))
    np.testing.assert_allclose(clipped[0], dpos)
    np.testing.assert_allclose(clipped[1], dquat)
    assert MAX_TRANSLATION == 0.06 and MAX_ROTATION == np.pi / 6
    with pytest.raises(ValueError, match="non-finite"):
        action_to_delta(np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        action_to_delta(np.zeros(7))


def test_action_applies_in_the_end_effector_frame():
    # the end-effector turned +90 deg about the world z: its x axis is the world's +y
    ee_pos, ee_quat = np.array([0.5, 0.0, 1.0]), np.array([np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])
    pos, quat = action_to_target(np.array([1.0, 0.0, 0.5, 0.0, 0.0, 1.0]), ee_pos, ee_quat)
    np.testing.assert_allclose(pos, [0.5, 0.06, 1.03], atol=1e-12)
    turned = np.radians(90 + 30) / 2  # the half angle of the end-effector's 90 deg and the action's 30
    np.testing.assert_allclose(quat, [np.cos(turned), 0.0, 0.0, np.sin(turned)], atol=1e-12)


def test_gripper_targets():
    np.testing.assert_array_equal(gripper_targets(closed=True), [FINGER_CLOSED, FINGER_CLOSED])
    np.testing.assert_array_equal(gripper_targets(closed=False), [FINGER_OPEN, FINGER_OPEN])
    assert FINGER_CLOSED < 0.0  # past closed: the PD squeezes


def test_target_to_action_inverts_action_to_target_and_shortens_far_targets():
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-1.0, 1.0, 6)
        ee_pos, ee_quat = rng.normal(size=3), quat_from_rpy(rng.normal(size=3))
        np.testing.assert_allclose(target_to_action(ee_pos, ee_quat, *action_to_target(action, ee_pos, ee_quat)),
                                   action, atol=1e-9)
    ee_pos, ee_quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    far = target_to_action(ee_pos, ee_quat, np.array([0.3, 0.15, 0.0]), quat_from_rpy([2.0, 0.0, 0.0]))
    np.testing.assert_allclose(far[:3], [1.0, 0.5, 0.0])  # the same direction, scaled to the bound
    np.testing.assert_allclose(far[3:], [1.0, 0.0, 0.0], atol=1e-4)  # the turn about x, cut at pi/6


def test_pose_error_is_the_world_translation_and_rotation_vector():
    quat = quat_from_rpy([0.3, -0.2, 1.0])
    turn = np.array([0.1, -0.4, 0.2])  # a world-frame rotation vector
    turned = np.empty(4)
    mujoco.mju_mulQuat(turned, Rotation.from_rotvec(turn).as_quat(scalar_first=True), quat)
    error = pose_error(np.zeros(3), quat, np.array([0.1, 0.2, -0.3]), turned)
    np.testing.assert_allclose(error, [0.1, 0.2, -0.3, *turn], atol=1e-12)
    np.testing.assert_allclose(pose_error(np.ones(3), quat, np.ones(3), quat), np.zeros(6), atol=1e-12)


@pytest.mark.parametrize("rotvec", [[0.3, -0.5, 0.4], [1e-9, 0.0, 0.0], [0.0, 2.5, 0.0]])
def test_log_jacobian_is_the_derivative_of_the_log(rotvec):
    rotvec, delta = np.array(rotvec), 1e-7 * np.array([0.2, 0.7, -0.4])
    moved = (Rotation.from_rotvec(rotvec) * Rotation.from_rotvec(delta)).as_rotvec()
    np.testing.assert_allclose(moved - rotvec, log_jacobian(rotvec) @ delta, rtol=1e-5, atol=1e-14)


def test_bounded_step_is_the_free_minimum_within_the_bounds_else_the_bounded_minimum():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(6, 7))
    hessian, gradient = a.T @ a + 0.1 * np.eye(7), rng.normal(size=7)
    free = np.linalg.solve(hessian, gradient)
    wide = np.abs(free) + 1.0
    np.testing.assert_allclose(bounded_step(hessian, gradient, -wide, wide), free)
    lower, upper = -0.5 * np.abs(free), 0.5 * np.abs(free)
    dq = bounded_step(hessian, gradient, lower, upper)
    assert np.all((lower - 1e-12 <= dq) & (dq <= upper + 1e-12))
    # KKT: zero gradient at the joints off their bounds, pointing outwards at those on them
    residual = gradient - hessian @ dq
    at_lower, at_upper = np.isclose(dq, lower), np.isclose(dq, upper)
    assert (at_lower | at_upper).any()
    np.testing.assert_allclose(residual[~(at_lower | at_upper)], 0.0, atol=1e-9)
    assert np.all(residual[at_lower] <= 1e-9) and np.all(residual[at_upper] >= -1e-9)
    np.testing.assert_allclose(bounded_step(np.diag([1.0, 2.0]), np.array([3.0, -1.0]), np.full(2, -1.0),
                                            np.full(2, 1.0)), [1.0, -0.5])


def test_keeps_clear_is_minks_collision_limit_on_the_step_result():
    minimum, gain = 0.005, 0.85
    before = np.array([0.05, 0.05, 0.02, 0.003])
    # a pair may close 85% of its distance above the minimum; below the minimum, not at all
    bound = np.array([0.005 + 0.15 * 0.045, 0.005 + 0.15 * 0.045, 0.005 + 0.15 * 0.015, 0.003])
    np.testing.assert_array_equal(keeps_clear(before, bound + 1e-6, minimum, gain), True)
    np.testing.assert_array_equal(keeps_clear(before, bound - 1e-6, minimum, gain), False)


def test_unknown_solver_is_refused(scene):
    with pytest.raises(ValueError, match="solver"):
        PandaController(scene.model, scene.panda, solver="qp")


def test_dls_takes_minks_steps_where_no_bound_binds(scene):
    m, d, p = scene.model, scene.data, scene.panda
    target = action_to_target(np.array([0.3, -0.2, 0.3, 0.2, -0.1, 0.3]), *PandaController(m, p).ee_pose(d))
    dls, qp = (PandaController(m, p, **ENV, solver=s) for s in ("dls", "mink"))
    # the same weighted step; the pose errors differ only in form (world translation and rotation
    # vector against mink's SE(3) log)
    np.testing.assert_allclose(dls.joint_targets(d, *target), qp.joint_targets(d, *target), atol=2e-4)


@settings
def test_ik_is_deterministic(scene, settings):
    m, d, p = scene.model, scene.data, scene.panda
    target = action_to_target(np.array([1.0, -1.0, 0.5, 1.0, -1.0, 1.0]), *PandaController(m, p).ee_pose(d))
    first, second = PandaController(m, p, **settings), PandaController(m, p, **settings)
    np.testing.assert_array_equal(first.joint_targets(d, *target), second.joint_targets(d, *target))
    np.testing.assert_array_equal(first.joint_targets(d, *target), second.joint_targets(d, *target))


def test_fingers_close_on_a_thin_object_within_the_close_time(scene):
    # HandoverSim's grasp closes for 0.5 s: both fingers must reach a 5 mm gap well within it
    m, d, p = scene.model, scene.data, scene.panda
    scene.reset()
    d.ctrl[p.finger_actuators] = gripper_targets(closed=True)
    steps = 0
    while d.qpos[p.finger_qpos].max() > 0.0025:
        mujoco.mj_step(m, d)
        steps += 1
        assert steps * TIMESTEP < 0.25, d.qpos[p.finger_qpos]


@settings
def test_ik_tracks_a_reachable_delta_pose(scene, settings):
    m, d, p = scene.model, scene.data, scene.panda
    controller = PandaController(m, p, **settings)
    target_pos, target_quat = action_to_target(np.array([0.8, -0.6, 1.0, 0.5, -0.4, 0.7]), *controller.ee_pose(d))
    for _ in range(4):
        d.ctrl[p.arm_actuators] = controller.joint_targets(d, target_pos, target_quat)
        mujoco.mj_step(m, d, STEPS)
    pos, quat = controller.ee_pose(d)
    assert np.linalg.norm(pos - target_pos) < 1e-3
    assert geodesic_angle(quat, target_quat) < 5e-3


@settings
def test_actions_move_the_hand_in_its_own_frame(scene, settings):
    m, d, p = scene.model, scene.data, scene.panda
    controller = PandaController(m, p, **settings)
    start, rot = d.xpos[p.hand_body].copy(), d.xmat[p.hand_body].reshape(3, 3).copy()
    for _ in range(3):  # "forward" along the gripper's approach axis, 3 x 6 cm
        controller.apply(d, np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
        mujoco.mj_step(m, d, STEPS)
    moved = rot.T @ (d.xpos[p.hand_body] - start)  # in the start's hand frame
    # each target is 6 cm ahead of where the hand is when the action comes; the PD (time constant
    # 0.1 s, HandoverSim's) covers about 1 - exp(-1.5) = 78% of it within the 0.15 s
    assert 0.13 < moved[2] < 0.18 and np.linalg.norm(moved[:2]) < 0.01


@settings
def test_unreachable_target_saturates_within_limits(scene, settings):
    m, d, p = scene.model, scene.data, scene.panda
    controller = PandaController(m, p, **settings)
    target_pos, target_quat = np.array([0.61, 1.8, 1.0]), controller.ee_pose(d)[1]  # 2.2 m from the base
    lo, hi = np.array(JOINT_LIMITS).T
    distances = []
    for _ in range(30):
        q = controller.joint_targets(d, target_pos, target_quat)
        assert np.all((lo <= q) & (q <= hi))
        d.ctrl[p.arm_actuators] = q
        mujoco.mj_step(m, d, STEPS)
        assert np.all((lo - 1e-3 <= d.qpos[p.arm_qpos]) & (d.qpos[p.arm_qpos] <= hi + 1e-3))
        distances.append(np.linalg.norm(d.xpos[p.hand_body] - target_pos))
    assert distances[-1] < distances[0] - 0.5  # it went towards the target ...
    assert abs(distances[-1] - distances[-4]) < 2e-3  # ... and stopped at the edge of the workspace
    shoulder = d.xpos[p.bodies[2]]
    assert np.linalg.norm(d.xpos[p.hand_body] - shoulder) > 0.8  # the arm is stretched out


@settings
def test_ik_keeps_the_hand_off_the_arm(scene, settings):
    m, d, p = scene.model, scene.data, scene.panda
    controller = PandaController(m, p, **settings)
    target_pos = d.xpos[p.bodies[0]] + [0.0, 0.0, 0.25]  # inside link 1, at the shoulder
    target_quat = controller.ee_pose(d)[1]
    ik = mujoco.MjData(controller.ik_model)
    # mink's linearized self-collision limit lets link 1 and the hand overlap by 0.2 mm here; dls checks
    # its steps' results (and cuts mink's step where it falls back on it: 6 mm into link 1 uncut)
    overlap = -1e-3 if controller.solver == "mink" else 0.0
    for _ in range(20):
        d.ctrl[p.arm_actuators] = controller.joint_targets(d, target_pos, target_quat)
        ik.qpos[:] = controller.configuration.q
        mujoco.mj_forward(controller.ik_model, ik)  # SELF_PAIRS contacts within the IK copy's margin (1.2 cm)
        assert np.all(ik.contact.dist[:ik.ncon] > overlap), "the IK solution collides with itself"
        mujoco.mj_step(m, d, STEPS)
    robot = set(p.bodies)
    self_contacts = [c for c in d.contact[:d.ncon] if {m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]} <= robot]
    assert not self_contacts
    assert np.linalg.norm(d.xpos[p.hand_body] - target_pos) > 0.1
