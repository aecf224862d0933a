"""Generate grasp and articulation references on the 10 ARCTIC stand-ins (ArtiGrasp, SPEC §2):
for each object, hand and kind, ``--train + --test`` references with hoi_gym.synthesis.generate_articulated
('grasp' on ``--grasp-part`` at angle 0, 'articulate' on the top at its default angle or the
object's in ``ARTICULATE_ANGLES``), two per call, from successive seeds of the (object, hand, kind), on
the table first and without it where that falls short (those record ``quality["table"] = 0``), split
per (object, hand, kind) into train and test (``train_count``).

Work is spread over ``--workers`` processes and checkpointed per (object, hand, kind) and per
finished chunk under ``--work``, so an interrupted run continues where it stopped; the references
of each hand end up in ``--out/arctic_<side>.npz``.

    python scripts/generate_articulated_references.py                # both hands, both kinds, 3 + 1 each
    python scripts/generate_articulated_references.py --objects arctic/laptop --sides right --train 2 --test 0
    python scripts/generate_articulated_references.py --bundled      # the set bundled for the ArtiGrasp envs

``--bundled`` writes ``hoi_gym/grasps/data/arctic_<side>.npz``, the references the ArtiGrasp envs
use by default: ``ARCTIC_TRAIN`` + ``ARCTIC_TEST`` per object, hand and kind, articulation references
on ``ARCTIC_ARTICULATION_OBJECTS``, grasp references on ``ARCTIC_OBJECTS`` (:mod:`hoi_gym.grasps.reference_sets`;
those of ``GRASP_AIMS`` aimed at their point; all with the hold test's limit ``AIMED_HOLD_SLIP``, so that
none lets its object fall), restricted to ``--objects`` where given. It adds to the bundled files: an
(object, hand, kind) a file already has keeps its references, bit for bit and in their place
(``append_references``), and is not regenerated; the new sets follow them (delete the files to
regenerate them whole).

    python scripts/generate_articulated_references.py --bundled --objects arctic/mixer --workers 1
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
import warnings
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_gym.grasps import append_references, load_references, save_references
from hoi_gym.grasps.reference import KINDS
from hoi_gym.grasps.reference_sets import (AIMED_HOLD_SLIP, ARCTIC_ARTICULATION_OBJECTS, ARCTIC_OBJECTS, ARCTIC_TEST,
                                           ARCTIC_TRAIN, ARTICULATE_ANGLES, GRASP_AIMS, extend_in_chunks, set_notes,
                                           train_count)
from hoi_gym.objects import list_articulated, load_articulated
from hoi_gym.objects.articulated import PART_NAMES
from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, generate_articulated

CHUNK = 2  # references per call: a run of rejected placements costs one chunk, not the object
REPEAT = 1e-4  # hand poses (51,) this close in every coordinate [m, rad] are one grasp found twice (seen: 1.3e-6)
SEEDS_PER_REFERENCE = 8  # seeds an (object, hand, kind) may try per reference before it ends short


def _hold_slip(name: str, kind: str, bundled: bool) -> float:
    """The hold test's slip limit [m] of an (object, kind) set: ``AIMED_HOLD_SLIP`` for the grasps
    of ``--bundled`` or of ``GRASP_AIMS`` (the default, inf, keeps a grasp that drops its object),
    else the generator's default."""
    return AIMED_HOLD_SLIP if kind == "grasp" and (bundled or name in GRASP_AIMS) else GeneratorConfig.hold_slip


def _work_tag(name: str, kind: str, hold_slip: float) -> str:
    """The work file's mark of an aimed set (``GRASP_AIMS``) or one with a finite ``hold_slip``, so
    that a set made without the aim or limit (or with others) in the same ``--work`` is not taken for it."""
    aim = GRASP_AIMS.get(name) if kind == "grasp" else None
    if aim is None:
        return "" if math.isinf(hold_slip) else f"_slip{1000 * hold_slip:g}mm"
    return f"_aim{zlib.crc32(repr((aim, hold_slip)).encode()):08x}"


def _job(name: str, side: str, kind: str, part: str, angle: float | None, hold_slip: float, n: int,
         out: Path) -> str:
    """Synthesize the references of one (object, hand, kind) on ``part`` into ``out``, unless it
    exists (at hinge ``angle``, None: the kind's default; grasps on an object of ``GRASP_AIMS`` at
    its aim; the hold test's limit ``hold_slip`` [m]); returns a note on the table-free fallback and
    on a short set. ``CHUNK`` references per seed (:func:`_chunk`); after ``SEEDS_PER_REFERENCE * n``
    seeds the set ends with what it has; every finished chunk is saved at once (``extend_in_chunks``),
    so a rerun continues after it."""
    if out.exists():
        return ""
    asset = load_articulated(name)
    aim = GRASP_AIMS.get(name) if kind == "grasp" else None
    config = GeneratorConfig(hold_slip=hold_slip)
    refs, seeds = extend_in_chunks(out, n, zlib.crc32(f"{name}/{side}/{kind}/{part}".encode()),
                                   SEEDS_PER_REFERENCE * n, lambda k, seed: _chunk(asset, side, kind, part, angle,
                                                                                 min(CHUNK, k), seed, config, aim))
    return set_notes(f"{name} ({side}, {kind} on the {part})", refs, n, seeds)


