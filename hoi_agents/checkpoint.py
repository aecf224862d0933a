"""A run's files: atomic checkpoints (write to a temporary file in the same folder, fsync, then
rename, so a run killed mid-save keeps its previous checkpoint intact) and the progress CSV."""

from __future__ import annotations

import csv
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

OLDER_RUNS_TASK = "dgrasp"  # the task of checkpoints saved before they recorded theirs (the only one then)


def save_atomic(obj: Any, path: str | Path) -> Path:
    """``torch.save(obj)`` to ``path`` atomically (the old file stays valid until the rename)."""
    return _write_atomic(path, lambda f: torch.save(obj, f))


def save_arrays_atomic(arrays: dict, path: str | Path) -> Path:
    """``np.savez(arrays)`` to ``path`` atomically, as ``save_atomic``."""
    return _write_atomic(path, lambda f: np.savez(f, **arrays))


def write_text_atomic(text: str, path: str | Path) -> Path:
    """``text`` (UTF-8) to ``path`` atomically, as ``save_atomic``."""
    return _write_atomic(path, lambda f: f.write(text.encode()))


def _write_atomic(path: str | Path, write) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; a checkpoint is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load(path: str | Path) -> dict:
    """A checkpoint written by ``save_atomic``; a clear error when missing or not a checkpoint.
    ``state["task"]``: the registry task its run trained (``OLDER_RUNS_TASK`` for a checkpoint saved
    before checkpoints recorded it)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated / foreign file
        first = next((line.strip() for line in str(exc).splitlines() if line.strip()), type(exc).__name__)
        raise ValueError(f"{path} is not a readable hoi-agents checkpoint ({first})") from exc
    if not isinstance(state, dict) or "config" not in state:
        raise ValueError(f"{path} is not a hoi-agents checkpoint (no 'config' entry)")
    return {"task": OLDER_RUNS_TASK, **state}


def append_progress(path: Path, row: dict) -> None:
    """Append ``row`` to the CSV ``path`` (its header first when the file is new)."""
    new = not path.exists()
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(row))
        if new:
            w.writeheader()
        w.writerow(row)


def truncate_progress(path: Path, iteration: int) -> None:
    """Drop rows after ``iteration`` (a resumed run rewrites what followed its checkpoint)."""
    if not path.exists():
        return
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    keep = [r for r in rows if int(r["iteration"]) <= iteration]
    if len(keep) == len(rows):
        return
    with path.open("w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(keep)
