"""``HOI/DGraspMotion-v0``: D-Grasp's full dynamic grasp synthesis task (SPEC §1).

Grasping phase for ``grasp_steps`` control steps (table present), then the table drops away and the
motion synthesis module drives the wrist toward a 6D object goal, T_pd = T_h + β ΔT_o recomputed
every step, with the wrist translation gain raised to kp 500 and an upward feed-forward force of
10·m_o N on the palm, while the policy keeps the grasp with its finger residuals. The episode ends
``window_s`` seconds after the table is gone; the last step's ``info`` adds success, SimDist [mm/s],
MPE [m] and the geodesic error [rad] (every step carries the same other keys). Variants: ``flat=True`` (Flat-RL: the policy drives the
wrist itself throughout, no guidance, no motion module) and ``static_grasp=True`` (fingers frozen
at the phase switch).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from gymnasium import spaces
from scipy.spatial.transform import Rotation

from hoi_gym import checks, frames, metrics
from hoi_gym.envs.dgrasp import DGraspConfig, DGraspEnv
from hoi_gym.sim import critical_damping, set_pd_gains
from hoi_gym.tasks import dgrasp as task

GOAL_FEATURES = 6  # Flat-RL only: goal - object position and rotation vector, in the wrist frame


class DGraspMotionEnv(DGraspEnv):
    """Grasp, remove the table, move the object to a goal. kwargs: the fields of DGraspConfig but
    ``episode_steps`` (``KWARGS``), with ``references`` and ``render_mode`` as for DGraspEnv.

    goal_range: 'easy' or 'hard' (the SPEC's random goal sets, relative to the object's start).
    reset(options={"goal": (pos (3,), quat (4,))}) fixes the world goal pose of the object: a finite
    position and a unit wxyz quaternion (a norm within 1e-3 of 1 is normalized; a zero, non-finite
    or clearly non-unit one raises ValueError).
    The episode ends (truncated) after ``max_steps`` = grasp_steps + the window's steps, 234 by
    default, the registered id's TimeLimit; with other grasp_steps / window_s / frame_skip, make it
    with ``gym.make(..., max_episode_steps=-1)`` so that the TimeLimit does not cut the window short.
    """

    RESET_OPTIONS = (*DGraspEnv.RESET_OPTIONS, "goal")

    KWARGS = tuple(f.name for f in fields(DGraspConfig) if f.name != "episode_steps")  # the config fields it takes

    def __init__(self, **kwargs):
        super().__init__(**kwargs)  # checks every kwarg
        c = self.config
        self.wrist_guidance = c.wrist_guidance and not c.flat  # Flat-RL: the policy drives the wrist
        self.grasp_steps, self.window_s, self.goal_range = c.grasp_steps, c.window_s, c.goal_range
        self.flat, self.static_grasp, self.motion_wrist_kp = c.flat, c.static_grasp, c.motion_wrist_kp
        self.max_steps = self.episode_steps = c.grasp_steps + metrics.window_steps(self.dt, c.window_s)
        if c.flat:  # Flat-RL must see the 6D goal: object->goal position and rotation, wrist frame
            big = np.finfo(np.float32).max
            dim = self.observation_space.shape[0] + GOAL_FEATURES
            self.observation_space = spaces.Box(-big, big, (dim,), np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = self._check_options(options)
        goal = options.pop("goal", None)
        if goal is not None:
            goal = self._check_goal(goal)
        self.goal_pos = self.goal_quat = None  # drawn once the object is placed
        obs, info = super().reset(seed=seed, options=options)  # undoes the last motion phase's gains
        self.goal_pos, self.goal_quat = self._goal(goal)
        if self.flat:  # now that the goal is known
            obs = self._last_obs = self._observe(self._state())
        self._track: list[np.ndarray] = []
        self._heights: list[float] = []
        self._held = True  # no failure (metrics.failure_step) in the track so far
        self._frozen: np.ndarray | None = None
        self._metrics: dict[str, float] = {}
        self.phase = "grasp"
        return obs, self._extend(info)

    @staticmethod
    def _check_goal(goal) -> tuple[np.ndarray, np.ndarray]:
        """options['goal'] as (position (3,), unit quaternion (4,)), checked (see the class)."""
        if isinstance(goal, (str, bytes)) or not hasattr(goal, "__len__") or len(goal) != 2:
            raise ValueError("options['goal']: expected a pair (position (3,), quaternion wxyz (4,)), "
                             f"got {type(goal).__name__} {goal!r:.80}")
        return (checks.check_array("options['goal'] position", goal[0], (3,)),
                checks.check_unit_quat("options['goal'] quaternion", goal[1]))

    def _goal(self, goal) -> tuple[np.ndarray, np.ndarray]:
        if goal is not None:  # checked by reset
            return goal
        return task.sample_goal(self.np_random, self._object_start, self.data.xquat[self._body], self.goal_range)

    def _observe(self, state: task.DGraspState, errors: task.GoalErrors | None = None) -> np.ndarray:
        obs = super()._observe(state, errors)
        if not self.flat:
            return obs
        if self.goal_pos is None:
            return np.concatenate([obs, np.zeros(GOAL_FEATURES, np.float32)])
        to_wrist = state.wrist_rot
        turn = Rotation.from_quat(frames.relative_quat(state.object_quat, self.goal_quat)[[1, 2, 3, 0]])
        goal = np.concatenate([(self.goal_pos - state.object_pos) @ to_wrist, turn.as_rotvec() @ to_wrist])
        return np.concatenate([obs, goal.astype(np.float32)])

    def _before_step(self) -> None:
        if self._steps != self.grasp_steps:
            return
        self.phase = "motion"
        self.scene.remove_table()  # the thesis evaluation removes the table at the phase switch
        self._record()
        if not self.flat:
            kp, wrist = self.motion_wrist_kp, self._hand.actuators[:3]
            self.sim.keep("actuator_gainprm", wrist)
            self.sim.keep("actuator_biasprm", wrist)
            set_pd_gains(self.model, wrist, kp, critical_damping(self.model, self._hand, kp))
            self.data.xfrc_applied[self._hand.palm_body, 2] = task.FEED_FORWARD_PER_KG * self.asset.mass
        if self.static_grasp:
            self._frozen = self.data.qpos[self._hand.qpos[6:]].copy()

    def _targets(self, a: np.ndarray) -> np.ndarray:
        if self.phase == "grasp" or self.flat:
            return super()._targets(a)
        d, hand = self.data, self._hand
        palm = hand.palm_body
        pos, quat = task.motion_synthesis_target(d.xpos[palm], d.xquat[palm], d.xpos[self._body],
                                                 d.xquat[self._body], self.goal_pos, self.goal_quat,
                                                 self._steps - self.grasp_steps)
        q = d.qpos[hand.qpos]
        euler = task.rate_limited_euler(q[3:6], task.euler_xyz_near(quat, q[3:6]))
        wrist = np.concatenate([pos, euler])
        targets = (self._hold.copy() if self._hold is not None  # step() has checked the action
                   else task.pd_targets_unchecked(a, task.action_base_unchecked(q, wrist), self._lower, self._upper,
                                         task.ACTION_SCALE, self.action_bound))
        targets[:6] = np.clip(wrist, self._limits[:6, 0], self._limits[:6, 1])  # the module, not the policy
        if self._frozen is not None:
            targets[6:] = self._frozen
        return targets

    @property
    def object_track(self) -> np.ndarray:
        """(T, 3) the object's position in the palm frame at each control step since the table was
        removed (the removal instant first), what success and SimDist are computed from."""
        return np.array(self._track).reshape(-1, 3)

    def _record(self) -> None:
        d, palm = self.data, self._hand.palm_body
        self._track.append(frames.to_local(d.xpos[self._body], d.xpos[palm], d.xquat[palm]))
        self._heights.append(float(d.xpos[self._body, 2]))
        if self._held and len(self._track) > 1:  # a step fails on its own against the first: test the new one
            first_and_new = np.array([self._track[0], self._track[-1]])
            self._held = metrics.failure_step(first_and_new, np.array([self._heights[0], self._heights[-1]])) is None

    def _after_step(self, state: task.DGraspState | None, info: dict) -> bool:
        if state is None:  # blown up: the base env truncates; no metrics for this episode
            self._extend(info)
            return True
        if self.phase == "motion" and self._steps > self.grasp_steps:
            self._record()
        done = self._steps >= self.max_steps
        if done:
            track, heights = np.array(self._track), np.array(self._heights)
            self._metrics = {
                "success": float(metrics.success(track, self.dt, heights, self.window_s)),
                "sim_dist": metrics.sim_dist(track, self.dt, heights, self.window_s),
                "mpe": metrics.mpe(self.data.xpos[self._body], self.goal_pos),
                "geodesic": metrics.geodesic(self.data.xquat[self._body], self.goal_quat),
            }
        self._extend(info)
        return done

    def _extend(self, info: dict) -> dict:
        """Add the phase, the goal and, at the last step, the episode metrics to ``info``."""
        info["phase"] = self.phase
        info["goal_pos"], info["goal_quat"] = self.goal_pos.copy(), self.goal_quat.copy()
        info.update(self._metrics)
        if self.phase == "motion":
            info["is_success"] = bool(self._metrics["success"] == 1.0) if self._metrics else self._held
        return info
