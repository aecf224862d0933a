"""HOI/DGrasp-v0 and HOI/DGraspMotion-v0 (grasp, then motion synthesis) step throughput against the
raw physics of the same model, and HOI/DGrasp-v0 against the raw physics of gymnasium-robotics'
HandManipulateBlock model, in simulated seconds per wall-clock second.

Raw physics = the time the env spends inside mj_step (its frame_skip substeps on its own model), timed
within the same run, so both figures come from the same states. Only env.step is timed: the resets
between episodes (the first one of each object builds its scene) are not steps. Prints ``name: value``
lines.

    python benchmarks/env_throughput.py [--steps 2000]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import hoi_gym  # noqa: F401  (registers HOI/DGrasp-v0)


def block_sim_seconds_per_second(steps: int, seed: int = 0) -> float:
    """Simulated seconds per wall-clock second of gymnasium-robotics' HandManipulateBlock model
    (``hand/manipulate_block.xml``) stepped raw, 20 substeps per random control as its env does:
    its own envs need mujoco < 3.12, so the comparison is with its physics alone (an env on top of
    it can only be slower)."""
    from pathlib import Path

    import gymnasium_robotics

    path = Path(gymnasium_robotics.__file__).parent / "envs" / "assets" / "hand" / "manipulate_block.xml"
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    lo, hi = model.actuator_ctrlrange.T
    controls = np.random.default_rng(seed).uniform(lo, hi, (steps, model.nu))
    start = time.perf_counter()
    for ctrl in controls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, 20)
    return steps * 20 * model.opt.timestep / (time.perf_counter() - start)


def sim_seconds_per_second(env: gym.Env, steps: int, seed: int = 0) -> tuple[float, float]:
    """(env steps per wall-clock second, simulated seconds per wall-clock second) with random actions,
    counting the time inside env.step only."""
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, *env.action_space.shape)).astype(np.float32)
    wall = 0.0
    for a in actions:
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        wall += time.perf_counter() - start
        if terminated or truncated:
            env.reset()
    return steps / wall, steps * env.unwrapped.dt / wall


class CallTimer:
    """Accumulates the wall-clock time spent in ``owner.name`` (a module's function or a class's
    method) while installed, and counts the calls."""

    def __init__(self, owner, name: str):
        self.owner, self.name, self.seconds, self.calls = owner, name, 0.0, 0
        self._function = getattr(owner, name)

    def __enter__(self):
        function = self._function

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start
                self.calls += 1
        setattr(self.owner, self.name, timed)
        return self

    def __exit__(self, *exc):
        setattr(self.owner, self.name, self._function)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()

    sim_speed = {}
    for name, env_id in (("dgrasp", "HOI/DGrasp-v0"), ("dgrasp_motion", "HOI/DGraspMotion-v0")):
        env = gym.make(env_id)
        with CallTimer(mujoco, "mj_step") as physics:
            env_rate, sim_speed[name] = sim_seconds_per_second(env, args.steps)
        env.close()
        raw_rate = args.steps / physics.seconds
        print(f"{name}_env_steps_per_s: {env_rate:.0f}")
        print(f"{name}_raw_physics_steps_per_s: {raw_rate:.0f}")
        print(f"{name}_env_overhead: {raw_rate / env_rate - 1:.2f}")
        print(f"{name}_sim_s_per_s: {sim_speed[name]:.1f}")

    block_sim = block_sim_seconds_per_second(args.steps)
    print(f"hand_manipulate_block_raw_sim_s_per_s: {block_sim:.1f}")
    print(f"dgrasp_vs_block_sim_speed: {sim_speed['dgrasp'] / block_sim:.2f}")


if __name__ == "__main__":
    main()
