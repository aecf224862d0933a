"""ArtiGrasp's two-hand parallel env (``artigrasp_v0.parallel_env``, stage 3) step throughput against
its raw physics, and through TorchRL's ``PettingZooWrapper``.

Raw physics = the time the env spends inside mj_step (its frame_skip substeps), timed within the same
run; only env.step is timed (resets excluded). TorchRL: ``env.rollout`` of the wrapped env with
random actions, resets included, as ``PettingZooWrapper`` makes it and as stage-3 training makes it
(``hoi_agents.envs.make_parallel_env``). Prints ``name: value`` lines.

    python benchmarks/artigrasp_throughput.py [--steps 2000]
"""

from __future__ import annotations

import argparse
import time
import warnings

import mujoco
import numpy as np
from env_throughput import CallTimer

from hoi_gym.envs import artigrasp_v0


def parallel_steps_per_second(steps: int, seed: int = 0) -> float:
    """Parallel-env steps (both hands) per wall-clock second with random actions, env.step only."""
    env = artigrasp_v0.parallel_env()
    env.reset(seed=seed)
    rng, wall = np.random.default_rng(seed), 0.0
    for _ in range(steps):
        actions = {agent: rng.uniform(-1, 1, 51).astype(np.float32) for agent in env.agents}
        start = time.perf_counter()
        env.step(actions)
        wall += time.perf_counter() - start
        if not env.agents:
            env.reset()
    env.close()
    return steps / wall


def torchrl_steps_per_second(steps: int) -> float:
    """Steps per wall-clock second of ``PettingZooWrapper(parallel_env(), return_state=True).rollout``."""
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    torch.set_num_threads(1)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "PettingZoo in TorchRL is tested using version")
        env = PettingZooWrapper(artigrasp_v0.parallel_env(), return_state=True)
    return rollout_rate(env, steps)


def rollout_rate(env, steps: int) -> float:
    """Steps per wall-clock second of ``env.rollout(steps)`` (a TorchRL env, seed 0), then closed."""
    env.set_seed(0)
    start = time.perf_counter()
    env.rollout(steps, break_when_any_done=False)
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def training_env_steps_per_second(steps: int) -> float:
    """Steps per wall-clock second of the env stage 3 trains on (``hoi_agents.envs.make_parallel_env``:
    TorchRL's wrapper without its per-step ``dir()``, the infos cut to what training reads), ``rollout``."""
    import torch

    from hoi_agents.artigrasp_config import ArtiGraspTask
    from hoi_agents.envs import make_parallel_env
    from hoi_agents.mappo import INFO_KEYS

    torch.set_num_threads(1)
    return rollout_rate(make_parallel_env(ArtiGraspTask(), info_keys=INFO_KEYS), steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    with CallTimer(mujoco, "mj_step") as physics:
        env_rate = parallel_steps_per_second(args.steps)
    raw_rate = args.steps / physics.seconds
    print(f"artigrasp_parallel_env_steps_per_s: {env_rate:.0f}")
    print(f"artigrasp_raw_physics_steps_per_s: {raw_rate:.0f}")
    print(f"artigrasp_parallel_env_overhead: {raw_rate / env_rate - 1:.2f}")
    wrapper = torchrl_steps_per_second(args.steps)
    training = training_env_steps_per_second(args.steps)
    print(f"artigrasp_torchrl_wrapper_steps_per_s: {wrapper:.0f}")
    print(f"artigrasp_training_env_steps_per_s: {training:.0f}")
    print(f"artigrasp_training_env_over_torchrl_wrapper: {training / wrapper:.2f}")


if __name__ == "__main__":
    main()
