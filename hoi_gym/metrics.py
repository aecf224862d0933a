"""D-Grasp evaluation metrics (SPEC §1 "Metrics") as pure functions over recorded arrays.

Stability (success, SimDist) is measured from the step the table is removed: record the object
position in the WRIST frame (``frames.to_local(object_pos, wrist_pos, wrist_quat)``) every control
step from then on, and optionally the object's world height. A *failure* (the object slipped out
of the grasp or fell) is the first step at which the object has moved more than ``slip`` from its
wrist-frame position at table removal, or dropped more than ``drop`` below its height then.
Interpenetration is computed on meshes (trimesh) in the world frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import trimesh

from hoi_gym import frames

WINDOW_S = 5.0  # stability window after the table is removed [s]
SLIP_M = 0.05  # displacement relative to the wrist that counts as losing the grasp [m]
DROP_M = 0.10  # height drop that counts as a fall [m]
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)


def _positions(object_rel_wrist: np.ndarray) -> np.ndarray:
    p = np.asarray(object_rel_wrist, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise ValueError(f"object_rel_wrist: expected shape (T, 3) with T >= 2, got {p.shape}")
    return p


def failure_step(object_rel_wrist: np.ndarray, object_height: np.ndarray | None = None,
                 slip: float = SLIP_M, drop: float = DROP_M) -> int | None:
    """First step t with ‖p_t − p_0‖ > ``slip`` or h_0 − h_t > ``drop``, None if there is none.

    object_rel_wrist (T, 3): object position in the wrist frame [m]. object_height (T,) or None:
    object world z [m].
    """
    p = _positions(object_rel_wrist)
    failed = np.linalg.norm(p - p[0], axis=1) > slip
    if object_height is not None:
        h = np.asarray(object_height, dtype=np.float64)
        if h.shape != (len(p),):
            raise ValueError(f"object_height: expected shape ({len(p)},), got {h.shape}")
        failed |= h[0] - h > drop
    hits = np.flatnonzero(failed)
    return int(hits[0]) if len(hits) else None


def window_steps(dt: float, window: float = WINDOW_S) -> int:
    """Control steps of ``dt`` seconds that cover at least ``window`` seconds."""
    if dt <= 0 or window <= 0:
        raise ValueError(f"dt and window must be > 0, got dt={dt}, window={window}")
    return int(np.ceil(window / dt - 1e-9))


def _window_steps(n_positions: int, dt: float, window: float) -> int:
    steps = window_steps(dt, window)
    if n_positions - 1 < steps:
        raise ValueError(f"object_rel_wrist: {n_positions - 1} steps of {dt} s recorded, the "
                         f"{window} s window needs {steps}")
    return steps


def success(object_rel_wrist: np.ndarray, dt: float, object_height: np.ndarray | None = None,
            window: float = WINDOW_S, slip: float = SLIP_M, drop: float = DROP_M) -> bool:
    """True if no failure (see :func:`failure_step`) occurs within ``window`` seconds.

    object_rel_wrist (T, 3), object_height (T,) or None: one row per control step of ``dt`` seconds
    from table removal; T − 1 must cover the window (ValueError otherwise).
    """
    steps = _window_steps(len(_positions(object_rel_wrist)), dt, window)
    fail = failure_step(object_rel_wrist, object_height, slip, drop)
    return fail is None or fail > steps


def sim_dist(object_rel_wrist: np.ndarray, dt: float, object_height: np.ndarray | None = None,
             window: float = WINDOW_S, slip: float = SLIP_M, drop: float = DROP_M) -> float:
    """SimDist [mm/s]: mean per-step displacement of the object relative to the wrist, divided by
    ``dt``, over the window or, after a failure at step f, over the steps before it (at least one).

    Arguments as :func:`success`.
    """
    p = _positions(object_rel_wrist)
    steps = _window_steps(len(p), dt, window)
    fail = failure_step(p, object_height, slip, drop)
    if fail is not None:
        # as the reference code: leave out the step in which the object fell (keep at least one)
        steps = min(steps, max(fail - 1, 1))
    moves = np.linalg.norm(np.diff(p[:steps + 1], axis=0), axis=1)
    return float(moves.mean() / dt * 1000.0)


def contact_ratio(achieved: np.ndarray, target: np.ndarray) -> float:
    """Achieved target contacts / target contacts, averaged over the sequence; NaN without targets.

    achieved (T, 16) bool: per-step link contacts with the object. target (16,) bool.
    """
    a = np.asarray(achieved, dtype=bool)
    g = np.asarray(target, dtype=bool)
    if g.ndim != 1 or a.ndim != 2 or a.shape[1] != len(g) or len(a) == 0:
        raise ValueError(f"achieved (T, n) and target (n,): got {a.shape} and {g.shape}")
    n_target = np.count_nonzero(g)
    if n_target == 0:
        return float("nan")
    return float(np.mean(np.count_nonzero(a & g, axis=1) / n_target))


def mpe(final_pos: np.ndarray, goal_pos: np.ndarray) -> float:
    """Mean position error [m] of one episode: distance of the final object position to the goal."""
    final, goal = np.asarray(final_pos, dtype=np.float64), np.asarray(goal_pos, dtype=np.float64)
    if final.shape != (3,) or goal.shape != (3,):
        raise ValueError(f"final_pos, goal_pos: expected shape (3,), got {final.shape} and {goal.shape}")
    return float(np.linalg.norm(final - goal))


def geodesic(final_quat: np.ndarray, goal_quat: np.ndarray) -> float:
    """Rotation angle [rad] between the final object orientation and the goal (wxyz), in [0, pi]."""
    return frames.geodesic_angle(final_quat, goal_quat)


def hand_collision_meshes(geom_type: np.ndarray, geom_size: np.ndarray, geom_xpos: np.ndarray,
                          geom_xmat: np.ndarray) -> list[trimesh.Trimesh]:
    """World-frame meshes of MuJoCo box and capsule geoms, from their arrays (one row per geom).

    geom_type (n,): mujoco.mjtGeom ints (box 6, capsule 3). geom_size (n, 3): MuJoCo sizes (box:
    half extents; capsule: radius, half length). geom_xpos (n, 3), geom_xmat (n, 9) or (n, 3, 3):
    world pose (``data.geom_xpos``, ``data.geom_xmat``).
    """
    kinds = np.asarray(geom_type, dtype=np.int64).ravel()
    n = len(kinds)
    size = np.asarray(geom_size, dtype=np.float64)
    pos = np.asarray(geom_xpos, dtype=np.float64)
    mat = np.asarray(geom_xmat, dtype=np.float64)
    if size.shape != (n, 3) or pos.shape != (n, 3) or mat.reshape(-1, 9).shape != (n, 9):
        raise ValueError(f"geom arrays for {n} geoms: sizes {size.shape}, positions {pos.shape}, "
                         f"matrices {mat.shape}; expected ({n}, 3), ({n}, 3), ({n}, 9)")
    bad = sorted(set(kinds.tolist()) - {_BOX, _CAPSULE})
    if bad:
        raise ValueError(f"geom_type: only box ({_BOX}) and capsule ({_CAPSULE}) are supported, got {bad}")
    meshes = []
    for kind, s, p, m in zip(kinds, size, pos, mat.reshape(n, 3, 3)):
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = m, p
        if kind == _BOX:
            meshes.append(trimesh.creation.box(extents=2 * s, transform=transform))
        else:
            meshes.append(trimesh.creation.capsule(height=2 * s[1], radius=s[0], transform=transform))
    return meshes


def _lattice(lower: np.ndarray, upper: np.ndarray, pitch: float) -> np.ndarray:
    """(N, 3) integer indices i of the global lattice points (i + 0.5) pitch inside [lower, upper]."""
    first = np.ceil(lower / pitch - 0.5).astype(np.int64)
    last = np.floor(upper / pitch - 0.5).astype(np.int64)
    if np.any(last < first):
        return np.zeros((0, 3), dtype=np.int64)
    axes = [np.arange(a, b + 1) for a, b in zip(first, last)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def interpenetration_volume(hand_meshes: Sequence[trimesh.Trimesh], object_mesh: trimesh.Trimesh,
                            pitch: float = 0.001) -> float:
    """Hand volume inside the object [cm³]; meshes in the world frame.

    Counts the points of a ``pitch``-spaced lattice [m] that lie inside any hand mesh (their union:
    overlapping parts count once) and inside the watertight ``object_mesh`` (use the full-resolution
    mesh), times pitch³. Hand meshes must be closed (e.g. :func:`hand_collision_meshes`).
    """
    if pitch <= 0:
        raise ValueError(f"pitch: expected > 0, got {pitch}")
    if not object_mesh.is_watertight:
        raise ValueError("object_mesh: not watertight, so its inside is undefined (repair it first)")
    obj_lo, obj_hi = object_mesh.bounds
    inside = []
    for mesh in hand_meshes:
        idx = _lattice(np.maximum(mesh.bounds[0], obj_lo), np.minimum(mesh.bounds[1], obj_hi), pitch)
        if len(idx):
            inside.append(idx[mesh.contains((idx + 0.5) * pitch)])
    if not inside:
        return 0.0
    hand_idx = np.unique(np.concatenate(inside), axis=0)
    if len(hand_idx) == 0:
        return 0.0
    n_inside = np.count_nonzero(object_mesh.contains((hand_idx + 0.5) * pitch))
    return float(n_inside * pitch ** 3 * 1e6)
