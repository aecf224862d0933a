"""HOI/DGraspMotion-v0: phases, table removal, motion synthesis, variants, end-of-episode metrics."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hoi_gym  # noqa: F401
from hoi_gym.envs import DGraspMotionEnv

ZERO = np.zeros(51, np.float32)


@pytest.mark.parametrize("kwargs", [{}, {"flat": True}], ids=["ours", "flat"])
def test_check_env_passes_without_warnings(kwargs):
    env = gym.make("HOI/DGraspMotion-v0", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == env.unwrapped.max_steps == 60 + 174  # >= 5 s at 28.86 ms


def test_episode_phases_table_removal_and_metrics():
    env = DGraspMotionEnv()
    _, info = env.reset(seed=0)
    keys = set(info)
    table = env.model.body("table").mocapid[0]
    top = env.data.mocap_pos[table, 2]
    for step in range(1, 235):
        _, _, terminated, truncated, info = env.step(ZERO)
        assert set(info) - {"success", "sim_dist", "mpe", "geodesic"} == keys and not terminated
        if step <= 60:
            assert info["phase"] == "grasp" and env.data.mocap_pos[table, 2] == top
        else:
            assert info["phase"] == "motion" and env.data.mocap_pos[table, 2] < top - 0.5
        if step < 234:
            assert not truncated and "mpe" not in info
    assert truncated and len(env.object_track) == 175  # the removal instant plus 174 window steps
    assert info["success"] in (0.0, 1.0) and info["is_success"] == (info["success"] == 1.0)
    assert np.isfinite(info["sim_dist"]) and info["sim_dist"] >= 0
    np.testing.assert_allclose(info["mpe"], np.linalg.norm(env.data.xpos[env.object_body] - info["goal_pos"]))
    assert 0.0 <= info["geodesic"] <= np.pi


def test_motion_synthesis_drives_the_wrist_towards_the_goal():
    env = DGraspMotionEnv()
    env.reset(seed=1)
    goal = (env.data.xpos[env.object_body] + [0.0, 0.0, 0.3], env.data.xquat[env.object_body].copy())
    env.reset(seed=1, options={"goal": goal})
    palm = env.hand.palm_body
    for _ in range(60):
        env.step(ZERO)
    z0 = env.data.xpos[palm, 2]
    for _ in range(60):
        env.step(ZERO)
    assert env.data.xpos[palm, 2] > z0 + 0.05  # the object is still below its goal: the wrist rises
    assert env.model.actuator_gainprm[env.hand.actuators[0], 0] == 500.0
    env.reset(seed=1)
    assert env.model.actuator_gainprm[env.hand.actuators[0], 0] == 50.0  # restored for the next episode


def test_static_grasp_freezes_the_fingers_and_flat_has_no_module():
    static = DGraspMotionEnv(static_grasp=True)
    static.reset(seed=2)
    for _ in range(61):
        static.step(np.ones(51, np.float32))
    frozen = static.data.ctrl[static.hand.actuators[6:]].copy()
    static.step(np.ones(51, np.float32))
    np.testing.assert_array_equal(static.data.ctrl[static.hand.actuators[6:]], frozen)

    flat = DGraspMotionEnv(flat=True)
    flat.reset(seed=2)
    for _ in range(70):
        q = flat.data.qpos[flat.hand.qpos].copy()
        flat.step(ZERO)
    np.testing.assert_allclose(flat.data.ctrl[flat.hand.actuators[:3]], q[:3])  # no guidance, no module
    assert flat.model.actuator_gainprm[flat.hand.actuators[0], 0] == 50.0


def test_bad_options_and_pickling():
    with pytest.raises(ValueError, match="goal_range"):
        DGraspMotionEnv(goal_range="medium")
    with pytest.raises(ValueError, match="flat=True"):
        DGraspMotionEnv(flat=True, static_grasp=True)
    env = DGraspMotionEnv(goal_range="hard")
    with pytest.raises(ValueError, match="goal"):
        env.reset(options={"goal": (np.zeros(2), np.array([1.0, 0, 0, 0]))})
    clone = pickle.loads(pickle.dumps(env))
    assert clone.goal_range == "hard"
    unguided = pickle.loads(pickle.dumps(DGraspMotionEnv(wrist_guidance=False)))
    assert not unguided.wrist_guidance and not DGraspMotionEnv(flat=True, wrist_guidance=True).wrist_guidance
    a, _ = env.reset(seed=4)
    b, _ = clone.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(env.goal_pos, clone.goal_pos)


def test_torchrl_gym_wrapper_specs():
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv("HOI/DGraspMotion-v0", flat=True)
    check_env_specs(env)
    env.close()


def test_blow_up_in_the_motion_phase_keeps_the_info_keys():
    env = DGraspMotionEnv()
    _, info = env.reset(seed=0)
    for _ in range(62):
        env.step(ZERO)
    env.data.qvel[:] = 1e12
    _, _, _, truncated, blown = env.step(ZERO)
    assert truncated and blown["sim_unstable"] and blown["phase"] == "motion"
    assert set(info) <= set(blown)


def test_flat_rl_observes_the_goal():
    env = DGraspMotionEnv(flat=True)
    assert env.observation_space.shape == (279 + 6,)
    obs, _ = env.reset(seed=0)
    goal = obs[-6:]
    np.testing.assert_allclose(
        goal[:3], (env.goal_pos - env.data.xpos[env.object_body]) @ env.data.xmat[env.hand.palm_body].reshape(3, 3),
        atol=1e-5)
    obs2, _ = env.reset(seed=0, options={"goal": (env.data.xpos[env.object_body].copy(), env.data.xquat[env.object_body].copy())})
    np.testing.assert_allclose(obs2[-6:], 0.0, atol=1e-5)
    assert DGraspMotionEnv().observation_space.shape == (279,)
