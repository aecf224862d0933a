"""HOI/Handover-v0 step throughput against the raw physics of the same run (issue 14 target: step
overhead <= 30% of the physics), with the costs on top of the physics apart: the IK solve per
action, the observation (``HandoverEnv.transition``: the wrist-camera cloud, kept, resampled, and the
info) and within it the ray cast; the rest is the env's own work (the replayed human, the tracker's
target, the contact rules every physics step).

Raw physics = the time the env spends inside mj_step (150 physics steps of 1 ms per action, one call
each or several in one call while nothing can happen), timed within the same run. Only env.step is
timed (the resets between episodes are not steps). The episodes replay synthesized humans (two
scenes planned from fixed seeds) in the simultaneous setting, with small random actions (±0.3 of
the action range). Prints ``name: value`` lines; the fractions are of the raw physics.

    MUJOCO_GL=egl python benchmarks/handover_throughput.py [--steps 300] [--camera-size 32]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from env_throughput import CallTimer
from hoi_gym.envs import HandoverEnv
from hoi_gym.human import expand, make_subjects
from hoi_gym.objects import load_object
from hoi_gym.robot import PandaController
from hoi_gym.robot.layout import TIMESTEP
from hoi_gym.sim.pointcloud import RayCastCamera
from hoi_gym.synthesis.handover import plan_handover


def scenes() -> list:
    """A right-hand can and a left-hand mug handover (fixed seeds)."""
    subjects = make_subjects(2, seed=0)
    plans = [plan_handover(load_object(name), subject, np.random.default_rng(k))
             for k, (name, subject) in enumerate(zip(("ycb/005_tomato_soup_can", "ycb/025_mug"), subjects))]
    return [expand(p) for p in plans]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--camera-size", type=int, default=None, help="default: the env's")
    args = parser.parse_args()
    kwargs = {} if args.camera_size is None else {"camera_size": args.camera_size}
    env = HandoverEnv(scenes=scenes(), setting="simultaneous", **kwargs)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (args.steps, 6)).astype(np.float32)
    wall, episodes, physics_steps = 0.0, 1, 0
    with (CallTimer(mujoco, "mj_step") as physics, CallTimer(PandaController, "joint_targets") as ik,
          CallTimer(HandoverEnv, "transition") as observation, CallTimer(RayCastCamera, "__call__") as camera):
        for a in actions:
            before = env.time
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(a)
            wall += time.perf_counter() - start
            physics_steps += round((env.time - before) / TIMESTEP)
            if terminated or truncated:
                kept = camera.seconds, camera.calls
                env.reset()  # not a step: its observation does not count
                camera.seconds, camera.calls = kept
                episodes += 1
    env.close()
    rest = wall - physics.seconds - ik.seconds - observation.seconds
    print(f"env_steps: {args.steps}")
    print(f"episodes: {episodes}")
    print(f"physics_steps_per_env_step: {physics_steps / args.steps:.1f}")
    print(f"mj_step_calls_per_env_step: {physics.calls / args.steps:.1f}")
    print(f"env_step_ms: {1e3 * wall / args.steps:.2f}")
    print(f"raw_physics_ms_per_env_step: {1e3 * physics.seconds / args.steps:.2f}")
    print(f"ik_ms_per_action: {1e3 * ik.seconds / max(ik.calls, 1):.2f}")
    print(f"observation_ms: {1e3 * observation.seconds / max(observation.calls, 1):.2f}")
    print(f"pointcloud_ms: {1e3 * camera.seconds / max(camera.calls, 1):.2f}")
    print(f"step_overhead: {wall / physics.seconds - 1:.2f}")
    print(f"step_overhead_ik: {ik.seconds / physics.seconds:.2f}")
    print(f"step_overhead_observation: {observation.seconds / physics.seconds:.2f}")
    print(f"step_overhead_rest: {rest / physics.seconds:.2f}")
    print(f"sim_seconds_per_wall_second: {physics_steps * TIMESTEP / wall:.2f}")
    print(f"raw_physics_sim_seconds_per_wall_second: {physics_steps * TIMESTEP / physics.seconds:.2f}")


if __name__ == "__main__":
    main()
