"""HOI/Handover-v0's stage-1 reset options (``static_human``, ``arm``) and the random arm starts
(hoi_gym.envs.handover_starts)."""

import numpy as np
import pytest

from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.envs.handover_starts import ArmStartSampler
from hoi_gym.human.sets import load_handover_set
from hoi_gym.robot.layout import HOME_JOINTS

FORWARD = np.array([0, 0, 1, 0, 0, 0], np.float32)


@pytest.fixture(scope="module")
def env():
    env = HandoverEnv(scenes=[load_handover_set("ycb", "s0", "test")[2]])  # a cracker box
    yield env
    env.close()


def test_static_human_starts_at_the_last_frame_with_the_robot_free_to_move(env):
    scene = env.scenes[0]
    _, info = env.reset(seed=0, options={"static_human": True})
    assert info["human_stopped"] and env.robot_active and env.time == 0.0
    assert env.human_scene.meta["static"] and env.human_scene.object_name == scene.object_name
    q, pos, quat = scene.frame(scene.duration)
    np.testing.assert_allclose(env.data.qpos[env.hand.qpos], q, atol=1e-9)
    got_pos, got_quat = env.object_pose()
    np.testing.assert_allclose(got_pos, pos, atol=1e-9)
    np.testing.assert_allclose(got_quat, quat, atol=1e-9)
    before = env.ee_pose()[0]
    *_, info = env.step(FORWARD)  # sequential, yet the robot moves at once
    assert np.linalg.norm(env.ee_pose()[0] - before) > 0.02 and info["status"] == "running"
    np.testing.assert_allclose(env.data.qpos[env.hand.qpos], q, atol=1e-9)  # the human holds still
    _, info = env.reset(seed=0)
    assert not info["human_stopped"] and env.human_scene is scene  # the option lasts one episode


def test_arm_option_starts_the_arm_there_and_bad_values_change_nothing(env):
    joints = np.array(HOME_JOINTS) + [0.2, 0.1, -0.1, 0.2, 0.0, -0.1, 0.3]
    obs, _ = env.reset(seed=0, options={"arm": joints})
    np.testing.assert_allclose(obs["joints"], joints, atol=1e-6)
    np.testing.assert_allclose(env.data.ctrl[env.panda.arm_actuators], joints)  # held there
    env.step(np.zeros(6, np.float32))
    np.testing.assert_allclose(env.data.qpos[env.panda.arm_qpos], joints, atol=2e-3)
    qpos, time = env.data.qpos.copy(), env.time
    outside = np.array(HOME_JOINTS)
    outside[3] = 0.1  # joint 4 must stay below -0.0698
    for options, error, match in [
        ({"arm": np.zeros(6)}, ValueError, r"options\['arm'\]: expected shape \(7,\)"),
        ({"arm": np.full(7, np.nan)}, ValueError, "NaN or inf"),
        ({"arm": "home"}, TypeError, r"options\['arm'\] must be an array"),
        ({"arm": outside}, ValueError, r"joint4 = 0.1000 rad is outside its limits \[-3.0718, -0.0698\]"),
        ({"static_human": 1}, TypeError, r"options\['static_human'\]"),
    ]:
        with pytest.raises(error, match=match):
            env.reset(seed=1, options=options)
        np.testing.assert_array_equal(env.data.qpos, qpos)
        assert env.time == time


def test_arm_starts_look_at_the_object_from_0_2_to_0_5_m_and_touch_nothing(env):
    sampler = ArmStartSampler()
    starts = []
    for k in range(3):
        env.reset(seed=k, options={"static_human": True})
        qpos = env.data.qpos.copy()
        joints = sampler(env, np.random.default_rng(k))
        np.testing.assert_array_equal(env.data.qpos, qpos)  # the env is only read
        assert joints is not None and joints.shape == (7,)
        np.testing.assert_array_equal(joints, sampler(env, np.random.default_rng(k)))  # seeded
        env.reset(seed=k, options={"static_human": True, "arm": joints})
        ee, target = env.ee_pose()[0], env.object_pose()[0]
        assert 0.2 - 0.006 < np.linalg.norm(target - ee) < 0.5 + 0.006
        approach = env.data.xmat[env.panda.hand_body].reshape(3, 3)[:, 2]
        assert approach @ (target - ee) / np.linalg.norm(target - ee) > np.cos(0.06)
        *_, info = env.step(np.zeros(6, np.float32))
        assert info["status"] == "running" and not env.touches().human
        starts.append(joints)
    assert len({tuple(np.round(j, 3)) for j in starts}) == 3
    with pytest.raises(ValueError, match="far must be >= near"):
        ArmStartSampler(near=0.5, far=0.2)
