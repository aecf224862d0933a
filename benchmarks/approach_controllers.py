"""Can a scripted controller grasp from the D-Grasp start pose? Ceilings for "copy the label".

Every controller runs the full evaluation protocol of :mod:`hoi_gym.evaluation` (the earlier start
pose, ``start_pose="open"``: ``start_distance`` behind the label in the open pose; 60 grasping steps
on the table, table removed, 5 s hold) on a spread subset of a bundled reference split, with the
action space [-b, b]:

- ``zero``: wrist guidance alone; the fingers stay open.
- ``tracking``: :func:`hoi_gym.evaluation.label_tracking_policy` (wrist rotation and fingers driven
  straight at the label).
- ``staged``: open until the wrist has arrived (step ``wait``), then the finger targets interpolate
  from the open pose to the label over ``1 / rate`` steps.
- ``staged_pinned``: as ``staged``, with the wrist held at the label's world position from then on
  (instead of wrist guidance, which follows the object as the fingers push it).
- ``squeeze``: a constant closing residual ``c`` on every closing joint, heading for the
  generator's fully closed pose (torque-like: the residual is on the current angles), as the
  generator's compliant closing does.
- ``approach_close``: :class:`hoi_gym.evaluation.ApproachClosePolicy` from the references'
  pre-grasp starts (``start_pose="pregrasp"``, the env's default), for comparison.

Per controller: ``success``, ``contact_ratio`` and, at the last grasping step, the medians of the
object's displacement from its start and the wrist's distance from the label (both in cm, world).
``label_pd``: Label+PD on the same references (start at the label, the table removed at once).
``<name>_at_label`` (zero and tracking): the same protocol started at the label without reset noise:
the 60 grasping steps on the table with wrist guidance, then the hold. Prints ``name: value`` lines.

    python benchmarks/approach_controllers.py [--every 21] [--bound 20]
"""

from __future__ import annotations

import argparse
import time
from typing import Callable

import numpy as np

from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.evaluation import (ApproachClosePolicy, Policy, bounded_action, evaluate, label_tracking_policy,
                                run_episode, summarize, zero_policy)
from hoi_gym.grasps import load_reference_set, synthesis_poses
from hoi_gym.tasks import dgrasp as task


def staged(wait: int, rate: float, pinned: bool = False) -> Policy:
    """Fingers open until step ``wait``, then interpolated to the label at ``rate`` per step;
    ``pinned``: the wrist held at the label's world position from ``wait`` on."""
    start: dict[str, np.ndarray] = {}

    def policy(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
        q, t = env.hand_qpos(), env.steps
        a = label_tracking_policy(env, obs).astype(np.float64)  # the wrist rotation heads for the label
        a[6:] = 0.0
        if t >= wait:
            if t == wait:  # the finger angles the interpolation starts from, once per episode
                start["q"] = q[6:].copy()
            q0 = start["q"]
            goal = q0 + min(1.0, (t - wait + 1) * rate) * (env.reference.qpos[6:] - q0)
            a[6:] = (goal - q[6:]) / task.ACTION_SCALE[6:]
            if pinned:
                guide = task.wrist_guidance_target(env.goal.wrist_pos, *env.object_pose())
                a[:3] = (env.reference.qpos[:3] - guide) / task.ACTION_SCALE[:3]
        return bounded_action(env, a)

    return policy


def squeeze(c: float) -> Policy:
    """A constant residual ``c`` on every joint that closes, towards :func:`synthesis_poses.closed`."""
    closed = synthesis_poses.closed()
    closing = np.abs(closed - synthesis_poses.preshape()) > 1e-6

    def policy(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
        a = label_tracking_policy(env, obs).astype(np.float64)  # the wrist rotation heads for the label
        a[6:] = np.where(closing, c * np.sign(closed - env.hand_qpos()[6:]), 0.0)
        return bounded_action(env, a)

    return policy


def measured(policy: Policy, rows: list) -> Policy:
    """``policy``, recording (object displacement, wrist distance from the label) [cm] at the last
    grasping step of each episode into ``rows``."""
    def wrapped(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
        if env.steps == env.grasp_steps - 1:
            moved = np.linalg.norm(env.data.xpos[env.object_body] - env.reference.object_pos)
            rows.append((100 * moved, 100 * np.linalg.norm(env.hand_qpos()[:3] - env.reference.qpos[:3])))
        return policy(env, obs)

    return wrapped


CONTROLLERS: dict[str, Callable[[], Policy]] = {
    "zero": lambda: zero_policy,
    "tracking": lambda: label_tracking_policy,
    "staged": lambda: staged(wait=35, rate=0.1),
    "staged_pinned": lambda: staged(wait=35, rate=0.1, pinned=True),
    "squeeze": lambda: squeeze(3.0),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--side", default="right")
    parser.add_argument("--split", default="train")
    parser.add_argument("--every", type=int, default=21, help="take every n-th reference of the split")
    parser.add_argument("--bound", type=float, default=20.0, help="action space [-b, b]")
    args = parser.parse_args()
    refs = load_reference_set("ycb", args.side, args.split)[::args.every]
    t0 = time.perf_counter()
    print(f"references: {len(refs)}")
    print(f"label_pd_success: {summarize(evaluate(zero_policy, refs, from_label=True))['success']:.3f}")
    runs = [(name, make, "open") for name, make in CONTROLLERS.items()] + [("approach_close", ApproachClosePolicy, "pregrasp")]
    for name, make, start in runs:
        env = DGraspMotionEnv(side=args.side, references=refs, action_bound=args.bound, start_pose=start)
        rows: list = []
        s = summarize([run_episode(env, measured(make(), rows), ref, False, i) for i, ref in enumerate(refs)])
        env.close()
        moved, wrist = np.median(np.array(rows), axis=0)
        print(f"{name}_success: {s['success']:.3f}")
        print(f"{name}_contact_ratio: {s['contact_ratio']:.3f}")
        print(f"{name}_object_moved_cm: {moved:.1f}")
        print(f"{name}_wrist_from_label_cm: {wrist:.1f}")
    at_label = [ref.replace(start_qpos=ref.qpos) for ref in refs]
    for name in ("zero", "tracking"):
        s = summarize(evaluate(CONTROLLERS[name](), at_label, action_bound=args.bound, reset_noise_pos=0.0,
                               reset_noise_rot=0.0, reset_lift=0.0))
        print(f"{name}_at_label_success: {s['success']:.3f}")
        print(f"{name}_at_label_contact_ratio: {s['contact_ratio']:.3f}")
    print(f"seconds: {time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