def _chunk(asset, side: str, kind: str, part: str, angle: float | None, k: int, seed: int, config: GeneratorConfig,
           aim: tuple | None) -> list | None:
    """Up to ``k`` references from ``seed`` with ``config`` (aimed at ``aim``, None: the default):
    on the table, and where that call falls short (its ShortfallWarning, silenced: the next config or
    seed fills in) the rest without it. The table-free call draws the on-table call's placements
    first and re-finds the grasps the table played no part in (to within rounding): it is asked for
    all ``k`` and its repeats (hand poses within ``REPEAT``) are dropped. None if none."""
    refs = []
    for cfg in (config, dataclasses.replace(config, table=False)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShortfallWarning)
            found = generate_articulated(asset, side, kind, k, seed, part=part, angle=angle, config=cfg, aim=aim)
        new = [r for r in found if not any(np.allclose(r.qpos, s.qpos, rtol=0.0, atol=REPEAT) for s in refs)]
        refs += new[:k - len(refs)]
        if len(refs) == k:
            break
    return refs or None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", nargs="+", help="default: all 10 (with --bundled: the bundled set's)")
    parser.add_argument("--sides", nargs="+", default=["right", "left"])
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    parser.add_argument("--grasp-part", default="base", choices=PART_NAMES, help="the part 'grasp' references hold")
    parser.add_argument("--train", type=int, default=ARCTIC_TRAIN, help="train references per (object, hand, kind)")
    parser.add_argument("--test", type=int, default=ARCTIC_TEST, help="test references per (object, hand, kind)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", type=Path, default=Path("out/articulated_reference_work"))
    parser.add_argument("--out", type=Path, default=Path("out/articulated_references"))
    parser.add_argument("--bundled", action="store_true",
                        help="the envs' bundled set: its objects, kinds and counts, written to hoi_gym/grasps/data")
    args = parser.parse_args()
    if args.train < 1 or args.test < 0:
        parser.error(f"--train must be >= 1 and --test >= 0, got {args.train}, {args.test}")
    unknown = sorted(set(args.objects or ()) - set(list_articulated("arctic")))
    if unknown:  # a typo would otherwise select nothing, silently
        parser.error(f"--objects {unknown}: not ARCTIC stand-ins; they are {list_articulated('arctic')}")
    objects = {kind: args.objects or list_articulated("arctic") for kind in args.kinds}
    kept = {side: set() for side in args.sides}  # --bundled: the (object, kind) sets already bundled
    if args.bundled:
        objects = {kind: [name for name in names if args.objects is None or name in args.objects]
                   for kind, names in (("grasp", ARCTIC_OBJECTS), ("articulate", ARCTIC_ARTICULATION_OBJECTS))}
        args.kinds, args.train, args.test = list(KINDS), ARCTIC_TRAIN, ARCTIC_TEST
        args.out = Path(__file__).resolve().parents[1] / "hoi_gym" / "grasps" / "data"
        kept = {side: _bundled(args.out / f"arctic_{side}.npz") for side in args.sides}
    n = args.train + args.test
    args.work.mkdir(parents=True, exist_ok=True)
    slips = {(name, kind): _hold_slip(name, kind, args.bundled) for kind in args.kinds for name in objects[kind]}
    jobs = {(name, side, kind, "top" if kind == "articulate" else args.grasp_part,
             ARTICULATE_ANGLES.get(name) if kind == "articulate" else None, slips[name, kind]):
            args.work / f"{name.replace('/', '_')}_{side}_{kind}{_work_tag(name, kind, slips[name, kind])}_n{n}.npz"
            for side in args.sides for kind in args.kinds for name in objects[kind]
            if (name, kind) not in kept[side]}
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(_job, *job, n, path) for job, path in jobs.items()]
        notes = [f.result() for f in tqdm(as_completed(futures), total=len(futures), desc="objects x hands x kinds")]
    for note in filter(None, notes):
        print(note)
    args.out.mkdir(parents=True, exist_ok=True)
    for side in args.sides:
        refs, splits = [], []
        for (_, s, *_), path in jobs.items():
            if s == side and path.exists():  # no file: no references at all (its note says so)
                chunk = load_references(path)
                train = train_count(len(chunk), args.train, args.test)
                refs += chunk
                splits += ["train"] * train + ["test"] * (len(chunk) - train)
        if not refs:
            print(f"{side} hand: no new references")
            continue
        path = args.out / f"arctic_{side}.npz"
        (append_references if kept[side] else save_references)(path, refs, splits=splits)
        seconds = sum(r.quality["time_s"] for r in refs) / len(refs)
        print(f"{path}: {len(refs)} references of {n * sum(1 for job in jobs if job[1] == side)} asked"
              f"{' added' if kept[side] else ''}, {splits.count('train')} train, {splits.count('test')} test "
              f"({seconds:.1f} s of search each; {time.perf_counter() - start:.0f} s in all)")


def _bundled(path: Path) -> set[tuple[str, str]]:
    """The (object name, kind) sets a bundled file holds (none if there is no file)."""
    return {(r.object_name, r.kind) for r in load_references(path)} if path.exists() else set()


if __name__ == "__main__":
    main()
