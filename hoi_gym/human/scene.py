"""Handover scenes: a human hand handing one object over, as per-step arrays, and their file format.

A :class:`HandoverScene` holds, for each step of ``dt`` seconds, the hand's 51 joints (``qpos``,
world frame: wrist position, wrist XYZ Euler angles, fingers) and the object's world pose; plus the
object, the hand side, the subject (the motion style that made it) and ``stop_time``, when the
human stops moving (the last frame holds from then on). Environments replay it kinematically
(:meth:`HandoverScene.frame` interpolates between steps). Synthesized scenes
(:mod:`hoi_gym.human.motion`), physically synthesized ones (SynH2R) and converted captures all
write this format.

File (``.npz``, :func:`save_scene` / :func:`load_scene`): ``format_version`` (int), ``side``,
``object_name``, ``subject`` (str), ``dt``, ``stop_time`` (float, seconds), ``qpos`` (T, 51),
``object_pos`` (T, 3), ``object_quat`` (T, 4, wxyz), ``meta`` (a JSON object of extras).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoi_gym.checks import QUAT_TOLERANCE, check_array
from hoi_gym.hand import HAND_DOF, SIDES
from hoi_gym.io import read_npz, save_npz_atomic
from hoi_gym.objects import check_object_name

FORMAT_VERSION = 1
WHAT = "handover scene file"


@dataclass(frozen=True, eq=False)
class HandoverScene:
    """One handover (module docstring); checked at construction (ValueError / TypeError naming the
    field: shapes, NaN, non-unit quaternions, an unknown object or side, stop_time outside the
    scene)."""

    side: str
    object_name: str
    subject: str
    dt: float
    qpos: np.ndarray  # (T, 51)
    object_pos: np.ndarray  # (T, 3)
    object_quat: np.ndarray  # (T, 4) wxyz
    stop_time: float
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise ValueError(f"HandoverScene.side must be one of {SIDES}, got {self.side!r}")
        for name in ("object_name", "subject"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise TypeError(f"HandoverScene.{name} must be a non-empty string, got {getattr(self, name)!r}")
        check_object_name(self.object_name)
        if not (isinstance(self.dt, (int, float)) and np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"HandoverScene.dt must be a positive number of seconds, got {self.dt!r}")
        qpos = check_array("HandoverScene.qpos", self.qpos, (None, HAND_DOF))
        steps = len(qpos)
        if steps < 2:
            raise ValueError(f"HandoverScene.qpos: a scene needs at least 2 steps, got {steps}")
        quat = check_array("HandoverScene.object_quat", self.object_quat, (steps, 4))
        norms = np.linalg.norm(quat, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > QUAT_TOLERANCE)
        if len(bad):
            raise ValueError(f"HandoverScene.object_quat: not unit quaternions at steps {bad[:10].tolist()} "
                             f"(norms {np.round(norms[bad[:3]], 4).tolist()})")
        object.__setattr__(self, "qpos", qpos)
        object.__setattr__(self, "object_pos", check_array("HandoverScene.object_pos", self.object_pos, (steps, 3)))
        object.__setattr__(self, "object_quat", quat / norms[:, None])
        object.__setattr__(self, "dt", float(self.dt))
        if not (isinstance(self.stop_time, (int, float)) and 0.0 <= self.stop_time <= self.duration + 1e-9):
            raise ValueError(f"HandoverScene.stop_time must be within the scene, [0, {self.duration:.3f}] s, "
                             f"got {self.stop_time!r}")
        object.__setattr__(self, "stop_time", float(self.stop_time))
        if not isinstance(self.meta, dict):
            raise TypeError(f"HandoverScene.meta must be a dict, got {type(self.meta).__name__}")

    @property
    def steps(self) -> int:
        return len(self.qpos)

    @property
    def duration(self) -> float:
        """Time of the last step [s] (the first is at 0)."""
        return (len(self.qpos) - 1) * self.dt

    def frame(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(qpos (51,), object_pos (3,), object_quat (4,)) at time ``t`` [s]: linear between steps
        (joints, positions; the quaternion normalized after, on the shorter arc), the first frame
        before 0 and the last after the end."""
        qpos, pos, quat = self.frames(np.array([t], dtype=np.float64))
        return qpos[0], pos[0], quat[0]

    def static(self) -> "HandoverScene":
        """This handover with the human held at its last frame from t = 0 (two equal steps, stop_time
        0; SPEC §3 stage 1's "human static at its final frame"); meta gains ``"static": True``."""
        last = slice(-1, None)
        return HandoverScene(self.side, self.object_name, self.subject, self.dt, np.repeat(self.qpos[last], 2, 0),
                             np.repeat(self.object_pos[last], 2, 0), np.repeat(self.object_quat[last], 2, 0), 0.0,
                             {**self.meta, "static": True})

    def frames(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`frame` at each of ``times`` (n,) [s]: qpos (n, 51), object_pos (n, 3), object_quat (n, 4)."""
        u = np.clip(np.asarray(times, dtype=np.float64) / self.dt, 0.0, len(self.qpos) - 1.0)
        i = np.minimum(u.astype(np.int64), len(self.qpos) - 2)
        w = (u - i)[:, None]
        q0, q1 = self.object_quat[i], self.object_quat[i + 1]
        q1 = np.where(np.vecdot(q0, q1)[:, None] >= 0, q1, -q1)
        quat = (1 - w) * q0 + w * q1
        return ((1 - w) * self.qpos[i] + w * self.qpos[i + 1],
                (1 - w) * self.object_pos[i] + w * self.object_pos[i + 1], quat / np.linalg.norm(quat, axis=1, keepdims=True))


def save_scene(path: str | os.PathLike, scene: HandoverScene) -> None:
    """Write ``scene`` to ``path`` (.npz, atomically; the format in the module docstring)."""
    save_npz_atomic(path, {
        "format_version": np.array(FORMAT_VERSION), "side": np.array(scene.side),
        "object_name": np.array(scene.object_name), "subject": np.array(scene.subject),
        "dt": np.array(scene.dt), "stop_time": np.array(scene.stop_time),
        "qpos": scene.qpos.astype(np.float32), "object_pos": scene.object_pos.astype(np.float32),
        "object_quat": scene.object_quat.astype(np.float32), "meta": np.array(json.dumps(scene.meta)),
    })


def load_scene(path: str | os.PathLike) -> HandoverScene:
    """Read a scene written by :func:`save_scene` (or by any tool writing the format).
    FileNotFoundError for a missing file; ValueError naming the file for a corrupt one, a missing
    key, an unsupported version or a field the scene's checks refuse."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{WHAT} not found: {path}")
    data = read_npz(path, WHAT)
    missing = [k for k in ("format_version", "side", "object_name", "subject", "dt", "stop_time", "qpos",
                           "object_pos", "object_quat") if k not in data]
    if missing:
        raise ValueError(f"{path}: missing keys {missing} (not a {WHAT}?)")
    version = data["format_version"]
    if version.shape != () or version.dtype.kind not in "iu" or not 1 <= int(version) <= FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {version!r} is not supported (this hoi-gym reads 1..{FORMAT_VERSION})")
    try:
        meta = json.loads(str(data["meta"])) if "meta" in data else {}
        return HandoverScene(str(data["side"]), str(data["object_name"]), str(data["subject"]), float(data["dt"]),
                             data["qpos"], data["object_pos"], data["object_quat"], float(data["stop_time"]), meta)
    except (TypeError, ValueError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: {err}") from None
