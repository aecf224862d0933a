"""Stage 1's episodes of the handover agent (SPEC §3 "Agent"): sequential, the human static at its
final frame (``reset(options={"static_human": True})``), the expert as teacher.

Each episode, drawn from its own generator: a scene; expert or RL (``explore_ratio``); home or a
random arm start (``random_start``: :class:`hoi_gym.envs.handover_starts.ArmStartSampler`, 0.2–0.5 m
from the object looking at it; home when none is found). Every step the expert is asked
(:meth:`HandoverExpert.act`) and its grasp decision starts the grasp phase
(:func:`hoi_gym.envs.handover.grasp_and_retreat`) whoever drives (the learned grasp predictor,
:mod:`hoi_agents.grasp_predictor`, is trained offline and serves at evaluation and in stage 2).
- expert episode: the expert's action is executed, with DART noise on the first ``dart_steps``
  steps; the clean action is the label; it ends (truncated) on a step without a plan (no feasible
  grasp: sequential, the expert does not plan again);
- RL episode: the expert drives (and labels) the first ``expert_steps_min..max`` steps, then the
  actor with Gaussian ``explore_noise``; at ``dagger_after < step < dagger_before`` the expert
  relabels the state with probability ``dagger_p`` (:meth:`HandoverExpert.label`: towards its
  grasp from there; none when no grasp is feasible); the actor's other steps carry no label. The
  expert asked while the actor drives keeps its grasp when the actor stalls (``act(drives=False)``).
The expert's steps are labelled only with a plan: its zero action without one (a quarter of the s0
train episodes) would teach standing still wherever the cloud looks alike.
Reward: the env's sparse 1 on success, on the grasp phase's step (terminal). An episode is cut after
``max_steps`` approach steps (truncated: bootstrapped, not terminal).

An episode is a TensorDict (T,) of transitions with TorchRL's layout: the observation keys
(``points`` (T, n, 5) subsampled to the run's ``net.points``, ``joints``, ``gripper_width``,
``ee_pose``), ``action`` (executed), ``expert_action`` (the label; zeros without one),
``expert_mask`` (T, 1), ``expert_goal`` (T, 7: the standoff of the expert's plan in the end-effector
frame, position [m] and wxyz quaternion; the auxiliary loss' label), ``goal_mask`` (T, 1: the
expert had a plan), and ``next``: the next observation, ``reward``, ``done``, ``terminated``,
``truncated`` (T, 1).
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from hoi_agents.handover_config import Stage1Params
from hoi_agents.handover_models import ACTION, observation_td
from hoi_agents.handover_policy import ActorPolicy
from hoi_agents.td3bc_loss import EXPERT_ACTION, EXPERT_GOAL, EXPERT_MASK, GOAL_MASK
from hoi_gym import frames
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat
from hoi_gym.envs.handover_starts import ArmStartSampler
from hoi_gym.experts import dart_perturb
from hoi_gym.robot.ik import ACTION_DIM


class Stage1Collector:
    """Stage-1 episodes (module docstring) on ``env`` with ``policy``'s actor and expert;
    ``explore_noise``: the std of the actor's exploration noise (action units)."""

    def __init__(self, env: HandoverEnv, policy: ActorPolicy, params: Stage1Params, explore_noise: float):
        self.env, self.policy, self.params, self.explore_noise = env, policy, params, explore_noise
        self.starts = ArmStartSampler(params.start_near, params.start_far)

    def episode(self, rng: np.random.Generator) -> tuple[TensorDict, dict]:
        """One episode drawn from ``rng``: its transitions and its summary (rl, random_start, steps,
        labels, success)."""
        p, env, expert = self.params, self.env, self.policy.expert
        scene, rl = int(rng.integers(len(env.scenes))), bool(rng.random() < p.explore_ratio)
        random_start = bool(rng.random() < p.random_start)
        expert_steps = int(rng.integers(p.expert_steps_min, p.expert_steps_max + 1)) if rl else p.max_steps
        seed = int(rng.integers(2**31))
        options = {"scene": scene, "static_human": True}
        if random_start:
            env.reset(seed=seed, options=options)  # the scene in place, for the start's checks
            arm = self.starts(env, rng)
            random_start = arm is not None
            if random_start:
                options["arm"] = arm
        obs, _ = env.reset(seed=seed, options=options)
        expert.reset(env)
        rows, info, points = [], {}, self.policy.points
        for step in range(p.max_steps):
            expert_action, grasp = expert.act(obs, env, drives=step < expert_steps)
            goal = None if expert.plan is None else _local_pose(env, expert.plan.standoff_pos, expert.plan.standoff_quat)
            if step < expert_steps:
                label = None if expert.plan is None else expert_action  # no plan: its zero action shows nothing
                dart = not rl and step < p.dart_steps
                action = dart_perturb(expert_action, rng, p.dart_translation, p.dart_rotation) if dart else expert_action
            else:
                noise = rng.normal(0.0, self.explore_noise, ACTION_DIM)
                action = np.clip(self.policy.action(obs) + noise, -1.0, 1.0).astype(np.float32)
                relabel = p.dagger_after < step < p.dagger_before and rng.random() < p.dagger_p
                label = expert.label(env) if relabel else None
            next_obs, reward, terminated, truncated, info = grasp_and_retreat(env) if grasp else env.step(action)
            # an expert episode without a plan ends: sequential, the expert does not plan again (it would stand still)
            cut = not rl and expert.plan is None
            truncated = truncated or (not terminated and (step == p.max_steps - 1 or cut))
            rows.append(transition(observation_td(obs, points), action, label, goal,
                                   observation_td(next_obs, points), reward, terminated, truncated))
            if terminated or truncated:
                break
            obs = next_obs
        data = torch.stack(rows)
        summary = {"rl": rl, "random_start": random_start, "steps": len(rows),
                   "labels": int(data[EXPERT_MASK].sum()), "success": info["status"] == "success"}
        return data, summary


def _local_pose(env: HandoverEnv, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """(7,) the world pose (pos (3,), wxyz quat (4,)) in the end-effector frame now."""
    ee_pos, ee_quat = env.ee_pose()
    return np.concatenate([frames.to_local(pos, ee_pos, ee_quat), frames.relative_quat(ee_quat, quat)])


def transition(obs: TensorDict, action: np.ndarray, label: np.ndarray | None, goal: np.ndarray | None,
               next_obs: TensorDict, reward: float, terminated: bool, truncated: bool) -> TensorDict:
    """One transition (batch size []) in the module docstring's layout."""
    next_td = next_obs.update({"reward": torch.tensor([float(reward)]), "done": _flag(terminated or truncated),
                               "terminated": _flag(terminated), "truncated": _flag(truncated)})
    expert_action = torch.zeros(ACTION_DIM) if label is None else torch.as_tensor(label, dtype=torch.float32)
    expert_goal = torch.tensor([0.0, 0, 0, 1, 0, 0, 0]) if goal is None else torch.as_tensor(goal, dtype=torch.float32)
    return obs.update({ACTION: torch.as_tensor(action, dtype=torch.float32), EXPERT_ACTION: expert_action,
                       EXPERT_MASK: _flag(label is not None), EXPERT_GOAL: expert_goal, GOAL_MASK: _flag(goal is not None),
                       "next": next_td})


def _flag(value) -> torch.Tensor:
    """(1,) bool tensor."""
    return torch.tensor([bool(value)])
