"""The grasp reference (label) of SPEC §0.3 and its file format.

A :class:`GraspReference` is the target a grasping policy is asked to reach: finger pose, wrist pose
and object pose at the grasp instant, plus the derived 21 keypoints (object frame) and 16 target
contact flags. Quaternions are (4,) wxyz; positions are metres; angles radians.

References on articulated objects (ArtiGrasp, SPEC §2) also record the ``part`` they are expressed
in ('base' or 'top'), their ``kind`` ('grasp': hold the object by that part; 'articulate': turn the
top about the hinge) and the hinge ``angle`` at the grasp instant; their object pose is that part's
pose and their keypoints are in that part's frame (the top's frame: the object frame at angle 0,
carried with the top). A rigid object's reference has part None, kind 'grasp', angle 0.

File format (``.npz``, written by :func:`save_references`): one stacked array per field (leading
axis = reference), ``side`` / ``object_name`` / ``part`` ('' for None) / ``kind`` / optional
``split`` string arrays, ``angle`` (N,), ``start_qpos`` with NaN rows where a reference has none,
``quality`` as one JSON string (a list of dicts) and an integer ``format_version``: 2 since the
articulated fields; a version 1 file (before them) loads as rigid-object references (part None,
kind 'grasp', angle 0). Files are written atomically and read with ``allow_pickle=False``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoi_gym import frames
from hoi_gym.checks import QUAT_TOLERANCE, check_array
from hoi_gym.io import read_npz, save_npz_atomic
from hoi_gym.hand import HAND_DOF, N_CONTACT_LINKS, N_FINGER_DOF, N_KEYPOINTS, SIDES, pose_from_qpos, qpos_from_pose
from hoi_gym.objects.articulated import PART_NAMES

FORMAT_VERSION = 2  # 2: part, kind, angle (articulated objects); 1 loads as rigid-object references
SPLITS = ("train", "test")
KINDS = ("grasp", "articulate")

# per-reference array fields, in file order, with their per-reference shapes
_ARRAY_SHAPES = {
    "finger_pose": (N_FINGER_DOF,),
    "wrist_pos": (3,),
    "wrist_quat": (4,),
    "object_pos": (3,),
    "object_quat": (4,),
    "keypoints": (N_KEYPOINTS, 3),
    "target_contacts": (N_CONTACT_LINKS,),
}


@dataclass(frozen=True, eq=False)
class GraspReference:
    """One grasp label. Arrays are float64 (contacts bool) copies of the inputs; treat them as
    immutable (they stay writeable because scipy's Rotation.apply rejects read-only arrays).

    side: 'right' or 'left'. object_name: e.g. 'ycb/025_mug'.
    finger_pose (45,): finger joint angles, SPEC order (FF, MF, RF, LF, TH; J2, J1, J0; hinges x, y, z).
    wrist_pos (3,), wrist_quat (4, wxyz): wrist pose in the world.
    object_pos (3,), object_quat (4, wxyz): object pose in the world at the grasp instant.
    keypoints (21, 3): target keypoints in the OBJECT frame (wrist, 15 joints, 5 tips; SPEC order).
    target_contacts (16,) bool: palm, then proximal/middle/distal per finger (index 15 = thumb distal).
    start_qpos (51,) or None: a start joint vector for the episode (D-Grasp's ``qpos_reset``).
    quality: figures the producer reported (e.g. ``n_contact_fingers``, ``penetration_mm``).
    part: None for a rigid object; 'base' or 'top' of an articulated object: the part whose pose
    ``object_pos`` / ``object_quat`` are and in whose frame ``keypoints`` are.
    kind: 'grasp' (hold the object by ``part``), or 'articulate' (turn the top: part 'top' only).
    angle: the hinge angle [rad] at the grasp instant (0 with part None).

    Quaternions must be unit within 1e-3; they are stored normalised with w >= 0.
    Every invalid field raises ValueError naming the field. Compare with :meth:`allclose`
    (``==`` is identity: arrays have no single truth value).
    """

    side: str
    object_name: str
    finger_pose: np.ndarray
    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    keypoints: np.ndarray
    target_contacts: np.ndarray
    start_qpos: np.ndarray | None = None
    quality: dict[str, float] = field(default_factory=dict)
    part: str | None = None
    kind: str = "grasp"
    angle: float = 0.0

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise ValueError(f"side: expected one of {SIDES}, got {self.side!r}")
        if not isinstance(self.object_name, str) or not self.object_name:
            raise ValueError(f"object_name: expected a non-empty string, got {self.object_name!r}")
        _check_part(self.part, self.kind, self.angle)
        object.__setattr__(self, "angle", float(self.angle))
        values = {name: check_array(name, getattr(self, name), shape)
                  for name, shape in _ARRAY_SHAPES.items() if name != "target_contacts"}
        for name in ("wrist_quat", "object_quat"):
            values[name] = _unit_quat(name, values[name])
        values["target_contacts"] = _bool_array("target_contacts", self.target_contacts,
                                                (N_CONTACT_LINKS,))
        if self.start_qpos is not None:
            values["start_qpos"] = check_array("start_qpos", self.start_qpos, (HAND_DOF,))
        for name, value in values.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "quality", _quality(self.quality))

    @property
    def qpos(self) -> np.ndarray:
        """(51,) hand joint vector: wrist position, wrist intrinsic XYZ Euler, finger pose."""
        return qpos_from_pose(self.wrist_pos, self.wrist_quat, self.finger_pose)

    @property
    def keypoints_world(self) -> np.ndarray:
        """(21, 3) target keypoints in the world, given the label's object pose."""
        return frames.to_world(self.keypoints, self.object_pos, self.object_quat)

    @classmethod
    def from_qpos(cls, side: str, object_name: str, qpos: np.ndarray, object_pos: np.ndarray,
                  object_quat: np.ndarray, keypoints: np.ndarray, target_contacts: np.ndarray,
                  quality: Mapping[str, float] | None = None,
                  start_qpos: np.ndarray | None = None, part: str | None = None, kind: str = "grasp",
                  angle: float = 0.0) -> GraspReference:
        """Build from a (51,) hand joint vector (wrist position, intrinsic XYZ Euler, 45 fingers)."""
        wrist_pos, wrist_quat, finger_pose = pose_from_qpos(check_array("qpos", qpos, (HAND_DOF,)))
        return cls(side, object_name, finger_pose, wrist_pos, wrist_quat, object_pos, object_quat,
                   keypoints, target_contacts, start_qpos, {} if quality is None else quality, part, kind, angle)

    def replace(self, **changes) -> GraspReference:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def allclose(self, other: GraspReference, atol: float = 1e-8) -> bool:
        """True if ``other`` is the same label up to ``atol`` on every number."""
        if (self.side, self.object_name, self.part, self.kind) != (other.side, other.object_name, other.part,
                                                                    other.kind):
            return False
        if not np.array_equal(self.target_contacts, other.target_contacts):
            return False
        if (self.start_qpos is None) != (other.start_qpos is None):
            return False
        if self.quality.keys() != other.quality.keys():
            return False
        pairs = [(getattr(self, n), getattr(other, n)) for n in _ARRAY_SHAPES if n != "target_contacts"]
        if self.start_qpos is not None:
            pairs.append((self.start_qpos, other.start_qpos))
        pairs.append((np.array([self.angle, *(self.quality[k] for k in self.quality)]),
                      np.array([other.angle, *(other.quality[k] for k in self.quality)])))
        return all(np.allclose(a, b, rtol=0.0, atol=atol) for a, b in pairs)

    def save(self, path: str | os.PathLike) -> None:
        """Write this reference alone to an ``.npz`` file (atomically)."""
        save_references(path, [self])

    @classmethod
    def load(cls, path: str | os.PathLike) -> GraspReference:
        """Read a file written by :meth:`save`; ValueError if it holds more than one reference."""
        refs = load_references(path)
        if len(refs) != 1:
            raise ValueError(f"{path}: holds {len(refs)} references; use load_references")
        return refs[0]


def save_references(path: str | os.PathLike, refs: Iterable[GraspReference],
                    splits: Sequence[str] | None = None) -> None:
    """Write references to one ``.npz`` file, atomically (an existing file survives any failure).

    splits: optional per-reference 'train' / 'test' labels, read back by ``load_references(split=)``.
    """
    save_npz_atomic(Path(path), _file_arrays("save_references", path, refs, splits))


def append_references(path: str | os.PathLike, refs: Iterable[GraspReference],
                      splits: Sequence[str] | None = None) -> None:
    """Add references after those of the file ``path`` (written by :func:`save_references`, at
    this ``format_version``), atomically; the file's own arrays are kept bit for bit (loading and
    saving them again would renormalize their quaternions). ``splits`` as for
    :func:`save_references`: required if the file records splits, refused if it does not (ValueError);
    a file :func:`load_references` would not read raises its error."""
    new = _file_arrays("append_references", path, refs, splits)
    load_references(path)  # the file itself checked first: its keys, shapes, version and quality (errors name it)
    old = read_npz(Path(path), "grasp reference file")
    if ("split" in old) != ("split" in new):
        raise ValueError(f"append_references: {path} {'records' if 'split' in old else 'has no'} splits; "
                         f"give {'splits' if 'split' in old else 'none'} for the new references")
    if set(old) != set(new):
        raise ValueError(f"append_references: {path} has keys {sorted(old)}, expected {sorted(new)}")
    merged = {key: (old[key] if key == "format_version" else
                    np.array(json.dumps(json.loads(str(old[key])) + json.loads(str(new[key])))) if key == "quality" else
                    np.concatenate([old[key], new[key]]))
              for key in new}
    save_npz_atomic(Path(path), merged)


def _file_arrays(caller: str, path, refs: Iterable[GraspReference], splits: Sequence[str] | None) -> dict:
    """The arrays of a reference file (module docstring) holding ``refs`` (with ``splits``), checked
    (TypeError / ValueError naming ``caller`` and ``path``)."""
    refs = list(refs)
    if not refs:
        raise ValueError(f"{caller}: no references to save to {path}")
    for i, ref in enumerate(refs):
        if not isinstance(ref, GraspReference):
            raise TypeError(f"{caller}: item {i} is a {type(ref).__name__}, not a GraspReference")
    arrays = {
        "format_version": np.array(FORMAT_VERSION),
        "side": np.array([r.side for r in refs]),
        "object_name": np.array([r.object_name for r in refs]),
        "part": np.array([r.part or "" for r in refs]),
        "kind": np.array([r.kind for r in refs]),
        "angle": np.array([r.angle for r in refs]),
        **{name: np.stack([getattr(r, name) for r in refs]) for name in _ARRAY_SHAPES},
        "start_qpos": np.stack([np.full(HAND_DOF, np.nan) if r.start_qpos is None else r.start_qpos
                                for r in refs]),
        "quality": np.array(json.dumps([r.quality for r in refs])),
    }
    if splits is not None:
        splits = list(splits)
        if len(splits) != len(refs):
            raise ValueError(f"{caller}: {len(splits)} splits for {len(refs)} references")
        bad = sorted({s for s in splits if s not in SPLITS})
        if bad:
            raise ValueError(f"{caller}: unknown split {bad}; valid: {SPLITS}")
        arrays["split"] = np.array(splits)
    return arrays


def load_references(path: str | os.PathLike, split: str | None = None) -> list[GraspReference]:
    """Read the references of a file written by :func:`save_references`.

    split: None or 'all' for every reference, 'train' / 'test' for those saved with that split.
    FileNotFoundError for a missing file; ValueError naming the file (and key) for a corrupt one,
    an unsupported ``format_version`` or a split the file does not record.
    """
    if split not in (None, "all", *SPLITS):
        raise ValueError(f"split: expected one of {('all', *SPLITS)} or None, got {split!r}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"grasp reference file not found: {path}")
    data = read_npz(path, "grasp reference file")

    def get(key: str) -> np.ndarray:
        if key not in data:
            raise ValueError(f"{path}: missing key '{key}' (not a grasp reference file?)")
        return data[key]

    version = get("format_version")
    if version.shape != () or version.dtype.kind not in "iu":
        raise ValueError(f"{path}: key 'format_version' is not an integer")
    if not 1 <= int(version) <= FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {int(version)} is not supported by this hoi-gym "
                         f"(reads versions 1..{FORMAT_VERSION}; a newer file needs a newer hoi-gym)")
    n = len(get("side"))
    articulated = ("part", "kind", "angle") if int(version) >= 2 else ()  # version 1: rigid-object references
    split_key = ("split",) if "split" in data else ()
    per_ref = ("side", "object_name", *articulated, *_ARRAY_SHAPES, "start_qpos", *split_key)
    for key in per_ref:
        if get(key).ndim == 0 or len(get(key)) != n:
            raise ValueError(f"{path}: key '{key}' has shape {get(key).shape}, expected {n} rows")
    try:
        quality = json.loads(str(get("quality")))
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: key 'quality' is not valid JSON: {err}") from None
    if not isinstance(quality, list) or len(quality) != n:
        raise ValueError(f"{path}: key 'quality' must be a JSON list of {n} dicts")
    if split in SPLITS and "split" not in data:
        raise ValueError(f"{path}: has no 'split' key, so it cannot select split {split!r}")
    rows = range(n) if split in (None, "all") else np.flatnonzero(data["split"] == split)

    refs = []
    for i in rows:
        start = data["start_qpos"][i]
        try:
            refs.append(GraspReference(
                str(data["side"][i]), str(data["object_name"][i]),
                *(data[name][i] for name in _ARRAY_SHAPES),
                start_qpos=None if np.isnan(start).all() else start,
                quality=quality[i],
                **({"part": str(data["part"][i]) or None, "kind": str(data["kind"][i]),
                    "angle": data["angle"][i]} if articulated else {}),
            ))
        except (TypeError, ValueError) as err:  # a field of the wrong kind or value: a corrupt file
            raise ValueError(f"{path}: reference {i}: {err}") from None
    return refs


def _check_part(part, kind, angle) -> None:
    """ValueError naming the field unless (part, kind, angle) is a rigid object's (None, 'grasp', 0)
    or an articulated object's (a part of PART_NAMES, a kind of KINDS, 'articulate' on the top only, a
    finite angle)."""
    if part is not None and part not in PART_NAMES:
        raise ValueError(f"part: expected None (a rigid object) or one of {PART_NAMES}, got {part!r}")
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if kind == "articulate" and part != "top":
        raise ValueError(f"kind: 'articulate' references are on the top, got part {part!r}")
    if isinstance(angle, (bool, np.bool_)) or not isinstance(angle, (int, float, np.integer, np.floating)):
        raise ValueError(f"angle: expected a number [rad], got {type(angle).__name__} {angle!r}")
    if not math.isfinite(angle):
        raise ValueError(f"angle: expected a finite number [rad], got {angle!r}")
    if part is None and angle != 0:
        raise ValueError(f"angle: a rigid object's reference (part None) has angle 0, got {angle!r}")


def _unit_quat(name: str, quat: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise ValueError(f"{name}: expected a unit quaternion (wxyz), got norm {norm:.6g}")
    quat = quat / norm
    return -quat if quat[0] < 0 else quat


def _bool_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if arr.dtype != bool:
        if arr.dtype.kind not in "iuf" or not np.all((arr == 0) | (arr == 1)):
            raise ValueError(f"{name}: expected booleans or 0/1 values, got {arr.dtype} {arr.tolist()}")
    return arr.astype(bool)  # always a copy


def _quality(value) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise ValueError(f"quality: expected a dict of str -> number, got {type(value).__name__}")
    out = {}
    for key, number in value.items():
        if not isinstance(key, str):
            raise ValueError(f"quality: keys must be strings, got {key!r}")
        try:
            out[key] = float(number)
        except (TypeError, ValueError):
            raise ValueError(f"quality: value of {key!r} must be a number, got {number!r}") from None
        if not math.isfinite(out[key]):
            raise ValueError(f"quality: value of {key!r} must be finite, got {number!r}")
    return out
