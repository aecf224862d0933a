"""Scale-out: the same trainer on TorchRL's RayCollector, two workers of a local Ray instance."""

from __future__ import annotations

import math

import pytest
import torch

from hoi_agents.config import DGraspTask, TrainConfig
from hoi_agents.ppo import PPOTrainer

pytest.importorskip("ray")


@pytest.mark.slow
def test_ray_collector_trains_and_syncs_weights(tmp_path):
    env = DGraspTask(objects=("ycb/025_mug",), max_episode_steps=12)
    cfg = TrainConfig(env=env, iterations=2, steps_per_env=12, envs_per_worker=2, workers=2, backend="ray", eval_every=0)
    trainer = PPOTrainer(cfg, tmp_path)
    try:
        rows = trainer.train(progress=False)
        assert [r["frames"] for r in rows] == [48, 96]  # 2 workers x 2 envs x 12 steps per batch
        assert all(math.isfinite(r["episode_return"]) and math.isfinite(r["loss_critic"]) for r in rows)
        data = trainer.collect()  # the remote workers act with the learner's updated weights
        assert data.shape == (4, 12)
        with torch.no_grad():
            local = trainer.policy(data.select("observation").clone())["loc"]
        torch.testing.assert_close(local, data["loc"], rtol=1e-5, atol=1e-6)
    finally:
        trainer.close()
        import ray

        ray.shutdown()
