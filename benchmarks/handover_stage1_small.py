"""A small stage-1 TD3 + BC run of the handover agent and its actor through the handover benchmark: the
"it learns" check of hoi_agents.td3bc on easy s0 test scenes (the expert hands each over), a few
minutes on this CPU. The same as

    hoi train handover --run-dir RUN --env.subset test --env.scenes 2 --stage1.random-start 0 \\
        --td3.policy-delay 1 --td3.lr 1e-3 --iterations 80 --eval-every 10
    hoi eval handover --policy RUN/checkpoint.pt --scenes 2 29 30

(home starts only, an actor step per critic step and a 3x learning rate: with SPEC's policy delay 2,
lr 3e-4 and 70% random starts the actor needs far longer than a few minutes; CHANGELOG). Prints
``name: value`` lines: frames, updates, wall-clock, the last losses, the evaluations during
training and the benchmark's success on ``--eval-scenes``.

    MUJOCO_GL=egl python benchmarks/handover_stage1_small.py [--scenes 2] [--iterations 80] [--run-dir out/stage1_small]
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import time
from pathlib import Path

from hoi_agents.handover_config import HandoverTask, TD3BCConfig
from hoi_agents.handover_policy import load_actor_policy
from hoi_agents.td3bc import TD3BCTrainer
from hoi_gym.handover_benchmark import benchmark
from hoi_gym.human.sets import load_handover_set


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, nargs="+", default=[2], help="s0 test scenes to train on")
    parser.add_argument("--eval-scenes", type=int, nargs="+", default=[2, 29, 30], help="s0 test scenes to benchmark")
    parser.add_argument("--iterations", type=int, default=80)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run-dir", type=Path, default=Path("out/stage1_small"), help="replaced if it exists")
    args = parser.parse_args()
    base = TD3BCConfig()
    cfg = dataclasses.replace(
        base, env=HandoverTask(subset="test", scenes=tuple(args.scenes)), iterations=args.iterations, seed=args.seed,
        eval_every=10, td3=dataclasses.replace(base.td3, policy_delay=1, lr=1e-3),
        stage1=dataclasses.replace(base.stage1, random_start=0.0))
    shutil.rmtree(args.run_dir, ignore_errors=True)
    start = time.perf_counter()
    with TD3BCTrainer(cfg, args.run_dir) as trainer:
        rows = trainer.train(progress=False)
    print(f"train_wall_s: {time.perf_counter() - start:.0f}")
    print(f"frames: {rows[-1]['frames']}")
    print(f"updates: {rows[-1]['updates']}")
    for key in ("loss_bc", "loss_aux", "loss_qvalue"):
        print(f"last_{key}: {rows[-1][key]:.4f}")
    for row in rows:
        if row["eval_success"] == row["eval_success"]:  # evaluated this iteration
            print(f"eval_success_iteration_{row['iteration']}: {row['eval_success']:.2f}")
    every = load_handover_set("ycb", "s0", "test")
    summary, episodes = benchmark(load_actor_policy(args.run_dir / "checkpoint.pt"), "sequential", "s0", "test",
                                  show_progress=False, scenes=[every[i] for i in args.eval_scenes])
    for scene, episode in zip(args.eval_scenes, episodes):
        print(f"benchmark_scene_{scene}: {episode.status}")
    print(f"benchmark_success_percent: {summary['success']:.1f}")


if __name__ == "__main__":
    main()
