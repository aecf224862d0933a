"""The grasp reference sets bundled with hoi-gym (``hoi_gym/grasps/data/<collection>_<side>.npz``).

Each file is written by :func:`~hoi_gym.grasps.reference.save_references` with a per-reference
'train' / 'test' split (:func:`train_count`): 'ycb' by ``scripts/generate_reference_set.py``;
'arctic' (articulation references on the 10 ARCTIC stand-ins, grasp references on those a hand can
hold by the base) by ``scripts/generate_articulated_references.py --bundled``;
:func:`extend_in_chunks` is the resumable bookkeeping of both scripts.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from hoi_gym.grasps.reference import SPLITS, GraspReference, load_references, save_references
from hoi_gym.hand import SIDES

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

COLLECTIONS = ("ycb", "arctic")  # arctic: the ARCTIC stand-ins (ArtiGrasp)
# the bundled arctic set: articulation references on every stand-in; grasp references on the objects
# one hand holds by the base (the others are too large for the generator's one-hand grasps: CHANGELOG),
# which are the objects with both kinds, the ArtiGrasp envs' default; not the espresso machine: its base,
# 118 mm wide, is beyond the hand's ~80 mm wrap, and its grasps dropped it in their own hold test
ARCTIC_ARTICULATION_OBJECTS = ("arctic/box", "arctic/capsulemachine", "arctic/espressomachine", "arctic/ketchup",
                               "arctic/laptop", "arctic/microwave", "arctic/mixer", "arctic/notebook", "arctic/phone",
                               "arctic/waffleiron")
ARCTIC_OBJECTS = ("arctic/ketchup", "arctic/mixer", "arctic/phone")
# aim point [m, object frame] of the grasp references on an object whose base's bounding box is wider than
# the hand's span but has a piece the hand wraps (synthesis.generate_articulated's aim): the mixer's back
# column, 48 x 102 x 159 mm (aimed at the base's box centre, above the foot under the head, 1 of 20 calls
# of 25 placements per hand makes a grasp that holds; at the column, 7 of 20); made with the hold test's slip
# limit AIMED_HOLD_SLIP (GeneratorConfig.hold_slip; the default, inf, keeps the least slipping candidate even
# where the object falls: half the mixer's do)
GRASP_AIMS = {"arctic/mixer": (-0.072, 0.0, 0.08)}
AIMED_HOLD_SLIP = 0.05  # [m]; with --bundled every grasp set's: no bundled grasp lets its object fall
ARCTIC_TRAIN, ARCTIC_TEST = 4, 2  # its references asked per object, hand and kind, by split (three sets are short: right capsule
# machine and mixer articulation 3 + 2, left microwave articulation 3 + 1)
# hinge angle [rad] of an object's articulation references where the default (synthesis.ARTICULATE_ANGLE,
# 0.5) leaves no room: the capsule machine's flap, 10.5 mm thin and flush on the block's top, is then
# about 23 mm up at its free edge (48 mm x sin 0.5), too little for a thumb under it: placements fail on the
# thumb stand-off colliding with the base or the thumb not touching; at 1.0 rad (40 mm) they succeed
ARTICULATE_ANGLES = {"arctic/capsulemachine": 1.0}
_SCRIPTS = {"ycb": "scripts/generate_reference_set.py", "arctic": "scripts/generate_articulated_references.py --bundled"}


def _data_dir() -> Traversable:
    return resources.files("hoi_gym.grasps") / "data"


def reference_set_file(collection: str = "ycb", side: str = "right") -> Traversable:
    """Where the bundled set of ``collection`` for hand ``side`` lives (the file may be missing)."""
    if collection not in COLLECTIONS:
        raise ValueError(f"unknown reference collection {collection!r}; valid: {COLLECTIONS}")
    if side not in SIDES:
        raise ValueError(f"unknown side {side!r}; valid: {SIDES}")
    return _data_dir() / f"{collection}_{side}.npz"


def load_reference_set(collection: str = "ycb", side: str = "right",
                       split: str = "train") -> list[GraspReference]:
    """The bundled references of ``collection`` for hand ``side``; split in 'train', 'test', 'all'."""
    if split not in (*SPLITS, "all"):
        raise ValueError(f"unknown split {split!r}; valid: {(*SPLITS, 'all')}")
    source = reference_set_file(collection, side)
    if not source.is_file():
        raise FileNotFoundError(
            f"bundled grasp reference set {collection}_{side}.npz is missing ({source}); regenerate "
            f"it with: python {_SCRIPTS[collection]} (from a source checkout)")
    with resources.as_file(source) as path:
        return load_references(path, split=split)


def train_count(k: int, train: int, test: int) -> int:
    """How many of an (object, hand)'s ``k`` references go to train when ``train`` + ``test`` were
    asked for: ``train`` of a full set; a short set keeps the test share (at least one test
    reference from two on), so that no object is missing from the test split; a set asked for one
    split only (``train`` or ``test`` 0) keeps to it."""
    if k >= train + test or train == 0 or test == 0:
        return min(train, k)
    return k - (max(1, round(k * test / (train + test))) if k >= 2 else 0)


def extend_in_chunks(out: Path, n: int, base_seed: int, seeds: int,
                     chunk: Callable[[int, int], list[GraspReference] | None]) -> tuple[list[GraspReference], int]:
    """Up to ``n`` references for the file ``out``, ``chunk(k, seed)`` at a time (up to ``k``
    references from ``seed``, or None), from the seeds after ``base_seed``, at most ``seeds`` of
    them. Every finished chunk is saved at once (``<out>.partial.npz``, each reference recording
    its ``seed`` in ``quality``), so a failure or a kill loses no finished chunk and a rerun
    continues after it; at the end ``out`` holds them all (unless there are none) and the partial
    file is gone. Returns the references and how many seeds were used."""
    partial = out.with_name(out.stem + ".partial.npz")
    refs = load_references(partial) if partial.exists() else []
    seed = max((int(r.quality["seed"]) for r in refs), default=base_seed)
    while len(refs) < n and seed < base_seed + seeds:
        seed += 1
        found = chunk(n - len(refs), seed)
        if found is None:
            continue
        refs += [r.replace(quality={**r.quality, "seed": float(seed)}) for r in found]
        save_references(partial, refs)
    if refs:
        save_references(out, refs)
        partial.unlink(missing_ok=True)
    return refs, seed - base_seed


def set_notes(label: str, refs: list, n: int, seeds: int) -> str:
    """One line on a finished set of ``refs`` (asked for ``n``, from ``seeds`` seeds): none found,
    how many were synthesized without the table, a short set; '' when there is nothing to say."""
    if not refs:
        return f"{label}: no references from {seeds} seeds, with or without the table"
    table_free = sum(r.quality["table"] == 0 for r in refs)
    notes = [f"{table_free} of {len(refs)} synthesized without the table"] if table_free else []
    if len(refs) < n:
        notes.append(f"only {len(refs)} of {n} references from {seeds} seeds")
    return f"{label}: " + "; ".join(notes) if notes else ""

