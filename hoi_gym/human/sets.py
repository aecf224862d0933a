"""Handover scene sets: plans stored compactly, expanded into scenes on load, and HandoverSim's four
kinds of split over them.

A set file (``.npz``, :func:`save_plans` / :func:`load_plans`) holds :class:`HandoverPlan` rows
(where the object starts, the grasp, the handover pose, the timing: about 200 numbers a scene),
not per-step arrays: :func:`hoi_gym.human.expand` makes each scene again, the same bit for bit,
so a set of hundreds of scenes is a few hundred kB. Per-step scene files
(:func:`hoi_gym.human.save_scene`) are for scenes that cannot be re-expanded (physical synthesis,
converted captures).

Splits (SPEC §3; HandoverSim's s0–s3 over DexYCB's scenes, here over synthetic ones): ``s0`` every
scene seen (train / val / test 80 / 4 / 16%), ``s1`` unseen subjects (70 / 10 / 20% of the
subjects), ``s2`` unseen handedness (train on right-hand scenes; val / test the left-hand ones,
1 : 2), ``s3`` unseen objects (700 / 100 / 100 of 900: 7 / 1 / 1 of the objects).
"""

from __future__ import annotations

import json
import os
from importlib import resources
from pathlib import Path

import numpy as np

from hoi_gym.human.motion import HandoverPlan, expand
from hoi_gym.human.scene import HandoverScene
from hoi_gym.io import read_npz, save_npz_atomic

PLANS_VERSION = 1
WHAT = "handover plan file"
SPLIT_KINDS = ("s0", "s1", "s2", "s3")
SUBSETS = ("train", "val", "test")
_FRACTIONS = {"s0": (0.80, 0.04), "s1": (0.70, 0.10), "s3": (7 / 9, 1 / 9)}  # train, val; test the rest
_STRINGS = ("side", "object_name", "subject")


def save_plans(path: str | os.PathLike, plans: list[HandoverPlan]) -> None:
    """Write ``plans`` to ``path`` (.npz, atomically)."""
    if not plans:
        raise ValueError("save_plans: no plans to save")
    arrays = {name: np.stack([getattr(p, name) for p in plans]) for name in HandoverPlan.ARRAYS}
    arrays |= {name: np.array([getattr(p, name) for p in plans]) for name in (*_STRINGS, *HandoverPlan.DURATIONS)}
    arrays["meta"] = np.array(json.dumps([p.meta for p in plans]))
    arrays["format_version"] = np.array(PLANS_VERSION)
    save_npz_atomic(path, arrays)


def load_plans(path: str | os.PathLike) -> list[HandoverPlan]:
    """The plans of a file written by :func:`save_plans`; FileNotFoundError for a missing file,
    ValueError naming the file for a corrupt one or a missing key."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{WHAT} not found: {path}")
    data = read_npz(path, WHAT)
    keys = ("format_version", "meta", *_STRINGS, *HandoverPlan.ARRAYS, *HandoverPlan.DURATIONS)
    missing = [k for k in keys if k not in data]
    if missing:
        raise ValueError(f"{path}: missing keys {missing} (not a {WHAT}?)")
    if int(data["format_version"]) != PLANS_VERSION:
        raise ValueError(f"{path}: format_version {int(data['format_version'])} is not supported (reads {PLANS_VERSION})")
    n = len(data["side"])
    bad = [k for k in keys[2:] if len(data[k]) != n]
    meta = json.loads(str(data["meta"]))
    if bad or len(meta) != n:
        raise ValueError(f"{path}: keys {bad or ['meta']} do not have one row per plan ({n})")
    return [HandoverPlan(**{k: str(data[k][i]) for k in _STRINGS},
                         **{k: data[k][i].astype(np.float64) for k in HandoverPlan.ARRAYS},
                         **{k: float(data[k][i]) for k in HandoverPlan.DURATIONS}, meta=meta[i])
            for i in range(n)]


def split(scenes: list[HandoverScene] | list[HandoverPlan], kind: str, seed: int = 0) -> dict[str, list[int]]:
    """Indices of ``scenes`` (or plans) in each subset (train / val / test) of split ``kind``
    (module docstring), drawn from ``seed``: scenes in s0; subjects, hands or objects in s1–s3."""
    if kind not in SPLIT_KINDS:
        raise ValueError(f"split kind must be one of {SPLIT_KINDS}, got {kind!r}")
    rng = np.random.default_rng(seed)
    if kind == "s2":
        left = [i for i, s in enumerate(scenes) if s.side == "left"]
        left = [left[i] for i in rng.permutation(len(left))]
        cut = len(left) // 3
        return {"train": [i for i, s in enumerate(scenes) if s.side == "right"], "val": sorted(left[:cut]),
                "test": sorted(left[cut:])}
    key = {"s0": lambda i, s: i, "s1": lambda i, s: s.subject, "s3": lambda i, s: s.object_name}[kind]
    groups = sorted({key(i, s) for i, s in enumerate(scenes)}, key=str)
    groups = [groups[i] for i in rng.permutation(len(groups))]
    train, val = _FRACTIONS[kind]
    a = int(round(train * len(groups)))
    b = a + max(int(round(val * len(groups))), 1 if len(groups) > 2 else 0)
    subset = {g: "train" if k < a else "val" if k < b else "test" for k, g in enumerate(groups)}
    out: dict[str, list[int]] = {name: [] for name in SUBSETS}
    for i, s in enumerate(scenes):
        out[subset[key(i, s)]].append(i)
    return out


def handover_set_file(collection: str = "ycb"):
    """The bundled plan file of ``collection`` (an importlib resource)."""
    return resources.files("hoi_gym.human") / "data" / f"{collection}_handovers.npz"


def load_handover_set(collection: str = "ycb", kind: str = "s0", subset: str = "train",
                      seed: int = 0) -> list[HandoverScene]:
    """The bundled scenes of ``collection`` in ``subset`` (train / val / test / all) of split
    ``kind``, expanded from their plans."""
    if subset not in (*SUBSETS, "all"):
        raise ValueError(f"subset must be one of {(*SUBSETS, 'all')}, got {subset!r}")
    with resources.as_file(handover_set_file(collection)) as path:
        if not path.is_file():
            raise ValueError(f"no bundled handover set {collection!r} (scripts/generate_handover_set.py makes one)")
        plans = load_plans(path)
    rows = range(len(plans)) if subset == "all" else split(plans, kind, seed)[subset]
    return [expand(plans[i]) for i in rows]
