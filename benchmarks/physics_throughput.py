"""Raw mj_step throughput of the right hand + a YCB proxy + table scene, on one core.

The hand is held by PD at a synthesized grasp reference on the object resting on the table
(hand-object and object-table contacts every step); the same scene is also timed with the hand
lifted clear of the object (object-table contacts only). Prints ``name: value`` lines.

    python benchmarks/physics_throughput.py [--object ycb/005_tomato_soup_can] [--steps 20000] [--noslip 0]
"""

from __future__ import annotations

import argparse
import time

import mujoco

from hoi_gym.synthesis import generate
from hoi_gym.objects import load_object
from hoi_gym.sim import hand_object_scene
from hoi_gym.sim.scene import NOSLIP_ITERATIONS

def steps_per_second(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> tuple[float, float]:
    """(mj_step calls per wall-clock second, mean number of contacts) over ``steps`` steps."""
    mujoco.mj_step(model, data, 200)  # warm up
    contacts = 0
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
        contacts += data.ncon
    return steps / (time.perf_counter() - start), contacts / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="ycb/005_tomato_soup_can")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--noslip", type=int, default=NOSLIP_ITERATIONS, help="MuJoCo noslip solver iterations (0: off)")
    args = parser.parse_args()
    obj = load_object(args.object)
    ref = generate(obj, n=1, seed=0)[0]
    scene = hand_object_scene(hands=("right",), objects=[obj], object_poses=[(ref.object_pos, ref.object_quat)])
    m, d = scene.model, scene.data
    m.opt.noslip_iterations = args.noslip
    q = ref.qpos.copy()
    scene.set_hand_qpos("right", q)
    grasp_rate, grasp_contacts = steps_per_second(m, d, args.steps)

    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    q[2] += 0.3
    scene.set_hand_qpos("right", q)
    free_rate, free_contacts = steps_per_second(m, d, args.steps)

    print(f"scene: right hand + {obj.name} + table, dt {m.opt.timestep * 1000:.2f} ms, "
          f"nq {m.nq}, ngeom {m.ngeom}")
    print(f"grasp_mj_step_per_s: {grasp_rate:.0f}")
    print(f"grasp_mean_contacts: {grasp_contacts:.1f}")
    print(f"grasp_realtime_factor: {grasp_rate * m.opt.timestep:.1f}")
    print(f"free_mj_step_per_s: {free_rate:.0f}")
    print(f"free_mean_contacts: {free_contacts:.1f}")
    print(f"contact_cost_ratio: {free_rate / grasp_rate:.2f}")
    print(f"target_10k_met: {grasp_rate >= 10000}")


if __name__ == "__main__":
    main()
