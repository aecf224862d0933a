"""How good are the bundled grasp references as grasps? Figures that bound what any policy trained
on them can reach, on a spread subset of one reference split.

- ``contact_links_at_label`` / ``target_links``: links touching the object with the hand set exactly
  at the label (MuJoCo's contacts at that pose), against the label's target contacts;
  ``contact_links_after_hold``: still touching after PD has held the label for 10 control steps
  (object free on the table): labels whose fingers merely rest on the surface lose their contacts.
- ``hold_rate_generator``: the fraction that passed the generator's hold test (slip < ``hold_select``), from
  the references' own ``quality["hold_slip_mm"]`` (NaN where a set predates the test).
- ``success_label_pd``: Label+PD (start at the label, PD holds it, table removed at once).
- ``success_tracking_bound_<b>``: :func:`hoi_gym.evaluation.label_tracking_policy` through the full
  evaluation protocol (approach from the start pose, 60 grasping steps, table removed, 5 s hold), with
  the action space [-b, b]: b = 1 is the env default, 100 lets a residual reach any label angle in one step.

Prints ``name: value`` lines.

    python benchmarks/label_quality.py [--split train] [--every 14]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from hoi_gym.envs import DGraspEnv
from hoi_gym.evaluation import evaluate, label_tracking_policy, summarize, zero_policy
from hoi_gym.grasps import load_reference_set
from hoi_gym.synthesis import GeneratorConfig

HOLD_SLIP_MM = 1000.0 * GeneratorConfig().hold_select  # what the generator's selection counts as holding


def label_contacts(refs, hold_steps: int = 10) -> tuple[float, float, float]:
    """Means over ``refs`` of (links touching the object with the hand exactly at the label, the
    same after PD has held the label ``hold_steps`` control steps, target links)."""
    env = DGraspEnv(side=refs[0].side, references=list(refs))
    touching = lambda: np.count_nonzero(env.state().link_forces > 0)
    at_label, held, targets = [], [], []
    for i, ref in enumerate(refs):
        env.reset(seed=i, options={"reference": ref, "start_qpos": ref.qpos, "hold_pose": ref.qpos})
        mujoco.mj_forward(env.model, env.data)
        at_label.append(touching())
        for _ in range(hold_steps):
            env.step(np.zeros(env.action_space.shape, np.float32))
        held.append(touching())
        targets.append(np.count_nonzero(ref.target_contacts))
    env.close()
    return float(np.mean(at_label)), float(np.mean(held)), float(np.mean(targets))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--collection", default="ycb")
    parser.add_argument("--side", default="right")
    parser.add_argument("--split", default="train")
    parser.add_argument("--every", type=int, default=14, help="take every n-th reference of the split")
    args = parser.parse_args()
    refs = load_reference_set(args.collection, args.side, args.split)[::args.every]
    start = time.perf_counter()
    print(f"references: {len(refs)}")
    at_label, held, targets = label_contacts(refs)
    print(f"contact_links_at_label: {at_label:.2f}")
    print(f"contact_links_after_hold: {held:.2f}")
    print(f"target_links: {targets:.2f}")
    slips = np.array([r.quality.get("hold_slip_mm", np.nan) for r in refs])
    print(f"hold_rate_generator: {float('nan') if np.isnan(slips).any() else np.mean(slips <= HOLD_SLIP_MM):.3f}")
    print(f"success_label_pd: {summarize(evaluate(zero_policy, refs, from_label=True))['success']:.3f}")
    for bound in (1.0, 100.0):
        result = summarize(evaluate(label_tracking_policy, refs, action_bound=bound))
        print(f"success_tracking_bound_{bound:g}: {result['success']:.3f}")
    print(f"wall_clock_s: {time.perf_counter() - start:.1f}")


if __name__ == "__main__":
    main()
