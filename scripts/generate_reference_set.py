"""Regenerate the bundled grasp reference sets: hoi_gym/grasps/data/ycb_{right,left}.npz.

For each of the 21 YCB proxies and each hand, synthesize ``--train + --test`` references with
hoi_gym.grasps.generate (random approach directions; two references per call, from successive seeds
of the (object, hand)) and split them.
Work is spread over ``--workers`` processes and checkpointed per (object, hand) and per finished
chunk under ``--work``, so an interrupted run continues where it stopped.

    python scripts/generate_reference_set.py            # both hands, 20 train + 6 test each
    python scripts/generate_reference_set.py --reachability-seeds 3 --work out/work3   # stricter selection
    python scripts/generate_reference_set.py --reselect 3   # the finished sets, re-checked from 3 starts
    python scripts/generate_reference_set.py --objects procedural/0/{0..11} --sides right --train 0 --test 4 \
        --work out/unseen_work --out out/unseen      # objects no policy trained on: out/unseen_right.npz

``--objects`` takes YCB and procedural names (default: the 21 YCB proxies);
``--out STEM`` writes ``<STEM>_<side>.npz`` instead of the bundled sets (which it must, for other objects).

A work folder holds the sets of one selection rule: start another rule in a fresh ``--work``.
"""

from __future__ import annotations

import argparse
import warnings
import zlib
from importlib import resources
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from hoi_gym.evaluation import scripted_holds
from hoi_gym.grasps import load_references, save_references
from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, generate
from hoi_gym.grasps.reference_sets import extend_in_chunks, reference_set_file, set_notes, train_count
from hoi_gym.io import check_writable_dir
from hoi_gym.objects import COLLECTIONS, check_object_name, list_objects, load_object


CHUNK = 2  # references per generate() call: a run of rejected placements costs one chunk, not the object
SEEDS_PER_REFERENCE = 8  # seeds an (object, hand) may try per reference before it ends short


def _job(name: str, side: str, n: int, out: Path, reach_seeds: int = 1) -> str:
    """Synthesize the references of one (object, hand) into ``out``, unless it exists; returns a
    note on the table-free fallback and on a short set. References come ``CHUNK`` at a time, each
    chunk from the next seed of the (object, hand) that yields one: on the table first, then
    without it, as the thesis does for labels with no notion of support (thin objects lying flat
    cannot be grasped on the table often enough); those record ``quality["table"] = 0``. With
    ``reach_seeds`` > 0, only references the scripted approach+close holds from their start count
    (``_chunk``). A seed
    that yields neither is skipped; after ``SEEDS_PER_REFERENCE * n`` seeds the set ends with what
    it has. Every finished chunk is saved at once (``extend_in_chunks``: ``<out>.partial.npz``, each
    reference recording its ``seed``), so a failure or a kill loses no finished chunk and a rerun
    continues after it."""
    if out.exists():
        return ""
    obj = load_object(name)
    refs, seeds = extend_in_chunks(out, n, zlib.crc32(f"{name}/{side}".encode()), SEEDS_PER_REFERENCE * n,
                                   lambda k, seed: _chunk(obj, side, min(CHUNK, k), seed, reach_seeds))
    return set_notes(f"{name} ({side})", refs, n, seeds)


def _chunk(obj, side: str, k: int, seed: int, reach_seeds: int = 1) -> list | None:
    """Up to ``k`` references from ``seed``: on the table, and where that call falls short (its
    ShortfallWarning, silenced here: the next config or seed fills in) or the reachability filter
    leaves none, the rest without it; with ``reach_seeds`` = N > 0 only those the scripted
    approach+close holds from more than half of N starts of their own (reset-noise seeds 0 .. N-1;
    issue 12's selection by reachability: hoi_gym.evaluation.scripted_holds; N = 1, the default,
    over-states reachability: results/NOTES.md); None if none."""
    refs = []
    for config in (None, GeneratorConfig(table=False)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShortfallWarning)
            found = generate(obj, side=side, n=k - len(refs), seed=seed, config=config)
        short = len(found) < k - len(refs)
        if reach_seeds:
            found = [r for r in found if scripted_holds(r, seeds=tuple(range(reach_seeds)), asset=obj) > 0.5]
        refs += found
        if refs and not short:
            break
    return refs or None


