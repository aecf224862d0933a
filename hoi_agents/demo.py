"""The main demo: the bundled grasping policy grasps a YCB proxy, the motion synthesis module carries
it to a 6D goal, and the Label+PD baseline tries the same reference for contrast.

    python -m hoi_agents.demo [--object ycb/003_cracker_box] [--goal-range easy] [--seed 0] [--out out]

Prints the D-Grasp metrics of both episodes (success, SimDist, MPE, geodesic error, interpenetration,
contact ratio) and writes ``demo.gif`` (the policy's episode), ``grasp.png`` (end of grasping) and
``goal.png`` (end of the motion) to ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image

from hoi_gym.envs import DGraspMotionEnv
from hoi_gym.evaluation import run_episode, zero_policy
from hoi_gym.grasps import load_reference_set

from hoi_agents.policy import load_policy

DEFAULT_OBJECT = "ycb/003_cracker_box"
VIDEO_EVERY = 2  # one GIF frame every 2 control steps (about 17 fps of sim time)


def _describe(name: str, r: dict) -> str:
    if r["sim_unstable"]:
        return f"{name}: the simulation became unstable"
    verdict = "HELD" if r["success"] == 1.0 else "DROPPED"
    return (f"{name}: {verdict} — SimDist {r['sim_dist']:.1f} mm/s, MPE {r['mpe'] * 100:.1f} cm, geodesic "
            f"{r['geodesic']:.2f} rad, interpenetration {r['interpenetration_cm3']:.2f} cm³, "
            f"target contacts {r['contact_ratio']:.0%}")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="bundled", help="checkpoint or policy file, or 'bundled'")
    parser.add_argument("--object", default=DEFAULT_OBJECT)
    parser.add_argument("--split", default="test", choices=["train", "test"], help="reference split to draw from")
    parser.add_argument("--goal-range", default="easy", choices=["easy", "hard"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"))
    parser.add_argument("--out", type=Path, default=Path("out"))
    args = parser.parse_args(argv)

    policy = load_policy(None if args.policy == "bundled" else args.policy)
    side = policy.config.env.side
    refs = [r for r in load_reference_set(policy.config.env.collection, side, args.split) if r.object_name == args.object]
    if not refs:
        raise SystemExit(f"no {args.split} references of {args.object!r} for the {side} hand")
    ref = refs[args.seed % len(refs)]
    meta = policy.meta
    print(f"policy: {args.policy} ({meta.get('frames', '?')} training frames, {meta.get('wall_clock_h', '?')} h)")
    print(f"object: {args.object}, reference {args.seed % len(refs)} of {len(refs)} ({args.split}), "
          f"goal: random {args.goal_range} (seed {args.seed})")
    args.out.mkdir(parents=True, exist_ok=True)
    env = DGraspMotionEnv(side=side, references=refs, goal_range=args.goal_range, render_mode="rgb_array",
                          width=args.size[0], height=args.size[1], **policy.env_kwargs)
    stills, frames = [], []
    try:
        ours = run_episode(env, policy, ref, False, args.seed, images=stills, goal=None, video=frames,
                           video_every=VIDEO_EVERY)
        goal = (env.goal_pos.copy(), env.goal_quat.copy())
        baseline = run_episode(env, zero_policy, ref, True, args.seed, goal=goal)
    finally:
        env.close()
    print(_describe("learned policy + motion synthesis", ours))
    print(_describe("Label+PD (the reference held by PD)", baseline))
    iio.imwrite(args.out / "demo.gif", np.stack(frames), duration=1000 * env.dt * VIDEO_EVERY, loop=0)
    for name, image in zip(("grasp.png", "goal.png"), stills):
        Image.fromarray(image).save(args.out / name)
    for name in ("demo.gif", "grasp.png", "goal.png"):
        print(f"wrote {args.out / name}")
    return {"policy": ours, "label_pd": baseline}


if __name__ == "__main__":
    main()
