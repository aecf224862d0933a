"""On-disk cache for expensive object data (convex decompositions of user meshes).

Location: ``$HOI_GYM_CACHE`` if set, else ``$XDG_CACHE_HOME/hoi_gym``, else ``~/.cache/hoi_gym``.
Entries are ``.npz`` files of arrays, named by a content hash, written atomically.
"""

from __future__ import annotations

import hashlib
import os
import warnings
import zipfile
from pathlib import Path

import numpy as np

from hoi_gym.io import save_npz_atomic


def cache_dir() -> Path:
    """The cache root (not created)."""
    if os.environ.get("HOI_GYM_CACHE"):
        return Path(os.environ["HOI_GYM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "hoi_gym"


def content_key(*items: bytes | str | np.ndarray) -> str:
    """SHA-256 hex digest of the items (arrays by dtype, shape and bytes)."""
    digest = hashlib.sha256()
    for item in items:
        if isinstance(item, np.ndarray):
            item = np.ascontiguousarray(item)
            digest.update(f"{item.dtype}{item.shape}".encode())
            item = item.tobytes()
        digest.update(item.encode() if isinstance(item, str) else item)
    return digest.hexdigest()


def load_arrays(namespace: str, key: str) -> list[np.ndarray] | None:
    """The arrays stored under ``namespace/key``, or None when absent or unreadable."""
    path = cache_dir() / namespace / f"{key}.npz"
    try:
        with np.load(path) as data:
            return [data[f"a{i}"] for i in range(len(data.files))]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def save_arrays(namespace: str, key: str, arrays: list[np.ndarray]) -> None:
    """Store ``arrays`` under ``namespace/key`` (atomic replace; a warning, not an error, when
    the cache directory cannot be written)."""
    folder = cache_dir() / namespace
    try:
        folder.mkdir(parents=True, exist_ok=True)
        save_npz_atomic(folder / f"{key}.npz", {f"a{i}": a for i, a in enumerate(arrays)}, compressed=False)
    except OSError as err:
        warnings.warn(f"hoi_gym cache not written ({err}); set HOI_GYM_CACHE to a writable folder", stacklevel=2)
