"""Regenerate the bundled grasp reference sets: hoi_gym/grasps/data/ycb_{right,left}.npz.

For each of the 21 YCB proxies and each hand, synthesize ``--train + --test`` references with
hoi_gym.grasps.generate (random approach directions; two references per call, from successive seeds
of the (object, hand)) and split them.
Work is spread over ``--workers`` processes and checkpointed per (object, hand) under ``--work``,
so an interrupted run continues where it stopped.

    python scripts/generate_reference_set.py            # both hands, 20 train + 6 test each
"""

from __future__ import annotations

import argparse
import zlib
from importlib import resources
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from hoi_gym.grasps import GeneratorConfig, generate, load_references, save_references
from hoi_gym.grasps.reference_sets import reference_set_file
from hoi_gym.objects import list_objects, load_object


CHUNK = 2  # references per generate() call: a run of rejected placements costs one chunk, not the object
TRIES_PER_CHUNK = 4  # seeds tried per chunk (each first on the table, then without it)


def _job(name: str, side: str, n: int, out: Path) -> str:
    """Synthesize the references of one (object, hand) into ``out``, unless it exists; returns a
    note on the chunks that needed the table-free fallback. References come ``CHUNK`` at a time,
    each chunk from the next seed of the (object, hand) that yields one: on the table first, then
    without it, as the thesis does for labels with no notion of support (thin objects lying flat
    cannot be grasped on the table often enough); those record ``quality["table"] = 0``."""
    if out.exists():
        return ""
    obj, base = load_object(name), zlib.crc32(f"{name}/{side}".encode())
    refs, table_free, seed = [], 0, base
    while len(refs) < n:
        k = min(CHUNK, n - len(refs))
        for _ in range(TRIES_PER_CHUNK):
            seed += 1
            chunk = _chunk(obj, side, k, seed)
            if chunk is not None:
                break
        else:
            raise RuntimeError(f"{name} ({side}): no {k} grasps from {TRIES_PER_CHUNK} seeds, with or without the table")
        refs += chunk
        table_free += sum(r.quality["table"] == 0 for r in chunk)
    save_references(out, refs)
    return f"{name} ({side}): {table_free} of {n} synthesized without the table" if table_free else ""


def _chunk(obj, side: str, k: int, seed: int) -> list | None:
    """``k`` references from ``seed``, on the table, else without it; None if neither works."""
    for config in (None, GeneratorConfig(table=False)):
        try:
            return generate(obj, side=side, n=k, seed=seed, config=config)
        except RuntimeError as err:  # too few candidates passed; anything else is a real error
            if "passed the quality" not in str(err):
                raise
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sides", nargs="+", default=["right", "left"])
    parser.add_argument("--train", type=int, default=20)
    parser.add_argument("--test", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", type=Path, default=Path("out/reference_set_work"))
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    names = list_objects("ycb")
    n = args.train + args.test
    parts = {(name, side): args.work / f"{name.replace('/', '_')}_{side}_n{n}.npz"
             for side in args.sides for name in names}
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(_job, name, side, n, path) for (name, side), path in parts.items()]
        notes = [f.result() for f in tqdm(as_completed(futures), total=len(futures), desc="objects x hands")]
    for note in filter(None, notes):
        print(note)
    for side in args.sides:
        refs, splits = [], []
        for name in names:
            chunk = load_references(parts[name, side])
            refs += chunk
            splits += ["train"] * args.train + ["test"] * (len(chunk) - args.train)
        with resources.as_file(reference_set_file("ycb", side)) as path:
            save_references(path, refs, splits=splits)
            print(f"{path}: {len(refs)} references ({splits.count('train')} train, {splits.count('test')} test)")


if __name__ == "__main__":
    main()
