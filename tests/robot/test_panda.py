"""The Panda part: HandoverSim's layout, Franka's kinematics and limits, named geoms, sites and
camera, gravity compensation, the gripper."""

import mujoco
import numpy as np
import pytest

from hoi_gym.robot import PandaController, PandaIndex, reset_panda
from hoi_gym.robot.layout import FINGER_OPEN, HOME_JOINTS, PANDA_BASE_POS, PANDA_BASE_QUAT, TIMESTEP
from hoi_gym.robot.panda import JOINT_LIMITS
from hoi_gym.sim import Panda, new_spec

from .conftest import PROBE_HALF_SIZE

# Franka's modified Denavit-Hartenberg parameters (a, d, alpha) of joints 1-7, the flange 0.107 m
# beyond joint 7 and the hand turned -pi/4 about it: the kinematics the part must reproduce
DH = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]


def dh_hand(q):
    """(4, 4) pose of the Panda hand in the base frame by Franka's DH table."""
    def link(a, d, alpha, theta):
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        return np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca],
                         [0, 0, 0, 1]])

    pose = np.eye(4)
    for (a, d, alpha), theta in zip(DH + [(0, 0.107, 0)], [*q, -np.pi / 4], strict=True):
        pose = pose @ link(a, d, alpha, theta)
    return pose


def test_part_compiles_at_the_handover_layout(scene):
    m, d, p = scene.model, scene.data, scene.panda
    np.testing.assert_allclose(d.xpos[p.bodies[0]], PANDA_BASE_POS, atol=1e-9)
    np.testing.assert_allclose(d.xquat[p.bodies[0]], PANDA_BASE_QUAT, atol=1e-9)
    np.testing.assert_allclose(d.qpos[p.arm_qpos], HOME_JOINTS)
    np.testing.assert_allclose(d.qpos[p.finger_qpos], FINGER_OPEN)
    hand_pos, hand_rot = d.xpos[p.hand_body], d.xmat[p.hand_body].reshape(3, 3)
    # the hand at home faces +y (forward, towards the human) and looks down 61 degrees
    np.testing.assert_allclose(hand_rot[:, 2], [0.0, np.cos(np.radians(61.36)), -np.sin(np.radians(61.36))], atol=1e-3)
    np.testing.assert_allclose(d.site_xpos[p.tcp_site], hand_pos + 0.1034 * hand_rot[:, 2], atol=1e-9)
    # wrist camera: 0.036 m along the hand's x and z, looking along the hand's +z (MuJoCo cameras look along -z)
    np.testing.assert_allclose(d.cam_xpos[p.camera], hand_pos + hand_rot @ [0.036, 0.0, 0.036], atol=1e-9)
    cam_rot = d.cam_xmat[p.camera].reshape(3, 3)
    np.testing.assert_allclose(-cam_rot[:, 2], hand_rot[:, 2], atol=1e-9)
    assert m.cam_fovy[p.camera] == 90.0
    assert [m.geom(g).name for g in p.pad_geoms] == ["panda_leftfinger_pad", "panda_rightfinger_pad"]
    for pad in p.pad_geoms:  # inside HandoverSim's finger-pad region (finger frame): x +-0.011, y +-0.009, z 0-0.055
        low, high = m.geom_pos[pad] - m.geom_size[pad], m.geom_pos[pad] + m.geom_size[pad]
        assert np.all(low >= [-0.011, -0.009, 0.0]) and np.all(high <= [0.011, 0.009, 0.055])
        assert np.allclose(m.geom_quat[pad], [1, 0, 0, 0])
    robot_geoms = np.flatnonzero(np.isin(m.geom_bodyid, p.bodies))
    visual = robot_geoms[m.geom_group[robot_geoms] == 2]
    assert len(visual) == 11 and np.all(m.geom_contype[visual] == 0) and np.all(m.geom_conaffinity[visual] == 0)
    assert sorted(p.collision_geoms) == sorted(robot_geoms[m.geom_group[robot_geoms] == 3])
    assert np.all(m.geom_contype[p.collision_geoms] == 1)
    touching = {b for c in d.contact[:d.ncon] for b in (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2])}
    assert not touching & set(p.bodies), "the Panda touches something at home"


def test_joints_follow_franka_kinematics_and_limits():
    spec = new_spec()
    Panda(base_pos=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0)).add(spec)
    m = spec.compile()
    d, p = mujoco.MjData(m), PandaIndex.of(m)
    lo, hi = np.array(JOINT_LIMITS).T
    np.testing.assert_allclose(m.jnt_range[m.dof_jntid[p.arm_dof]], JOINT_LIMITS)
    np.testing.assert_allclose(m.actuator_ctrlrange[p.arm_actuators], JOINT_LIMITS)
    for q in [HOME_JOINTS, *np.random.default_rng(0).uniform(lo, hi, (5, 7))]:
        reset_panda(m, d, p, q)
        expected = dh_hand(q)
        np.testing.assert_allclose(d.xpos[p.hand_body], expected[:3, 3], atol=1e-6)
        np.testing.assert_allclose(d.xmat[p.hand_body].reshape(3, 3), expected[:3, :3], atol=1e-6)


def test_part_rejects_a_second_panda_with_the_same_prefix_and_degrees():
    spec = new_spec()
    Panda().add(spec)
    with pytest.raises(ValueError, match="already has a Panda"):
        Panda().add(spec)
    Panda(prefix="panda2_", base_pos=(1.5, 0.0, 0.0)).add(spec)
    assert PandaIndex.of(spec.compile(), "panda2_").arm_qpos.tolist() == list(range(9, 16))
    degrees = mujoco.MjSpec()
    with pytest.raises(ValueError, match="degree"):
        Panda().add(degrees)


def test_home_holds_under_gravity(scene):
    m, d, p = scene.model, scene.data, scene.panda
    start = d.xpos[p.hand_body].copy()
    mujoco.mj_step(m, d, round(1.0 / TIMESTEP))
    assert np.linalg.norm(d.xpos[p.hand_body] - start) < 1e-4


def test_gripper_closes_on_an_object_between_the_pads_and_opens(scene):
    m, d, p = scene.model, scene.data, scene.panda
    controller = PandaController(m, p)
    # the probe, a 3 cm wide box, held between the fingertips with its width along the closing axis
    probe, hand_rot = m.body("probe").mocapid[0], d.xmat[p.hand_body].reshape(3, 3)
    d.mocap_pos[probe] = d.site_xpos[p.tcp_site] - 0.01 * hand_rot[:, 2]
    d.mocap_quat[probe] = d.xquat[p.hand_body]
    controller.set_gripper(d, closed=True)
    mujoco.mj_step(m, d, round(0.5 / TIMESTEP))
    np.testing.assert_allclose(d.qpos[p.finger_qpos], PROBE_HALF_SIZE[1], atol=1.5e-3)
    box = m.geom("probe").id
    touching = {c.geom1 if c.geom2 == box else c.geom2 for c in d.contact[:d.ncon] if box in (c.geom1, c.geom2)}
    assert set(p.pad_geoms) <= touching
    controller.set_gripper(d, closed=False)
    mujoco.mj_step(m, d, round(1.0 / TIMESTEP))
    assert np.all(d.qpos[p.finger_qpos] > FINGER_OPEN - 1e-3)


def test_an_empty_gripper_closes_within_handover_sims_half_second(scene):
    m, d, p = scene.model, scene.data, scene.panda
    PandaController(m, p).set_gripper(d, closed=True)
    mujoco.mj_step(m, d, round(0.5 / TIMESTEP))
    assert np.all(d.qpos[p.finger_qpos] < 2e-3)
