"""Give every bundled grasp reference a pre-grasp start pose (``start_qpos``) where it has none:
hoi_gym/grasps/data/ycb_{right,left}.npz, rewritten in place with their splits.

    python scripts/add_start_poses.py [--seed 0]

New reference sets from ``scripts/generate_reference_set.py`` carry their starts already (the
generator records one per reference); this fills in sets written before it did.
"""

from __future__ import annotations

import argparse
from importlib import resources

from hoi_gym.grasps import load_references, save_references
from hoi_gym.grasps.generator import with_start_poses
from hoi_gym.grasps.reference_sets import reference_set_file


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sides", nargs="+", default=["right", "left"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for side in args.sides:
        with resources.as_file(reference_set_file("ycb", side)) as path:
            splits = [s for split in ("train", "test") for s in [split] * len(load_references(path, split))]
            refs = load_references(path, "train") + load_references(path, "test")
            filled = with_start_poses(refs, seed=args.seed)
            save_references(path, filled, splits=splits)
            added = sum(r.start_qpos is None for r in refs)
            print(f"{path}: start poses for {added} of {len(refs)} references")


if __name__ == "__main__":
    main()
