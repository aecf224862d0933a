"""Train the D-Grasp grasping policy with hoi-agents' TorchRL PPO from Python, then evaluate it.

    python examples/torchrl_ppo_dgrasp.py [--iterations 20] [--objects ycb/025_mug] [--workers 2]

The trainer is built from TorchRL parts (GymWrapper over a Gymnasium vector env in each collector worker,
MultiSyncCollector, GAE, ClipPPOLoss); every hyper-parameter is a field of ``TrainConfig``. The run
folder gets ``checkpoint.pt`` (resumable), ``progress.csv``, ``tb/`` (TensorBoard) and ``curves.png``;
the trained policy then runs the D-Grasp evaluation protocol on a few test references. Rerunning
with the same ``--run-dir`` continues the run (a larger ``--iterations``); other settings are refused.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hoi_gym.evaluation import evaluate, summarize
from hoi_gym.grasps import load_reference_set

from hoi_agents.config import DGraspTask, PPOConfig, TrainConfig
from hoi_agents.plot import plot_progress
from hoi_agents.policy import load_policy
from hoi_agents.ppo import PPOTrainer
from hoi_agents.run_folder import CHECKPOINT


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--objects", nargs="*", default=["ycb/025_mug"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--envs-per-worker", type=int, default=4)
    parser.add_argument("--steps", type=int, default=195, help="episode length = frames per env per update")
    parser.add_argument("--eval-episodes", type=int, default=3)
    parser.add_argument("--run-dir", type=Path, default=Path("runs/example_torchrl"))
    args = parser.parse_args()

    cfg = TrainConfig(env=DGraspTask(objects=tuple(args.objects), max_episode_steps=args.steps),
                      ppo=PPOConfig(reward_scale=0.01), iterations=args.iterations, steps_per_env=args.steps,
                      envs_per_worker=args.envs_per_worker, workers=args.workers,
                      eval_every=0)  # evaluated below, after training
    resume = (args.run_dir / CHECKPOINT).is_file()  # rerunning continues the run, with the same settings
    try:
        trainer = PPOTrainer(cfg, args.run_dir, resume=resume)
    except ValueError as exc:  # e.g. other --objects than the run in --run-dir was trained on
        raise SystemExit(f"error: {exc}") from None
    with trainer:  # stops the collector's worker processes however training ends
        rows = trainer.train()
    if rows:
        print(f"iteration {rows[-1]['iteration']}: episode return {rows[-1]['episode_return']:.1f}, "
              f"{rows[-1]['fps']:.0f} frames/s")
    print(f"curves: {plot_progress(args.run_dir)}")

    policy = load_policy(args.run_dir / CHECKPOINT)
    refs = [r for r in load_reference_set("ycb", "right", "test") if r.object_name in args.objects]
    summary = summarize(evaluate(policy, refs[: args.eval_episodes]))
    print(f"evaluation on {summary['episodes']} test references: success {summary['success']:.2f}, "
          f"SimDist {summary['sim_dist_mean']:.1f} mm/s, contact ratio {summary['contact_ratio']:.2f}")


if __name__ == "__main__":
    main()
