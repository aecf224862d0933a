"""The foundation demo: synthesize a grasp on a YCB proxy, hold it with PD with the table removed.

    python -m hoi_gym.demo --object ycb/005_tomato_soup_can --out out

Synthesizes a grasp reference on the object with the SynH2R-style generator, then runs the evaluation's
Label+PD protocol on it in HOI/DGraspMotion-v0 (hand at the reference, PD holds it, the table is
removed, the object must stay in the hand for ``--hold`` seconds) and reports what happened; writes
``grasp.png`` (the reference grasp) and ``hold.png`` (the end of the hold).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from PIL import Image

from hoi_gym.envs import DGraspMotionEnv
from hoi_gym.evaluation import run_episode, zero_policy
from hoi_gym.grasps import GraspReference, generate
from hoi_gym.objects import ObjectAsset, load_object

SETTLE_STEPS = 7  # about 0.2 s at the table before it is removed


def hold(ref: GraspReference, obj: ObjectAsset, hold_s: float, render: tuple[int, int] = (640, 480),
         ) -> tuple[dict, list[np.ndarray]]:
    """The Label+PD protocol of the evaluation (hoi_gym.evaluation) on one reference: the hand starts
    at ``ref`` and PD holds it there, the table is removed after ``SETTLE_STEPS`` and the object must
    stay in the hand for ``hold_s`` seconds. Returns the episode's figures and two frames (the grasp
    on the table, the end of the hold)."""
    env = DGraspMotionEnv(side=ref.side, references=[ref], grasp_steps=SETTLE_STEPS, window_s=hold_s,
                          render_mode="rgb_array", width=render[0], height=render[1])
    images: list[np.ndarray] = []
    try:
        result = run_episode(env, zero_policy, ref, from_label=True, seed=0, asset=obj, images=images)
    finally:
        env.close()
    return result, images


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="ycb/005_tomato_soup_can")
    parser.add_argument("--side", default="right", choices=["right", "left"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hold", type=float, default=2.0, help="seconds to hold after the table is removed")
    parser.add_argument("--out", type=Path, default=Path("out"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    obj = load_object(args.object)
    print(f"object: {obj.name}  mass {obj.mass:.3f} kg  size {np.round(obj.extents * 100, 1)} cm")
    start = time.perf_counter()
    ref = generate(obj, side=args.side, n=1, seed=args.seed)[0]
    q = ref.quality
    print(f"grasp reference ({time.perf_counter() - start:.2f} s): {q['n_contact_fingers']:.0f} fingers "
          f"in contact (thumb {'yes' if q['thumb_contact'] else 'no'}), palm contact "
          f"{'yes' if q['palm_contact'] else 'no'}, max penetration {q['penetration_mm']:.1f} mm, "
          f"{int(ref.target_contacts.sum())} target contact links")
    result, images = hold(ref, obj, args.hold)
    held = result["success"] == 1.0
    print(f"Label+PD hold for {args.hold:.1f} s with the table removed: {'HELD' if held else 'DROPPED'} — "
          f"SimDist {result['sim_dist']:.1f} mm/s, object fell {result['drop_m'] * 1000:.1f} mm, "
          f"target contacts kept {result['contact_ratio']:.0%} of the time")
    if not held:
        print("(a static reference held by PD alone is often unstable: the thesis' motivation for "
              "learning the grasping policy)")
    for name, image in zip(("grasp.png", "hold.png"), images):
        Image.fromarray(image).save(args.out / name)
        print(f"wrote {args.out / name}")
    return result


if __name__ == "__main__":
    main()
