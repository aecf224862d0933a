"""The handover expert hands one synthetic human's object over on HOI/Handover-v0, and pictures of it.

    MUJOCO_GL=egl python examples/handover_expert.py --scene 2 --out out/handover

Runs the hand-aware expert (hoi_gym.experts.HandoverExpert: antipodal grasps, hand clearance, IK
reachability) on one s0 test scene in the sequential setting and writes <out>_scene.png (HandoverSim's
view when the grasp starts), <out>_wrist.png (the wrist camera then), <out>_points.png (the
observation's segmented point cloud then: object orange, hand blue) and <out>.png (the three side
by side). Prints the episode's status.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

import hoi_gym  # noqa: E402,F401  (registers the env ids)
from hoi_gym.envs.handover import SCENE_VIEW, grasp_and_retreat, render_points  # noqa: E402
from hoi_gym.experts import HandoverExpert  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", type=int, default=2, help="index into the s0 test scenes (default: 2)")
    p.add_argument("--setting", default="sequential", choices=["sequential", "simultaneous"])
    p.add_argument("--out", type=Path, default=Path("out/handover"), help="output stem of the PNGs")
    args = p.parse_args()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    env = gym.make("HOI/Handover-v0", setting=args.setting, split="s0", subset="test", render_mode="rgb_array")
    sim = env.unwrapped
    expert = HandoverExpert()
    obs, info = env.reset(seed=0, options={"scene": args.scene})
    expert.reset(env)
    done = False
    while not done:
        action, grasp = expert.act(obs, env)
        if grasp:  # the pictures: the moment the grasp phase starts
            pictures = [env.render(), sim.sim.render(**SCENE_VIEW, camera=sim.panda.camera),
                        render_points(obs["points"], size=env.render().shape[0])]
            for name, picture in zip(("scene", "wrist", "points"), pictures):
                Image.fromarray(picture).save(f"{args.out}_{name}.png")
            Image.fromarray(np.concatenate(pictures, axis=1)).save(f"{args.out}.png")
            obs, _, terminated, truncated, info = grasp_and_retreat(env)
        else:
            obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    env.close()
    print(f"scene {args.scene} ({info['object_name']}): {info['status']} after {info['time']:.2f} s")
    print(f"wrote {args.out}.png and its parts {args.out}_scene.png, _wrist.png, _points.png")


if __name__ == "__main__":
    main()
