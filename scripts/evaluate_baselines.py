"""Evaluate the non-learned D-Grasp baselines on the bundled YCB references and write the table.

    python scripts/evaluate_baselines.py [--side right] [--out results/dgrasp_baselines] [--perturb 1.0]

Label+PD: the hand starts at each label and PD holds it; the table is removed after the first step
and the object must stay in the hand for 5 s (SPEC §1). Label+IK: the same, on labels first corrected
offline so their target-contact links rest on the surface (hoi_gym.synthesis.correction). Scripted
approach+close: hoi_gym.evaluation.ApproachClosePolicy from each reference's pre-grasp start, the full
protocol (60 grasping steps on the table, then the table removed and the 5 s hold). ``--perturb s``
evaluates noisy copies of the references instead (hoi_gym.grasps.perturb at scale s, seeded per
reference: labels as imperfect as synthesized or image-based ones). Writes <out>.json and <out>.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from hoi_gym.evaluation import BASELINES, ApproachClosePolicy, evaluate, summarize, write_results, zero_policy
from hoi_gym.grasps import load_reference_set, perturb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--side", default="right", choices=["right", "left"])
    parser.add_argument("--out", type=Path, default=None,
                        help="default: results/dgrasp_baselines[_left][_perturbed]")
    parser.add_argument("--perturb", type=float, default=0.0, help="label noise scale (0: the references as they are)")
    parser.add_argument("--workers", type=int, default=2, help="processes (the results do not depend on it)")
    args = parser.parse_args()
    out = args.out or Path("results/dgrasp_baselines" + ("_left" if args.side == "left" else "")
                           + ("_perturbed" if args.perturb else ""))

    def references(split: str) -> list:
        refs = load_reference_set("ycb", args.side, split)
        return [perturb(r, args.perturb, seed=i) for i, r in enumerate(refs)] if args.perturb else refs

    rows, start = {}, time.perf_counter()
    for name, prepare in BASELINES.items():
        rows[name] = {}
        for split in ("train", "test"):
            refs = prepare(references(split))
            rows[name][split] = summarize(evaluate(zero_policy, refs, from_label=True, desc=f"{name} {split}",
                                                    workers=args.workers))
            print(name, split, rows[name][split])
    rows["Scripted approach+close"] = {
        split: summarize(evaluate(ApproachClosePolicy(), references(split), desc=f"scripted {split}",
                                                    workers=args.workers))
        for split in ("train", "test")}
    print("Scripted approach+close", rows["Scripted approach+close"])
    meta = {"side": args.side, "references": "bundled ycb", "perturb": args.perturb, "mujoco": mujoco.__version__,
            "wall_clock_s": round(time.perf_counter() - start, 1),
            "command": "python scripts/evaluate_baselines.py" + (" --side left" if args.side == "left" else "")
                       + (f" --perturb {args.perturb}" if args.perturb else "")}
    write_results(rows, out, meta)
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")


if __name__ == "__main__":
    main()
