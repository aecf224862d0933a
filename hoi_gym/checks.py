"""Argument checks shared by hoi-gym (the environments call them at the top of ``__init__`` /
``reset``; the grasp reference type validates its arrays with them).

Pure functions: each takes the argument's name (as the user wrote it) and value, raises TypeError
(wrong kind of value) or ValueError (right kind, outside its domain) with a message that names the
argument and says what is expected, and returns the value converted (float, int, array, dict).
"""

from __future__ import annotations

import difflib
import numbers
import os
from collections.abc import Collection, Mapping, Sequence

import numpy as np


def _real(name: str, value) -> float:
    """``value`` as a float; TypeError for a bool, a string or anything not a real number."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    return float(value)


def check_finite(name: str, value) -> float:
    """A finite real number."""
    x = _real(name, value)
    if not np.isfinite(x):
        raise ValueError(f"{name} must be a finite number, got {x}")
    return x


def check_positive(name: str, value) -> float:
    """A finite number > 0."""
    x = check_finite(name, value)
    if not x > 0:
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


def check_non_negative(name: str, value) -> float:
    """A finite number >= 0."""
    x = check_finite(name, value)
    if x < 0:
        raise ValueError(f"{name} must be >= 0, got {x}")
    return x


def check_in_range(name: str, value, low: float, high: float) -> float:
    """A finite number in [low, high]."""
    x = check_finite(name, value)
    if not low <= x <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {x}")
    return x


def check_int(name: str, value, minimum: int | None = None) -> int:
    """An integer (Python or numpy, not a bool, not a float such as 2.0), at least ``minimum``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return int(value)


def check_bool(name: str, value) -> bool:
    """True or False (also numpy's); not a string such as "false", which Python takes as true."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def check_choice(name: str, value, allowed: Collection) -> object:
    """One of ``allowed``; the message lists them and suggests a close match."""
    try:
        if value in allowed:
            return value
    except TypeError:  # unhashable value, dict of choices
        pass
    raise ValueError(f"{name} must be one of {tuple(allowed)}, got {value!r}{_did_you_mean(value, allowed)}")


def check_index(name: str, value, length: int, alternative: str | None = None) -> int:
    """An index into a sequence of ``length`` items, in [0, length); ``alternative``: what else the
    argument may be, for the message (e.g. "a GraspReference")."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        what = f"{alternative} or an integer index" if alternative else "an integer index"
        raise TypeError(f"{name} must be {what} (a bool is not an index), got {type(value).__name__} {value!r:.80}")
    if not 0 <= value < length:
        raise ValueError(f"{name}: index {value} out of range [0, {length})")
    return int(value)


def check_instances(name: str, values, cls: type) -> list:
    """A non-empty sequence (list, tuple, ...) of ``cls`` instances, as a list."""
    if isinstance(values, (str, bytes, cls)) or not isinstance(values, Sequence):
        raise TypeError(f"{name} must be a list of {cls.__name__}, got {type(values).__name__}"
                        + (f"; wrap a single one in a list: [{cls.__name__}]" if isinstance(values, cls) else ""))
    for i, value in enumerate(values):
        if not isinstance(value, cls):
            raise TypeError(f"{name}[{i}] must be a {cls.__name__}, got {type(value).__name__} {value!r:.80}")
    if not values:
        raise ValueError(f"{name} is empty: give at least one {cls.__name__}")
    return list(values)


def check_options(name: str, options, allowed: Collection[str]) -> dict:
    """``options`` (a dict or None) as a new dict; ValueError for a key not in ``allowed``."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"{name} must be a dict (or None), got {type(options).__name__}")
    unknown = [key for key in options if key not in allowed]
    if unknown:
        hint = _did_you_mean(unknown[0], allowed) if isinstance(unknown[0], str) else ""
        raise ValueError(f"{name}: unknown keys {unknown}; allowed: {sorted(allowed)}{hint}")
    return dict(options)


def check_keywords(owner: str, kwargs: Mapping[str, object], allowed: Collection[str]) -> None:
    """TypeError for a key of ``kwargs`` that ``owner`` (a class) does not take, worded as Python's
    own (libraries such as TorchRL's GymEnv recognize it: "got an unexpected keyword argument
    'frameskip'"), with a close match and the keys ``allowed``."""
    unknown = [key for key in kwargs if key not in allowed]
    if unknown:
        raise TypeError(f"{owner}.__init__() got an unexpected keyword argument {unknown[0]!r}"
                        f"{_did_you_mean(unknown[0], allowed)}; it takes: {', '.join(allowed)}")


def as_array(name: str, value, shape: tuple[int, ...], dtype=np.float64,
           copy: bool | None = None) -> np.ndarray:
    """``value`` as a ``dtype`` array (a copy if ``copy``, else only where a conversion needs one);
    ValueError naming ``name`` if its shape is not ``shape``."""
    arr = np.array(value, dtype=dtype, copy=copy)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    return arr


def check_array(name: str, value, shape: tuple[int | None, ...]) -> np.ndarray:
    """A finite float64 array of ``shape`` (a new array); a None in ``shape`` takes any length."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of numbers of shape {shape}, got {type(value).__name__}") from None
    if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf at {np.flatnonzero(~np.isfinite(arr)).tolist()[:10]}")
    return arr


QUAT_TOLERANCE = 1e-3  # |‖q‖ − 1| up to this is rounding and gets normalized (GraspReference too)


def check_unit_quat(name: str, value) -> np.ndarray:
    """A (4,) wxyz rotation quaternion: finite with norm within QUAT_TOLERANCE of 1, returned
    normalized. A zero, non-finite or clearly non-unit one is rejected (not normalized)."""
    q = check_array(name, value, (4,))
    norm = float(np.linalg.norm(q))
    if norm == 0.0:
        raise ValueError(f"{name}: the zero quaternion is no rotation; the identity is (1, 0, 0, 0)")
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise ValueError(f"{name}: expected a unit quaternion (w, x, y, z), got norm {norm:.6g}; "
                         "normalize it (q / np.linalg.norm(q)) if it is meant as a rotation")
    return q / norm


def check_object(name: str, value, asset_type: type):
    """An object name (str or path) or an ``asset_type`` (ObjectAsset) with a sensible mass and
    friction; a path is returned as str."""
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, str):
        return value
    if not isinstance(value, asset_type):
        raise TypeError(f"{name} must be an object name (e.g. 'ycb/025_mug') or an {asset_type.__name__}, "
                        f"got {type(value).__name__} {value!r:.80}")
    check_positive(f"{name}.mass", value.mass)
    check_non_negative(f"{name}.friction", value.friction)
    return value


def _did_you_mean(value, allowed: Collection) -> str:
    if not isinstance(value, str):
        return ""
    close = difflib.get_close_matches(value, [a for a in allowed if isinstance(a, str)], n=1, cutoff=0.5)
    if not close:
        close = [a for a in allowed if isinstance(a, str) and a.lower() == value.lower()]
    return f" (did you mean {close[0]!r}?)" if close else ""
