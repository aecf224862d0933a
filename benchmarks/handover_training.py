"""The handover agent's stage-1 TD3 + BC costs (hoi_agents.td3bc) on this machine: the encoder's forward
and forward + backward on a batch, one learner update (critic step; critic + actor step with BC; the
mean per update with policy delay 2), stage-1 collection (the collector's episodes: expert, RL with
the actor, random starts, DAgger labels) against env-only collection (the expert alone on the same
scenes, nothing stored), and what learning costs on top at ``update_ratio`` 1. Sizes: the run
config's (``--preset cpu``, the default, or ``spec``). Prints ``name: value`` lines (ms: the
median over ``--repeats`` calls after a warm-up call; load-sensitive: report the load with them).

    MUJOCO_GL=egl python benchmarks/handover_training.py [--preset cpu] [--batch 32] [--episodes 6]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np
import torch
from pointcloud_speed import median_ms
from tensordict import TensorDict

from hoi_agents.handover_config import PRESETS, HandoverTask, TD3BCConfig
from hoi_agents.handover_models import ACTION, POINTS, encoder, make_actor, make_critics
from hoi_agents.handover_policy import ActorPolicy
from hoi_agents.handover_stage1 import Stage1Collector
from hoi_agents.td3bc_loss import EXPERT_ACTION, EXPERT_GOAL, EXPERT_MASK, GOAL_MASK, TD3BCLearner
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat
from hoi_gym.experts import HandoverExpert

SCENES = (2, 29, 30)  # s0 test scenes the expert hands over


def batch(cfg: TD3BCConfig, b: int, g: torch.Generator) -> TensorDict:
    """(b,) transitions of random clouds in the end-effector frame's range, 7/8 object and 1/8 hand points."""
    n = cfg.net.points

    def cloud():
        label = torch.cat([torch.zeros(n - n // 8, dtype=torch.long), torch.ones(n // 8, dtype=torch.long)])
        centres = torch.tensor([[0.0, 0.0, 0.2], [0.05, 0.05, 0.25]])
        return torch.cat([centres[label] + 0.03 * torch.randn(b, n, 3, generator=g), torch.eye(2)[label].expand(b, -1, -1)], -1)
    flags = {k: torch.zeros(b, 1, dtype=torch.bool) for k in ("done", "terminated")}
    return TensorDict({POINTS: cloud(), ACTION: torch.rand(b, 6, generator=g) * 2 - 1,
                       EXPERT_ACTION: torch.rand(b, 6, generator=g) * 2 - 1, EXPERT_MASK: torch.ones(b, 1, dtype=torch.bool),
                       EXPERT_GOAL: torch.tensor([0.0, 0, 0.2, 1, 0, 0, 0]).expand(b, 7),
                       GOAL_MASK: torch.ones(b, 1, dtype=torch.bool),
                       "next": {POINTS: cloud(), "reward": torch.zeros(b, 1), **flags}}, [b])


def env_only_fps(env: HandoverEnv, episodes: int) -> tuple[float, int]:
    """Frames per second of the expert alone on static-human episodes (scene k % n, home start)."""
    expert, frames, start = HandoverExpert(), 0, time.perf_counter()
    for k in range(episodes):
        obs, _ = env.reset(seed=k, options={"scene": k % len(env.scenes), "static_human": True})
        expert.reset(env)
        for _ in range(30):
            action, grasp = expert.act(obs, env)
            obs, _, terminated, truncated, _ = grasp_and_retreat(env) if grasp else env.step(action)
            frames += 1
            if terminated or truncated:
                break
    return frames / (time.perf_counter() - start), frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="cpu", choices=list(PRESETS))
    parser.add_argument("--batch", type=int, default=None, help="default: the config's td3.batch_size")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    warnings.filterwarnings("ignore", "No target network updater")
    torch.set_num_threads(args.threads)
    cfg = PRESETS[args.preset](TD3BCConfig(env=HandoverTask(subset="test", scenes=SCENES)))
    b, r, t = args.batch or cfg.td3.batch_size, args.repeats, cfg.td3
    g = torch.Generator().manual_seed(0)
    print(f"load_average_1min: {os.getloadavg()[0]:.2f}")
    print(f"threads: {torch.get_num_threads()}")
    print(f"preset: {args.preset}")
    print(f"batch: {b}")
    print(f"points: {cfg.net.points}")
    data = batch(cfg, b, g)
    enc = encoder(cfg.net, data[POINTS].shape[-1])
    with torch.no_grad():
        print(f"encoder_forward_ms: {median_ms(enc, r, data[POINTS]):.1f}")
    print(f"encoder_forward_backward_ms: {median_ms(lambda: enc(data[POINTS]).sum().backward(), r):.1f}")
    torch.manual_seed(0)
    actor = make_actor(cfg.proprio, cfg.net)
    learner = TD3BCLearner(actor, make_critics(cfg.proprio, 2, cfg.net), gamma=t.gamma, tau=t.tau, lr=t.lr,
                           encoder_lr=t.encoder_lr, policy_delay=1, bc_weight=t.bc_weight,
                           policy_noise=t.policy_noise, noise_clip=t.noise_clip, aux_weight=t.aux_weight)
    both = median_ms(learner.update, r, data.clone())
    learner.updates, learner.policy_delay = 1, 10**9  # critic steps only
    critic = median_ms(learner.update, r, data.clone())
    update = (critic * (t.policy_delay - 1) + both) / t.policy_delay
    print(f"update_critic_ms: {critic:.1f}")
    print(f"update_critic_actor_bc_ms: {both:.1f}")
    print(f"update_mean_ms: {update:.1f}")
    print(f"actor_params: {sum(p.numel() for p in actor.parameters())}")
    print(f"critic_params: {sum(p.numel() for p in learner.loss.qvalue_network_params.values(True, True)) // 2}")

    env = HandoverEnv(**cfg.env.env_kwargs())
    fps, frames = env_only_fps(env, args.episodes)
    print(f"env_only_frames: {frames}")
    print(f"env_only_fps: {fps:.2f}")
    with torch.no_grad():
        print(f"actor_single_ms: {median_ms(actor, r, data[0].select(POINTS)):.2f}")
    collector = Stage1Collector(env, ActorPolicy(actor, cfg.net.points), cfg.stage1, t.explore_noise)
    start, frames = time.perf_counter(), 0
    for k in range(args.episodes):
        frames += len(collector.episode(np.random.default_rng([0, k]))[0])
    collect_fps = frames / (time.perf_counter() - start)
    print(f"stage1_collect_frames: {frames}")
    print(f"stage1_collect_fps: {collect_fps:.2f}")
    learn_fps = 1.0 / (1.0 / collect_fps + t.update_ratio * update / 1e3)
    print(f"stage1_collect_and_learn_fps: {learn_fps:.3f}")
    print(f"learning_overhead_vs_env_only: {fps / learn_fps:.1f}x")
    env.close()


if __name__ == "__main__":
    main()
