"""Generate a synthetic handover set (plans of hoi_gym.human; SPEC §4): every object x every subject.

    python scripts/generate_handover_set.py                       # the bundled set: 21 YCB proxies x 10 subjects
    python scripts/generate_handover_set.py --collection procedural --objects 1000 --out out/handovers_1000.npz

Each (object, subject) plan is drawn from its own seed, so the set does not depend on the order or on
``--workers``. Finished objects are saved at once under ``--work``, so an interrupted run continues
where it stopped. An (object, subject) for which the generator finds no grasp from the human's side is
left out and listed at the end.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor, as_completed
from importlib import resources
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_gym.human import make_subjects
from hoi_gym.human.sets import handover_set_file, load_plans, save_plans
from hoi_gym.objects import list_objects, load_object
from hoi_gym.synthesis.handover import plan_handover


def _object(index: int, name: str, subjects, seed: int, out: Path) -> list[str]:
    """Plan ``name``'s handovers by every subject into ``out`` unless it exists; the subjects left out."""
    if out.exists():
        return []
    asset = load_object(name)
    plans, missing = [], []
    for k, subject in enumerate(subjects):
        plan = plan_handover(asset, subject, np.random.default_rng((seed, index, k)))
        if plan is None:
            missing.append(f"{name} x {subject.name}")
        else:
            plans.append(plan)
    if plans:
        save_plans(out, plans)
    else:
        out.with_suffix(".empty").touch()
    return missing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--collection", default="ycb", choices=("ycb", "procedural"))
    parser.add_argument("--objects", type=int, default=None, help="procedural: how many objects")
    parser.add_argument("--subjects", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--work", type=Path, default=Path("out/handover_set_work"))
    parser.add_argument("--out", type=Path, default=None, help="default: the bundled set of --collection")
    args = parser.parse_args()
    names = list_objects(args.collection, n=args.objects, seed=args.seed) if args.collection == "procedural" \
        else list_objects(args.collection)
    subjects = make_subjects(args.subjects, seed=args.seed)
    args.work.mkdir(parents=True, exist_ok=True)
    parts = [args.work / f"{i:05d}_{name.replace('/', '_')}.npz" for i, name in enumerate(names)]
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(_object, i, name, subjects, args.seed, part) for i, (name, part) in enumerate(zip(names, parts))]
        missing = [m for f in tqdm(as_completed(futures), total=len(futures), desc="objects") for m in f.result()]
    plans = [p for part in parts if part.exists() for p in load_plans(part)]
    with resources.as_file(handover_set_file(args.collection)) as default:
        out = args.out or default
        out.parent.mkdir(parents=True, exist_ok=True)
        save_plans(out, plans)
    print(f"{out}: {len(plans)} scenes ({len(names)} objects x {len(subjects)} subjects)")
    for m in missing:
        print(f"no grasp from the human's side: {m}")


if __name__ == "__main__":
    main()
