"""Safe file writing and reading shared by the packages."""

from __future__ import annotations

import os
import secrets
import zipfile
import zlib
from importlib import resources
from pathlib import Path

import numpy as np


def save_npz_atomic(path: str | os.PathLike, arrays: dict[str, np.ndarray], compressed: bool = True) -> None:
    """Write ``arrays`` to ``path`` (.npz) atomically: a temp file beside it (umask-respecting mode),
    flushed to disk, then renamed over ``path``. An existing file survives any failure."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as f:
            (np.savez_compressed if compressed else np.savez)(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_writable_dir(path: str | os.PathLike) -> None:
    """Create the folder ``path`` if needed and prove a file can be written in it; OSError (with
    the folder and the reason in its message) if not."""
    import tempfile

    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise OSError(exc.errno, f"{path} is not a writable folder ({exc.strerror or exc})") from None


def read_npz(path: Path, what: str) -> dict[str, np.ndarray]:
    """Every array of the .npz file ``path`` (no pickles); ValueError naming the file as a ``what``
    (e.g. "grasp reference file") when it is not a readable .npz archive."""
    with open(path, "rb") as f:  # our handle: np.load leaks its own when the archive is corrupt
        if f.read(4) != b"PK\x03\x04":  # np.load would otherwise try .npy or pickle
            raise ValueError(f"{path}: not a {what} (expected an .npz archive)")
        f.seek(0)
        try:
            with np.load(f, allow_pickle=False) as npz:
                return {key: npz[key] for key in npz.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as err:
            raise ValueError(f"{path}: not a readable {what} (.npz): {err}") from None


def tsv_rows(package: str, path: str) -> list[list[str]]:
    """The tab-separated fields of each line of the package data file ``path`` (relative to
    ``package``), blank lines and ``#`` comments left out."""
    text = resources.files(package).joinpath(path).read_text()
    return [line.split("\t") for line in text.splitlines() if line.strip() and not line.startswith("#")]
