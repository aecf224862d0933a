"""Guarded stepping: advance the physics and tell whether it blew up.

MuJoCo answers a diverging state (NaN or huge qpos, qvel, qacc) by resetting the data and counting a
warning; a few states make it raise ``mujoco.FatalError`` instead (e.g. "rank-deficient sparse
Hessian"). Environments truncate the episode then (``info["sim_unstable"]``); the grasp generator
discards the candidate. :func:`contact_free_steps` takes several steps in one call when none of
them has a contact (an env whose rules read the contacts after every step may then skip them).
"""

from __future__ import annotations

import mujoco
import numpy as np

INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION  # everything the next mj_step depends on
# MuJoCo's warnings for bad qpos, qvel and qacc (consecutive in mjtWarning)
BAD_WARNINGS = slice(int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQACC) + 1)
assert BAD_WARNINGS.stop - BAD_WARNINGS.start == 3


def warning_counts(data: mujoco.MjData) -> np.ndarray:
    """(3,) live view of how often MuJoCo has flagged bad qpos, qvel, qacc in ``data`` (fetch it
    once per MjData: each attribute access makes a new array)."""
    return data.warning.number[BAD_WARNINGS]


def instabilities(data: mujoco.MjData, counts: np.ndarray | None = None) -> int:
    """How many times the physics of ``data`` has blown up so far (``counts``: its
    :func:`warning_counts`, if fetched)."""
    return sum((warning_counts(data) if counts is None else counts).tolist())


def guarded_step(model: mujoco.MjModel, data: mujoco.MjData, nstep: int = 1,
                 counts: np.ndarray | None = None) -> bool:
    """``mj_step`` ``nstep`` times; False if the physics blew up meanwhile (MuJoCo reset the data or
    raised FatalError). ``counts``: the data's :func:`warning_counts`, if fetched."""
    counts = warning_counts(data) if counts is None else counts
    before = sum(counts.tolist())
    try:
        mujoco.mj_step(model, data, nstep)
    except mujoco.FatalError:
        return False
    return sum(counts.tolist()) == before


def contact_free_steps(model: mujoco.MjModel, data: mujoco.MjData, nstep: int) -> bool:
    """``mj_step`` ``nstep`` times in one call (the same steps, bit for bit, as one call each) if
    none of them has a contact and the physics does not blow up: True. Otherwise False, with
    ``data``'s integration state and warning counts put back as they were before the call (the
    next mj_step recomputes the rest; MuJoCo's diagnostics, its timers and memory high-water
    marks, keep the steps given back), for the caller to take those steps one at a time. Whether a
    step had a contact is MuJoCo's high-water mark ``maxuse_con``, zeroed for the call and put
    back after."""
    state = np.empty(mujoco.mj_stateSize(model, INTEGRATION))
    mujoco.mj_getState(model, data, state, INTEGRATION)
    counts = data.warning.number  # every warning's count (a view)
    before, high = counts.copy(), data.maxuse_con
    data.maxuse_con = 0
    try:
        mujoco.mj_step(model, data, nstep)
        free = data.maxuse_con == 0 and np.array_equal(counts[BAD_WARNINGS], before[BAD_WARNINGS])
    except mujoco.FatalError:
        free = False
    if not free:
        mujoco.mj_setState(model, data, state, INTEGRATION)
        counts[:] = before
    data.maxuse_con = high
    return free
