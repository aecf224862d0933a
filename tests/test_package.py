"""Packaging: hoi_gym stays torch-free, and gymnasium-robotics' own envs work in the same install."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest


def test_hoi_gym_does_not_import_torch():
    code = ("import sys, hoi_gym, hoi_gym.hand, hoi_gym.objects, hoi_gym.grasps, hoi_gym.sim, hoi_gym.envs, hoi_gym.evaluation; "
            "assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("env_id", ["HandManipulateBlock-v1", "FetchPickAndPlace-v4"])
def test_gymnasium_robotics_envs_still_step(env_id):
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs["observation"])) and np.isfinite(reward)
    env.close()
