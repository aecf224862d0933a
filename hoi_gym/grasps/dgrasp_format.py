"""Importer for the label files of the D-Grasp reference code (e.g. ``dexycb_train_labels.pkl``).

Such a file is a dict keyed by object id; each value a dict of per-grasp arrays (SPEC §0.3):
``final_qpos`` (N, 51: wrist position, wrist intrinsic XYZ Euler, 45 finger Euler angles),
``final_ee_rel`` (N, 63: the 21 keypoints in the object frame), ``final_obj_pos`` (N, 7: object
position + quaternion wxyz), ``final_contacts`` (N, 16) and optionally ``qpos_reset`` (N, 51).
Other keys (``final_ee``, ``final_pose``, ``obj_w_stacked``, ...) are ignored.

On-disk formats. The reference code writes the file with ``joblib.dump``, which does NOT produce a
plain pickle: every numpy array becomes a ``joblib.numpy_pickle.NumpyArrayWrapper`` in the pickle
stream with the raw array bytes written after it, outside the pickle protocol (and compressed
dumps wrap all of it in zlib/gzip/...). So:

- a plain pickle (``pickle.dump`` of dicts, lists and numpy arrays) is read by a restricted
  unpickler that only admits numpy's array/scalar/dtype reconstruction: no code from the file runs;
- a joblib file needs joblib: if it is importable, ``joblib.load`` reads the file (unrestricted, like
  any pickle: load only files you trust); otherwise ImportError says to ``pip install joblib``.
"""

from __future__ import annotations

import importlib.util
import os
import pickle
from collections.abc import Mapping
from functools import cache
from pathlib import Path

import numpy as np

from hoi_gym.grasps.reference import GraspReference
from hoi_gym.hand import N_CONTACT_LINKS, N_KEYPOINTS
from hoi_gym.hand import HAND_DOF
from hoi_gym.objects.ycb import ycb_table

# (key, columns); final_ee_rel may also come as (N, 21, 3)
_REQUIRED = (("final_qpos", HAND_DOF), ("final_ee_rel", 3 * N_KEYPOINTS), ("final_obj_pos", 7),
             ("final_contacts", N_CONTACT_LINKS))
_START = ("qpos_reset", HAND_DOF)

# what a pickle of dicts/lists of numpy arrays and numbers references (protocols 0-5, numpy 1 and 2)
_ALLOWED_GLOBALS = frozenset({
    ("numpy", "ndarray"), ("numpy", "dtype"),
    ("numpy._core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"), ("_codecs", "encode"), ("collections", "OrderedDict"),
})


class _JoblibContent(Exception):
    """The stream holds joblib's own objects: only joblib can read the file."""


class _Refused(Exception):
    """The stream references a global outside the allowed set."""


class _LabelUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if module.split(".")[0] == "joblib":
            raise _JoblibContent(f"{module}.{name}")
        if module.startswith("numpy.core."):  # pickles written with numpy 1.x
            module = "numpy._core." + module[len("numpy.core."):]
        if (module, name) not in _ALLOWED_GLOBALS:
            raise _Refused(f"{module}.{name}")
        return super().find_class(module, name)


@cache
def dexycb_object_names() -> dict[int, str]:
    """DexYCB object id -> hoi-gym object name ('ycb/<name>'), from the objects' ycb_proxy.tsv."""
    return {entry.id: f"ycb/{entry.name}" for entry in ycb_table()}


