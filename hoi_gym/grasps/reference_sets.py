"""The grasp reference sets bundled with hoi-gym (``hoi_gym/grasps/data/<collection>_<side>.npz``).

Each file is written by :func:`~hoi_gym.grasps.reference.save_references` with a per-reference
'train' / 'test' split, by ``scripts/generate_reference_set.py``.
"""

from __future__ import annotations

from importlib import resources
from typing import TYPE_CHECKING

from hoi_gym.grasps.reference import SPLITS, GraspReference, load_references
from hoi_gym.hand import SIDES

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

COLLECTIONS = ("ycb",)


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
            f"it with: python scripts/generate_reference_set.py (from a source checkout)")
    with resources.as_file(source) as path:
        return load_references(path, split=split)