def _reselect(part: Path, out: Path, seeds: int) -> str:
    """Keep the references of the finished set ``part`` that the scripted approach+close holds from
    more than half of ``seeds`` starts of their own (reset-noise seeds 0 .. seeds-1), into ``out``
    (unless it exists); returns a note with the count kept."""
    refs = load_references(part)
    if out.exists():
        kept = load_references(out)
    else:
        kept = [r for r in refs if scripted_holds(r, seeds=tuple(range(seeds))) > 0.5]
        save_references(out, kept)
    return f"{part.stem}: {len(kept)} of {len(refs)} held from {seeds} starts"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", nargs="+", default=None,
                        help="object names (default: the 21 YCB proxies, whose bundled sets it then rewrites)")
    parser.add_argument("--out", type=Path, default=None,
                        help="write <OUT>_<side>.npz instead of the bundled sets (required with --objects)")
    parser.add_argument("--sides", nargs="+", default=["right", "left"])
    parser.add_argument("--train", type=int, default=20)
    parser.add_argument("--test", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", type=Path, default=Path("out/reference_set_work"))
    parser.add_argument("--reselect", type=int, default=0,
                        help="after synthesis, keep only the references the scripted approach+close holds from more "
                             "than half of this many starts (their files <set>.reselect<N>.npz beside the sets)")
    parser.add_argument("--reachability-seeds", type=int, default=1,
                        help="keep a reference only if the scripted approach+close holds it from more than half "
                             "of this many starts of its own (default 1: its seed-0 start)")
    parser.add_argument("--no-reachability", dest="reachability_seeds", action="store_const", const=0,
                        help="keep references the scripted approach+close does not hold from their start")
    args = parser.parse_args()
    if args.reachability_seeds < 0:
        parser.error(f"--reachability-seeds must be 0 or positive, got {args.reachability_seeds}")
    if args.train < 0 or args.test < 0 or args.train + args.test < 1:
        parser.error(f"--train and --test must be >= 0 and ask for at least one reference, got {args.train}, {args.test}")
    names = list(dict.fromkeys(args.objects or list_objects("ycb")))
    if args.objects and args.out is None:
        parser.error("--objects makes a set of other objects than the bundled one: name its file stem with --out")
    for name in names:  # a typo fails here, not in a worker minutes later
        if name.partition("/")[0] not in COLLECTIONS:  # a mesh file's references name "mesh/<stem>", which no env loads
            parser.error(f"--objects {name!r}: expected a name of {COLLECTIONS} (e.g. procedural/0/3)")
        check_object_name(name)
    if args.out is not None:  # before the hours of synthesis, not after
        check_writable_dir(args.out.parent)
    args.work.mkdir(parents=True, exist_ok=True)
    n = args.train + args.test
    parts = {(name, side): args.work / f"{name.replace('/', '_')}_{side}_n{n}.npz"
             for side in args.sides for name in names}
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(_job, name, side, n, path, args.reachability_seeds) for (name, side), path in parts.items()]
        notes = [f.result() for f in tqdm(as_completed(futures), total=len(futures), desc="objects x hands")]
    for note in filter(None, notes):
        print(note)
    if args.reselect:  # each finished set re-checked, in its own file
        done = {key: path for key, path in parts.items() if path.exists()}
        parts = {key: path.with_suffix(f".reselect{args.reselect}.npz") for key, path in done.items()}
        with ProcessPoolExecutor(args.workers) as pool:
            futures = [pool.submit(_reselect, done[key], parts[key], args.reselect) for key in done]
            for f in tqdm(as_completed(futures), total=len(futures), desc="reselection"):
                print(f.result())
    for side in args.sides:
        refs, splits = [], []
        for name in names:
            if not parts[name, side].exists():  # no references at all (its note says so)
                continue
            chunk = load_references(parts[name, side])
            refs += chunk
            train = train_count(len(chunk), args.train, args.test)
            splits += ["train"] * train + ["test"] * (len(chunk) - train)
        if not refs:
            print(f"no references for the {side} hand: nothing written")
        elif args.out is not None:
            save_set(Path(f"{args.out}_{side}.npz"), refs, splits)
        else:
            with resources.as_file(reference_set_file("ycb", side)) as path:
                save_set(path, refs, splits)


def save_set(path: Path, refs: list, splits: list[str]) -> None:
    """Write one hand's set with its splits, and say so."""
    save_references(path, refs, splits=splits)
    print(f"{path}: {len(refs)} references ({splits.count('train')} train, {splits.count('test')} test)")


if __name__ == "__main__":
    main()
