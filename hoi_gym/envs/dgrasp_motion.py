"""``HOI/DGraspMotion-v0``: D-Grasp's full dynamic grasp synthesis task (SPEC §1).

Grasping phase for ``grasp_steps`` control steps (table present), then the table drops away and the
motion synthesis module drives the wrist toward a 6D object goal, T_pd = T_h + β ΔT_o recomputed
every step, with the wrist translation gain raised to kp 500 and an upward feed-forward force of
10·m_o N on the palm, while the policy keeps the grasp with its finger residuals. The episode ends
``window_s`` seconds after the table is gone; the last step's ``info`` adds success, SimDist [mm/s],
MPE [m] and the geodesic error [rad] (every step carries the same other keys). Variants: ``flat=True`` (Flat-RL: the policy drives the
wrist itself throughout, no guidance, no motion module) and ``static_grasp=True`` (fingers frozen
at the phase switch).

The env is :class:`~hoi_gym.envs.dgrasp.DGraspEnv`'s adapter over the task core with its motion
episode (:class:`~hoi_gym.envs.dgrasp_core.DGraspCore`, ``motion=True``), plus the ``goal`` reset option.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from hoi_gym import checks
from hoi_gym.envs.dgrasp import DGraspConfig, DGraspEnv


class DGraspMotionEnv(DGraspEnv):
    """Grasp, remove the table, move the object to a goal. kwargs: the fields of DGraspConfig but
    ``episode_steps`` (``KWARGS``), with ``references`` and ``render_mode`` as for DGraspEnv.

    goal_range: 'easy' or 'hard' (the SPEC's random goal sets, relative to the object's start), or
    'hold' (the start pose itself: the evaluation's success episode).
    reset(options={"goal": (pos (3,), quat (4,))}) fixes the world goal pose of the object: a finite
    position and a unit wxyz quaternion (a norm within 1e-3 of 1 is normalized; a zero, non-finite
    or clearly non-unit one raises ValueError).
    The episode ends (truncated) after ``max_steps`` = grasp_steps + the window's steps, 234 by
    default, the registered id's TimeLimit; with other grasp_steps / window_s / frame_skip, make it
    with ``gym.make(..., max_episode_steps=-1)`` so that the TimeLimit does not cut the window short.
    """

    RESET_OPTIONS = (*DGraspEnv.RESET_OPTIONS, "goal")
    MOTION = True

    KWARGS = tuple(f.name for f in fields(DGraspConfig) if f.name != "episode_steps")  # the config fields it takes

    def __init__(self, **kwargs):
        super().__init__(**kwargs)  # checks every kwarg
        c = self.config
        self.grasp_steps, self.window_s, self.goal_range = c.grasp_steps, c.window_s, c.goal_range
        self.flat, self.static_grasp, self.motion_wrist_kp = c.flat, c.static_grasp, c.motion_wrist_kp
        self.max_steps = self.episode_steps

    def _check_options(self, options) -> dict:
        options = super()._check_options(options)
        if options.get("goal") is not None:
            options["goal"] = self._check_goal(options["goal"])
        return options

    @staticmethod
    def _check_goal(goal) -> tuple[np.ndarray, np.ndarray]:
        """options['goal'] as (position (3,), unit quaternion (4,)), checked (see the class)."""
        if isinstance(goal, (str, bytes)) or not hasattr(goal, "__len__") or len(goal) != 2:
            raise ValueError("options['goal']: expected a pair (position (3,), quaternion wxyz (4,)), "
                             f"got {type(goal).__name__} {goal!r:.80}")
        return (checks.check_array("options['goal'] position", goal[0], (3,)),
                checks.check_unit_quat("options['goal'] quaternion", goal[1]))

    # ------------------------------------------------------------------ read-only accessors

    @property
    def phase(self) -> str:
        """'grasp', then 'motion' from the phase switch on."""
        return self.core.phase

    @property
    def goal_pos(self) -> np.ndarray | None:
        """(3,) the episode's world goal position of the object (None before the first reset)."""
        return self.core.goal_pos

    @property
    def goal_quat(self) -> np.ndarray | None:
        """(4,) the episode's world goal orientation of the object, wxyz (None before the first reset)."""
        return self.core.goal_quat

    @property
    def object_track(self) -> np.ndarray:
        """(T, 3) the object's position in the palm frame at each control step since the table was
        removed (the removal instant first), what success and SimDist are computed from."""
        return self.core.object_track
