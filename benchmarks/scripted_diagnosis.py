"""Where the scripted approach+close loses grasps: the approach or the closing, and how repeatable a
reference's outcome is across reset noise. On ``--refs`` spread right-hand train references:

- ``oracle_f<f>``: the wrist starts AT the label, the fingers a fraction f of the way from the
  generator's opening pose to the label (no reset noise), then ApproachClosePolicy closes; f = 1 is
  the label itself. Against ``start`` (the reference's own pre-grasp start with reset noise) this
  separates the approach's losses from the closing's.
- ``torque_<c>``: the oracle at f = 0.78 with closing torque cap c [N m] (default cap 0.3).
- ``repeat``: held on seed 0, the fraction of seeds 1..3 that also hold (selection by reachability
  relies on it being high).

Prints ``name: value`` lines (success rates).

    python benchmarks/scripted_diagnosis.py [--refs 30]
"""

from __future__ import annotations

import argparse

import numpy as np

from hoi_gym.envs import DGraspMotionEnv
from hoi_gym.evaluation import ApproachClosePolicy, run_episode
from hoi_gym.grasps import load_reference_set
from hoi_gym.grasps.pregrasp import pregrasp_qpos


def _held(env, refs, starts=None, torque=None, seed=0) -> np.ndarray:
    """(len(refs),) success of ApproachClosePolicy on each reference, from ``starts`` if given."""
    out = []
    for i, ref in enumerate(refs):
        r = ref if starts is None else ref.replace(start_qpos=starts[i])
        out.append(run_episode(env, ApproachClosePolicy(torque=torque), r, False, seed + i, stop_on_failure=True)["success"])
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--refs", type=int, default=30)
    args = parser.parse_args()
    train = load_reference_set("ycb", "right", "train")
    refs = train[::max(len(train) // args.refs, 1)][:args.refs]
    quiet = DGraspMotionEnv(references=refs, reset_noise_pos=0.0, reset_noise_rot=0.0, reset_lift=0.0)
    noisy = DGraspMotionEnv(references=refs)

    def oracle(f: float) -> list[np.ndarray]:
        return [pregrasp_qpos(r.qpos, np.zeros(3), f) for r in refs]

    print(f"references: {len(refs)}")
    start = _held(noisy, refs)
    print(f"start: {start.mean():.2f}")
    for f in (1.0, 0.9, 0.78):
        print(f"oracle_f{f}: {_held(quiet, refs, oracle(f)).mean():.2f}")
    for cap in (0.15, 0.5, 0.75):
        print(f"torque_{cap}: {_held(quiet, refs, oracle(0.78), torque=cap).mean():.2f}")
    held = start > 0
    again = np.mean([_held(noisy, [r for r, h in zip(refs, held) if h], seed=1000 * s) for s in (1, 2, 3)]) if held.any() else np.nan
    print(f"repeat: {again:.2f}")


if __name__ == "__main__":
    main()
