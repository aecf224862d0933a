"""Threaded stepping (``mujoco.batch``) against a Python loop of ``mj_step`` on the hand-object scene.

``--sims`` copies of the right hand holding a YCB proxy on the table (the grasp of
``benchmarks/physics_throughput.py``, each copy's hand nudged by a different 0.5 mm so that they
differ), stepped ``--rounds`` times each: one MjData per copy in a loop on this thread, then one
``mujoco.batch.Batch`` with 1 and with 2 threads (persistent: one MjData per simulation kept, as an
env that reads contacts each step needs). Prints ``name: value`` lines: simulation steps per second
and the ratio to the loop. Two process workers can at best double the loop's rate on 2 cores; the
batch beats them only where its 2-thread ratio exceeds 2 (issue 13, "cheaper frames").

    python benchmarks/batch_stepping.py [--object ycb/005_tomato_soup_can] [--sims 8] [--rounds 1000]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import mujoco.batch
import numpy as np

from hoi_gym.objects import load_object
from hoi_gym.sim import hand_object_scene
from hoi_gym.synthesis import generate


def start_states(scene, qpos: np.ndarray, sims: int) -> list[mujoco.MjData]:
    """``sims`` MjData of ``scene``'s model at the grasp ``qpos`` (51,), the wrist moved by i · 0.5 mm in x."""
    datas = []
    for i in range(sims):
        q = qpos.copy()
        q[0] += 0.0005 * i
        scene.set_hand_qpos("right", q)
        mujoco.mj_step(scene.model, scene.data, 50)
        datas.append(mujoco.MjData(scene.model))
        mujoco.mj_copyData(datas[-1], scene.model, scene.data)
    return datas


def loop_rate(model: mujoco.MjModel, datas: list[mujoco.MjData], rounds: int) -> float:
    """Simulation steps per second of ``mj_step`` on each of ``datas`` in turn, ``rounds`` times."""
    start = time.perf_counter()
    for _ in range(rounds):
        for d in datas:
            mujoco.mj_step(model, d)
    return rounds * len(datas) / (time.perf_counter() - start)


def batch_rate(model: mujoco.MjModel, datas: list[mujoco.MjData], rounds: int, threads: int) -> float:
    """Simulation steps per second of one persistent ``Batch`` of ``datas``' states on ``threads`` threads."""
    batch = mujoco.batch.Batch(model, nsim=len(datas), nthread=threads, persistent=True)
    for name in ("qpos", "qvel", "ctrl", "act"):
        view = batch.bind(name)
        for i, d in enumerate(datas):
            view[i] = getattr(d, name)
    batch.step()  # warm up
    start = time.perf_counter()
    for _ in range(rounds):
        batch.step()
    return rounds * len(datas) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="ycb/005_tomato_soup_can")
    parser.add_argument("--sims", type=int, default=8)
    parser.add_argument("--rounds", type=int, default=1000)
    args = parser.parse_args()
    obj = load_object(args.object)
    ref = generate(obj, n=1, seed=0)[0]
    scene = hand_object_scene(hands=("right",), objects=[obj], object_poses=[(ref.object_pos, ref.object_quat)])
    loop = loop_rate(scene.model, start_states(scene, ref.qpos, args.sims), args.rounds)
    print(f"loop_steps_per_s: {loop:.0f}")
    for threads in (1, 2):
        rate = batch_rate(scene.model, start_states(scene, ref.qpos, args.sims), args.rounds, threads)
        print(f"batch_{threads}_threads_steps_per_s: {rate:.0f}")
        print(f"batch_{threads}_threads_ratio: {rate / loop:.2f}")


if __name__ == "__main__":
    main()
