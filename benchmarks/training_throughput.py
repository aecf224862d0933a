"""PPO training throughput against env-only collection with the same workers, and 1 → 2 worker scaling.

For each worker count: a PPOTrainer (the bundled policy's layout: ``--envs`` envs per worker, 195-step
batches) runs a warm-up iteration (scene builds), then ``--iterations`` timed iterations. Each
iteration's collection time (the collector stepping the envs with the policy) and learning time (GAE,
PPO epochs, weight sync) are timed by the trainer itself, so both figures come from the same batches:
env-only frames/s = frames / collection time, training frames/s = frames / (collection + learning),
learning overhead = learning / collection time. Prints ``name: value`` lines.

    python benchmarks/training_throughput.py [--iterations 10] [--envs 8]
"""

from __future__ import annotations

import argparse
import tempfile

from hoi_agents.config import TrainConfig
from hoi_agents.ppo import PPOTrainer


def measure(workers: int, envs: int, iterations: int) -> tuple[float, float]:
    """(training frames/s, env-only frames/s) for ``workers`` collector processes."""
    cfg = TrainConfig(iterations=1 + iterations, envs_per_worker=envs, workers=workers, checkpoint_every=10**6,
                      eval_every=0)  # frames/s of training alone
    with tempfile.TemporaryDirectory() as tmp:
        trainer = PPOTrainer(cfg, tmp)
        try:
            rows = trainer.train(progress=False)[1:]  # the first iteration builds every worker's scenes
        finally:
            trainer.close()
    frames = sum(cfg.frames_per_batch for _ in rows)
    collect, learn = sum(r["collect_s"] for r in rows), sum(r["update_s"] for r in rows)
    return frames / (collect + learn), frames / collect


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--envs", type=int, default=8, help="envs per worker")
    args = parser.parse_args()
    results = {}
    for workers in (1, 2):
        train_fps, env_fps = measure(workers, args.envs, args.iterations)
        results[workers] = (train_fps, env_fps)
        print(f"workers_{workers}_train_frames_per_s: {train_fps:.0f}")
        print(f"workers_{workers}_env_only_frames_per_s: {env_fps:.0f}")
        print(f"workers_{workers}_learning_overhead: {env_fps / train_fps - 1:.3f}")
    print(f"scaling_2_over_1_train: {results[2][0] / results[1][0]:.2f}")
    print(f"scaling_2_over_1_env_only: {results[2][1] / results[1][1]:.2f}")


if __name__ == "__main__":
    main()
