"""The per-step work of the ArtiGrasp hands of one scene, all hands at once (SPEC §2).

:class:`ArtiGraspHands` steps the :class:`~hoi_gym.envs.artigrasp_core.ArtiGraspCore` of each hand
of a scene (the two of ``artigrasp_v0.parallel_env``, the one of ``HOI/ArtiGraspHand-v0``): the PD
targets from the actions by role, then after the physics the hands' and the object's state (one
read: :class:`~hoi_gym.envs.hand_state.HandsReader`), goal errors, reward terms and Φ as (n, ...)
arrays (:mod:`hoi_gym.tasks.artigrasp_hands`: the per-hand functions' values to the bit) and each
hand's ``info``. What a hand's task holds (its goal, role, indices) is stacked once per change of
any core's task (their ``generation``), not per step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_gym import metrics
from hoi_gym.envs.artigrasp_core import ArticulationReader, ArtiGraspCore
from hoi_gym.envs.hand_state import HandsReader, as_slice
from hoi_gym.tasks import artigrasp as task
from hoi_gym.tasks import artigrasp_hands as hands_task
from hoi_gym.tasks import dgrasp

_NO_REWARD = {f"reward_{name}": 0.0 for name in task.REWARD_TERMS}  # the info's terms before a reward (or after a blow-up)


class ArtiGraspHands:
    """The cores ``cores`` (the hands of one scene, bound to the same episode) stepped together.

    Per episode, after every core's reset: :meth:`observe`; per control step: :meth:`set_targets`,
    the physics, :meth:`after_step`. Each core's ``observation`` and step count follow. ``action_scale``
    (51,): the residual scale per joint of the config's ``action_scale``, as the actions are applied.
    """

    def __init__(self, cores: Sequence[ArtiGraspCore]):
        self.cores = tuple(cores)
        config = self.cores[0].config
        self._weights = task.weight_values(config.reward_weights)
        self._cap, self._bound, self._episode_steps = config.impulse_cap_per_kg, config.action_bound, config.episode_steps
        self._art_info = config.articulation_info
        self.action_scale = dgrasp.action_scale(*config.action_scale)  # (51,) per joint, the actions' residual scale
        self._generations: list[int] | None = None

    def observe(self) -> tuple[np.ndarray, list[dict]]:
        """The episode's first observations (n, 276) float32 and ``info`` per hand (after every
        core's reset)."""
        self._current()
        state, obj = self._read()
        errors = hands_task.goal_errors(state, self._goal)
        ratios = hands_task.contact_ratios(self._goal, errors)
        return self._observations(state, obj, errors), self._infos(obj, errors, ratios, [_NO_REWARD] * len(self.cores))

    def set_targets(self, actions: np.ndarray) -> None:
        """Every hand's PD targets from its action: ``actions`` (n, 51) float64, checked and finite
        (:func:`~hoi_gym.envs.hand_state.check_action`'s). By role: the hold pose; residuals on the
        current joints, a grasping hand's wrist position biased by wrist guidance (the reference
        wrist carried by its part); MOTION: the wrist's from the motion module."""
        self._current()
        v, cores = self._reader.views, self.cores
        q = v.qpos.take(self._reader.joints)  # (n, 51) the current joints, the action base
        for i, wrist, part_pos, part_rot in self._guided:  # live views: MuJoCo's xmat is mju_quat2Mat of xquat
            q[i, :3] = dgrasp.wrist_guidance_target_unchecked(wrist, part_pos, part_rot)
        targets = dgrasp.pd_targets_unchecked(actions, q, self._lower, self._upper, self.action_scale, self._bound)
        for i in self._motion:  # the module, not the policy
            targets[i, :6] = cores[i].motion_wrist(q[i, 3:6])
        for i, hold in self._holds:
            targets[i] = hold
        v.ctrl[self._actuators] = targets.reshape(-1)

    def after_step(self, stable: bool) -> tuple[np.ndarray, list[float], bool, list[dict]]:
        """After the physics step (``stable``: SimCore.step's result), with the tasks
        :meth:`set_targets` stacked: (observations (n, 276), rewards, done, infos). done: any
        hand's episode is at its last step (``episode_steps``), or the physics blew up, after which
        the observations are the last valid ones, the rewards 0 and ``info["sim_unstable"]`` True."""
        cores = self.cores
        for core in cores:
            core.stepped(stable)
        if not stable:  # MuJoCo has reset the data; the next reset starts clean
            return (np.stack([core.observation for core in cores]), [0.0] * len(cores), True,
                    self._infos(None, None, None, [_NO_REWARD] * len(cores)))
        (state, obj), goal = self._read(), self._goal
        errors = hands_task.goal_errors(state, goal)  # shared by the reward, Φ and info
        ratios = hands_task.contact_ratios(goal, errors)
        terms = hands_task.reward_terms(state, goal, obj, self._base_start, self._cap, errors, ratios)
        rewards = [task.reward_unchecked(t, self._weights) for t in terms]
        observations = self._observations(state, obj, errors)
        steps = self._episode_steps
        done = steps is not None and any(core.steps >= steps for core in cores)
        return (observations, [total for total, _ in rewards], done,
                self._infos(obj, errors, ratios, [weighted for _, weighted in rewards]))

    # ------------------------------------------------------------------ per change of a task

    def _current(self) -> None:
        """Stack the hands' tasks again if a core's changed since the last call."""
        generations = [core.generation for core in self.cores]
        if generations != self._generations:
            self._stack()
            self._generations = generations

    def _stack(self) -> None:
        """The readers, the goals and roles, the limits and the role's targets of the cores' tasks now."""
        cores = self.cores
        self._articulation = articulation = ArticulationReader(cores[0].scene, cores[0].asset)
        self._reader = HandsReader(cores[0].scene, [c.side for c in cores], [c.part_body for c in cores],
                                   [c.contact_bodies for c in cores], articulation.index)
        self._goal = hands_task.HandsGoal.of([c.goal for c in cores], [c.role for c in cores])
        self._base_start = [c.base_start.tolist() for c in cores]
        self._lower = np.array([c.limits[:, 0] for c in cores])
        self._upper = np.array([c.limits[:, 1] for c in cores])
        self._actuators = as_slice(self._reader.actuators.reshape(-1))  # every hand's, a slice where consecutive
        v = self._reader.views
        self._guided = [(i, c.grasp_goal.wrist_pos, v.xpos[c.part_body], v.xmat[c.part_body].reshape(3, 3))
                        for i, c in enumerate(cores) if c.guided]
        self._motion = [i for i, c in enumerate(cores) if c.motion_goal is not None]
        self._holds = [(i, c.hold) for i, c in enumerate(cores) if c.hold is not None]

    # ------------------------------------------------------------------ per step

    def _read(self) -> tuple[hands_task.HandsState, task.ArticulationState]:
        """The hands' state and the object's, in one read."""
        state, values = self._reader.state()
        return state, self._articulation.state_of(values)

    def _observations(self, state: hands_task.HandsState, obj: task.ArticulationState,
                      errors: dgrasp.GoalErrors) -> np.ndarray:
        """Φ (n, 276) float32, I_art zeroed without ``articulation_info`` (the ablation); each core's
        ``observation`` its row."""
        observations = hands_task.features(state, self._goal, obj, errors)
        if not self._art_info:
            observations[:, task.ART_INFO_FEATURES] = 0.0
        for core, row in zip(self.cores, observations):
            core.observation = row
        return observations

    def _infos(self, obj: task.ArticulationState | None, errors: dgrasp.GoalErrors | None,
               ratios: list[float] | None, weighted: list[dict]) -> list[dict]:
        """Each hand's ``info`` (``obj`` None after a blow-up) from its ``weighted`` reward terms:
        numbers and arrays only, the same keys every step and role (TorchRL's PettingZooWrapper
        makes a spec of each; the role, reference and motion goal are the cores' attributes)."""
        goal = self._goal
        targets = goal.target_contacts.copy()
        achieved = np.zeros_like(targets) if errors is None else errors.touching
        angle = float("nan") if obj is None else obj.angle
        infos = []
        for i, core in enumerate(self.cores):
            ratio = 0.0 if ratios is None else ratios[i]
            if core.role is task.Role.ARTICULATE:
                success = bool(abs(goal.angle[i] - angle) < metrics.TASK_AAE_RAD)
            else:
                success = core.role is not task.Role.HOLD_STATIC and dgrasp.grasp_success(achieved[i], ratio)
            infos.append({**weighted[i], "angle": angle, "target_angle": goal.angle[i],
                          "achieved_contacts": achieved[i], "target_contacts": targets[i], "contact_ratio": ratio,
                          "is_success": success, "sim_unstable": core.unstable})
        return infos