def load_dgrasp_labels(path: str | os.PathLike, object_names: Mapping[int, str] | None = None,
                       side: str = "right", object_name: str | None = None) -> list[GraspReference]:
    """Read a D-Grasp label file into one GraspReference per row, object by object in file order.

    object_names: object id -> name (default :func:`dexycb_object_names`).
    object_name: the object of a file holding a single label dict (not keyed by object id).
    Rows map as: wrist_pos/wrist_quat/finger_pose <- final_qpos, object pose <- final_obj_pos,
    keypoints <- final_ee_rel (21, 3), target_contacts <- final_contacts > 0, start_qpos <- qpos_reset.
    FileNotFoundError, ImportError (joblib needed) or ValueError naming the file, object and key.
    """
    path = Path(path)
    data = _read_label_file(path)
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: expected a dict at the top level, got {type(data).__name__}")
    if "final_qpos" in data:
        if object_name is None:
            raise ValueError(f"{path}: holds a single label dict without an object id; "
                             "pass object_name=")
        blocks = [(repr(object_name), object_name, data)]
    else:
        if object_name is not None:
            raise ValueError(f"{path}: is keyed by object id; name the objects with object_names, "
                             "not object_name")
        names = dexycb_object_names() if object_names is None else object_names
        blocks = []
        for key, block in data.items():
            obj_id = _object_id(path, key)
            if obj_id not in names:
                raise ValueError(f"{path}: object id {obj_id} has no name in object_names "
                                 f"(known ids: {sorted(names)})")
            blocks.append((str(obj_id), names[obj_id], block))

    refs = []
    for label, name, block in blocks:
        where = f"{path}: object {label}"
        if not isinstance(block, Mapping):
            raise ValueError(f"{where}: expected a dict of label arrays, got {type(block).__name__}")
        arrays = _block_arrays(where, block)
        for i in range(len(arrays["final_qpos"])):
            obj = arrays["final_obj_pos"][i]
            try:
                refs.append(GraspReference.from_qpos(
                    side, name, arrays["final_qpos"][i], obj[:3], obj[3:],
                    arrays["final_ee_rel"][i].reshape(N_KEYPOINTS, 3), arrays["final_contacts"][i] > 0,
                    start_qpos=arrays["qpos_reset"][i] if "qpos_reset" in arrays else None,
                ))
            except ValueError as err:
                raise ValueError(f"{where} row {i}: {err}") from None
    return refs


def _object_id(path: Path, key) -> int:
    is_int = isinstance(key, (int, np.integer)) and not isinstance(key, bool)
    if not (is_int or (isinstance(key, str) and key.isdigit())):
        raise ValueError(f"{path}: top-level key {key!r} is not an object id (an integer)")
    return int(key)


def _block_arrays(where: str, block: Mapping) -> dict[str, np.ndarray]:
    """The label arrays of one object, as (N, columns) float64, all with the same N."""
    missing = [key for key, _ in _REQUIRED if key not in block]
    if missing:
        raise ValueError(f"{where}: missing keys {missing}")
    specs = _REQUIRED + ((_START,) if _START[0] in block else ())
    out = {}
    for key, columns in specs:
        try:
            arr = np.asarray(block[key], dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: '{key}' is not a numeric array") from None
        if key == "final_ee_rel" and arr.ndim == 3 and arr.shape[1:] == (N_KEYPOINTS, 3):
            arr = arr.reshape(len(arr), columns)
        if arr.ndim != 2 or arr.shape[1] != columns:
            raise ValueError(f"{where}: '{key}' expected shape (N, {columns}), got {arr.shape}")
        n = len(out.get("final_qpos", arr))  # final_qpos comes first
        if len(arr) != n:
            raise ValueError(f"{where}: '{key}' has {len(arr)} rows, 'final_qpos' has {n}")
        out[key] = arr
    return out


def _read_label_file(path: Path):
    if not path.is_file():
        raise FileNotFoundError(f"D-Grasp label file not found: {path}")
    try:
        with open(path, "rb") as f:
            return _LabelUnpickler(f).load()
    except _JoblibContent:
        if importlib.util.find_spec("joblib") is None:
            raise ImportError(f"{path}: was written by joblib.dump (its arrays are stored outside "
                              "the pickle stream); reading it needs joblib: pip install joblib") from None
    except _Refused as err:
        raise ValueError(f"{path}: refusing to unpickle {err}: a label file may hold only dicts, "
                         "lists, numbers, strings and numpy arrays") from None
    except Exception as err:  # foreign bytes fail in many ways; a compressed joblib file is one
        if not _compressed(path):
            raise ValueError(f"{path}: not a readable D-Grasp label file: {err}") from None
        if importlib.util.find_spec("joblib") is None:
            raise ValueError(f"{path}: a compressed file ({err}); if it is a compressed joblib "
                             "file, reading it needs joblib: pip install joblib") from None
    import joblib  # only reached when the restricted reader could not read the file

    try:
        return joblib.load(path)
    except Exception as err:
        raise ValueError(f"{path}: not a readable D-Grasp label file: {err}") from None


# magic numbers of the compressors joblib.dump can use: zlib, gzip, bz2, lzma/xz, lz4
_COMPRESSED_MAGIC = (b"\x78", b"\x1f\x8b", b"BZh", b"\x5d\x00\x00", b"\xfd7zXZ", b"\x04\x22\x4d\x18")


def _compressed(path: Path) -> bool:
    """Whether the file starts like a compressed stream (only then is joblib trusted to read it)."""
    with open(path, "rb") as f:
        head = f.read(6)
    return head.startswith(_COMPRESSED_MAGIC)
