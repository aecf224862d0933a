"""Complete the bundled grasp references with what the generator now records: a pre-grasp start
pose (``start_qpos``) and force-derived target contacts, where a reference lacks them
(:func:`hoi_gym.synthesis.generator.complete_references`): hoi_gym/grasps/data/ycb_{right,left}.npz,
rewritten in place with their splits.

    python scripts/complete_reference_sets.py [--seed 0]

Sets from ``scripts/generate_reference_set.py`` carry both already; this completes sets written
before the generator did.
"""

from __future__ import annotations

import argparse
from importlib import resources

from hoi_gym.grasps import load_references, save_references
from hoi_gym.synthesis.generator import complete_references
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
            filled = complete_references(refs, seed=args.seed)
            save_references(path, filled, splits=splits)
            starts = sum(r.start_qpos is None for r in refs)
            targets = sum(not r.quality.get("force_targets") for r in refs)
            print(f"{path}: {starts} start poses and {targets} force-derived target sets added "
                  f"to {len(refs)} references")


if __name__ == "__main__":
    main()
