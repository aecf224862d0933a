"""Evaluation metrics as pure functions over recorded arrays: D-Grasp's (SPEC §1 "Metrics") and,
at the end, ArtiGrasp's (SPEC §2).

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


# ------------------------------------------------------------------------- ArtiGrasp (SPEC §2)
# Tracks: one row per control step from the episode start (row 0) to its end (the last row):
# base_pos (T, 3) WORLD base position [m], angles (T,) hinge angle [rad]. PE is :func:`mpe` and AE
# :func:`geodesic` (SPEC: geodesic; the reference takes the norm of Euler angles) of the final base
# pose to its goal. The reference (zdchan/artigrasp, floating_evaluation/runner_eval.py) judges
# "until the end" at the last step: what happened in between does not count.

LIFT_M = 0.1  # Suc.G: the base must end more than this above its start [m]
ARTICULATED_RAD = 0.3  # Suc.A: the hinge must end more than this from its start angle [rad]
SLIP_ANGLE_RAD = 2.0  # Suc.A: a final angle above this counts as a slip (the part fell open) [rad]
SLIP_BASE_M = 0.4  # Suc.A: a final base displacement above this counts as a slip [m]
TASK_PE_M, TASK_AE_RAD, TASK_AAE_RAD = 0.05, 0.2, 0.5  # Suc.T: PE, AE, AAE all strictly below


def _track(name: str, value, shape: tuple[int | None, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != len(shape) or len(arr) == 0 or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
        raise ValueError(f"{name}: expected shape {tuple('T' if s is None else s for s in shape)} with T >= 1, "
                         f"got {arr.shape}")
    return arr


def lift_success(base_pos: np.ndarray, lift: float = LIFT_M) -> bool:
    """Suc.G: the object was lifted more than ``lift`` [m] and not dropped until the end, i.e. the
    base ends more than ``lift`` above its start height (the reference's test: lifted at some step
    and at the last one; the first follows from the second)."""
    z = _track("base_pos", base_pos, (None, 3))[:, 2]
    return bool(z[-1] - z[0] > lift)


def articulation_slipped(angles: np.ndarray, base_pos: np.ndarray | None = None,
                         articulated: float = ARTICULATED_RAD, max_angle: float = SLIP_ANGLE_RAD,
                         max_base: float = SLIP_BASE_M) -> bool:
    """Whether the articulation slipped by the end, as the reference judges it at the last step:
    the part is back within ``articulated`` [rad] of its start angle (it fell back), or beyond
    ``max_angle`` [rad] (it fell open), or (``base_pos`` given, a free base) the base ended more
    than ``max_base`` [m] from its start (knocked away)."""
    a = _track("angles", angles, (None,))
    if not abs(a[-1] - a[0]) > articulated or a[-1] > max_angle:
        return True
    if base_pos is None:
        return False
    p = _track("base_pos", base_pos, (len(a), 3))
    return bool(np.linalg.norm(p[-1] - p[0]) > max_base)


def articulation_success(angles: np.ndarray, base_pos: np.ndarray | None = None,
                         articulated: float = ARTICULATED_RAD) -> bool:
    """Suc.A: the hinge turned more than ``articulated`` [rad] from its start and did not slip
    until the end (:func:`articulation_slipped`). The reference tests both; the first follows from
    the second, as ending within ``articulated`` of the start is a slip."""
    return not articulation_slipped(angles, base_pos, articulated)


def articulation_angle_error(angles: np.ndarray, target: float) -> float:
    """AAE of one episode [rad]: |ω̄ − ω| at the last step."""
    return float(abs(target - _track("angles", angles, (None,))[-1]))


def base_displacement(base_pos: np.ndarray) -> float:
    """SD [m]: the mean over the track's steps (the start included, as the reference) of the
    base's distance from its start position."""
    p = _track("base_pos", base_pos, (None, 3))
    return float(np.linalg.norm(p - p[0], axis=1).mean())


def task_success(pe: float, ae: float, aae: float) -> bool:
    """Suc.T: PE < 0.05 m and AE < 0.2 rad and AAE < 0.5 rad."""
    return bool(pe < TASK_PE_M and ae < TASK_AE_RAD and aae < TASK_AAE_RAD)


def artigrasp_metrics(base_pos: np.ndarray, base_quat: np.ndarray, angles: np.ndarray, goal_pos: np.ndarray,
                      goal_quat: np.ndarray, target_angle: float, free_base: bool = True) -> dict[str, float]:
    """All ArtiGrasp metrics of one episode: ``suc_g``, ``pe``, ``ae``, ``suc_a``, ``aae``, ``sd``,
    ``suc_t`` (successes as 0.0 / 1.0). base_quat (T, 4): the base orientation track (wxyz);
    goal_pos (3,), goal_quat (4,): the base's goal pose, target_angle: ω̄ [rad]; free_base: whether
    the base displacement can make the articulation slip (a fixed base has none)."""
    p = _track("base_pos", base_pos, (None, 3))
    q, a = _track("base_quat", base_quat, (len(p), 4)), _track("angles", angles, (len(p),))
    pe, ae, aae = mpe(p[-1], goal_pos), geodesic(q[-1], goal_quat), articulation_angle_error(a, target_angle)
    return dict(suc_g=float(lift_success(p)), pe=pe, ae=ae,
                suc_a=float(articulation_success(a, p if free_base else None)), aae=aae,
                sd=base_displacement(p), suc_t=float(task_success(pe, ae, aae)))
