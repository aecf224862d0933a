"""hoi_agents.envs: the vector env of a worker's envs steps, seeds and resets each of them as the
single TorchRL env of the same index would, and reads batched infos."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from hoi_agents.config import DGraspTask
from hoi_agents.envs import make_batched_env, make_env, make_vector_env

TASK = DGraspTask(objects=("ycb/025_mug",), frame_skip=4, max_episode_steps=4)
N, FIRST, SEED = 3, 2, 11


def singles() -> list:
    """The run's envs FIRST ... FIRST + N - 1, one TorchRL env each, env i seeded SEED + i."""
    envs = [make_env(TASK, FIRST + i, info_keys=("is_success",)) for i in range(N)]
    for i, env in enumerate(envs):
        env.set_seed(SEED + i)
    return envs


def test_vector_env_matches_single_envs_step_by_step_with_masked_resets():
    vector = make_vector_env(TASK, N, FIRST, info_keys=("is_success",))
    alone = singles()
    try:
        assert vector.batch_size == torch.Size([N])
        vector.set_seed(SEED)
        got = vector.reset()
        want = [env.reset() for env in alone]
        assert torch.equal(got["observation"], torch.stack([w["observation"] for w in want]))
        actions = torch.Generator().manual_seed(0)
        for step in range(4):
            action = torch.rand((N, vector.action_spec.shape[-1]), generator=actions) * 2 - 1
            out = vector.step(got.set("action", action))["next"]
            for i, env in enumerate(alone):
                one = env.step(want[i].set("action", action[i]))["next"]
                for key in ("observation", "reward", "terminated", "truncated", "step_count", "is_success"):
                    assert torch.equal(out[key][i], one[key]), (step, i, key)
                want[i] = one
            got = out
            if step == 1:  # reset envs 0 and 2 mid-episode: they start anew, env 1 goes on
                mask = torch.tensor([True, False, True]).unsqueeze(-1)
                got = vector.reset(got.update(TensorDict({"_reset": mask}, [N])))
                for i in (0, 2):
                    want[i] = alone[i].reset()
                assert got["step_count"].squeeze(-1).tolist() == [0, 2, 0]
                assert torch.equal(got["observation"], torch.stack([w["observation"] for w in want]))
        assert got["truncated"].squeeze(-1).tolist() == [False, True, False]  # the TimeLimit of env 1 at 4
    finally:
        vector.close()
        for env in alone:
            env.close()


def test_batched_env_tracks_each_envs_return_across_its_resets():
    env = make_batched_env(TASK, N, FIRST)
    try:
        env.set_seed(SEED)
        data = env.rollout(6, break_when_any_done=False)
        reward, total = data["next", "reward"].squeeze(-1), data["next", "episode_reward"].squeeze(-1)
        assert data["next", "step_count"].squeeze(-1).tolist() == [[1, 2, 3, 4, 1, 2]] * N
        assert torch.allclose(total[:, 3], reward[:, :4].sum(1)) and torch.allclose(total[:, 5], reward[:, 4:].sum(1))
    finally:
        env.close()
