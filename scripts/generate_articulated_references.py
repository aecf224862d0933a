"""Generate grasp and articulation references on the 10 ARCTIC stand-ins (ArtiGrasp, SPEC §2):
for each object, hand and kind, ``--n`` references with hoi_gym.synthesis.generate_articulated
('grasp' on ``--grasp-part``, 'articulate' on the top, each at its default angle), two per call,
from successive seeds of the (object, hand, kind), on the table first and without it where that
falls short (those record ``quality["table"] = 0``).

Work is spread over ``--workers`` processes and checkpointed per (object, hand, kind) and per
finished chunk under ``--work``, so an interrupted run continues where it stopped; the references
of each hand end up in ``--out/arctic_<side>.npz``.

    python scripts/generate_articulated_references.py                # both hands, both kinds, 8 each
    python scripts/generate_articulated_references.py --objects arctic/laptop --sides right --n 2
    python scripts/generate_articulated_references.py --bundled      # the set bundled for the ArtiGrasp envs

``--bundled`` regenerates ``hoi_gym/grasps/data/arctic_<side>.npz``, the references the ArtiGrasp envs
use by default: ``ARCTIC_PER_KIND`` per object, hand and kind on ``ARCTIC_OBJECTS``
(:mod:`hoi_gym.grasps.reference_sets`).
"""

from __future__ import annotations

import argparse
import time
import warnings
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from hoi_gym.grasps import load_references, save_references
from hoi_gym.grasps.reference import KINDS
from hoi_gym.grasps.reference_sets import ARCTIC_OBJECTS, ARCTIC_PER_KIND, extend_in_chunks, set_notes
from hoi_gym.objects import list_articulated, load_articulated
from hoi_gym.objects.articulated import PART_NAMES
from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, generate_articulated

CHUNK = 2  # references per call: a run of rejected placements costs one chunk, not the object
SEEDS_PER_REFERENCE = 8  # seeds an (object, hand, kind) may try per reference before it ends short


def _job(name: str, side: str, kind: str, part: str, n: int, out: Path) -> str:
    """Synthesize the references of one (object, hand, kind) on ``part`` into ``out``, unless it
    exists; returns a note on the table-free fallback and on a short set. ``CHUNK`` references per
    seed (:func:`_chunk`); after ``SEEDS_PER_REFERENCE * n`` seeds the set ends with what it has;
    every finished chunk is saved at once (``extend_in_chunks``), so a rerun continues after it."""
    if out.exists():
        return ""
    asset = load_articulated(name)
    refs, seeds = extend_in_chunks(out, n, zlib.crc32(f"{name}/{side}/{kind}/{part}".encode()),
                                   SEEDS_PER_REFERENCE * n, lambda k, seed: _chunk(asset, side, kind, part,
                                                                                 min(CHUNK, k), seed))
    return set_notes(f"{name} ({side}, {kind} on the {part})", refs, n, seeds)


def _chunk(asset, side: str, kind: str, part: str, k: int, seed: int) -> list | None:
    """Up to ``k`` references from ``seed``: on the table, and where that call falls short (its
    ShortfallWarning, silenced: the next config or seed fills in) the rest without it; None if none."""
    refs = []
    for config in (None, GeneratorConfig(table=False)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShortfallWarning)
            refs += generate_articulated(asset, side, kind, k - len(refs), seed, part=part, config=config)
        if len(refs) == k:
            break
    return refs or None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", nargs="+", default=list_articulated("arctic"))
    parser.add_argument("--sides", nargs="+", default=["right", "left"])
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    parser.add_argument("--grasp-part", default="base", choices=PART_NAMES, help="the part 'grasp' references hold")
    parser.add_argument("--n", type=int, default=8, help="references per (object, hand, kind)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", type=Path, default=Path("out/articulated_reference_work"))
    parser.add_argument("--out", type=Path, default=Path("out/articulated_references"))
    parser.add_argument("--bundled", action="store_true",
                        help="the envs' bundled set: its objects and --n, written to hoi_gym/grasps/data")
    args = parser.parse_args()
    if args.bundled:
        args.objects, args.n = list(ARCTIC_OBJECTS), ARCTIC_PER_KIND
        args.out = Path(__file__).resolve().parents[1] / "hoi_gym" / "grasps" / "data"
    args.work.mkdir(parents=True, exist_ok=True)
    jobs = {(name, side, kind, "top" if kind == "articulate" else args.grasp_part):
            args.work / f"{name.replace('/', '_')}_{side}_{kind}_n{args.n}.npz"
            for side in args.sides for name in args.objects for kind in args.kinds}
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(_job, *job, args.n, path) for job, path in jobs.items()]
        notes = [f.result() for f in tqdm(as_completed(futures), total=len(futures), desc="objects x hands x kinds")]
    for note in filter(None, notes):
        print(note)
    args.out.mkdir(parents=True, exist_ok=True)
    for side in args.sides:
        refs = [r for (_, s, _, _), path in jobs.items() if s == side and path.exists() for r in load_references(path)]
        if not refs:
            print(f"{side} hand: no references")
            continue
        path = args.out / f"arctic_{side}.npz"
        save_references(path, refs)
        seconds = sum(r.quality["time_s"] for r in refs) / len(refs)
        print(f"{path}: {len(refs)} references of {args.n * len(args.objects) * len(args.kinds)} asked "
              f"({seconds:.1f} s of search each; {time.perf_counter() - start:.0f} s in all)")


if __name__ == "__main__":
    main()
