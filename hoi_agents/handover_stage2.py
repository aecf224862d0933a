"""Stage 2's episodes of the handover agent (SPEC §3 "Agent"): simultaneous (the human moves and the
robot with it from t = 0), every episode from home, the teacher a frozen copy of the stage-1 actor;
no DAgger, no teacher-started student episodes.

Each episode, drawn from its own generator: a scene; the student's (``explore_ratio``) or the
teacher's. The teacher's episode: the teacher's action is executed and is the label; the student's:
the student's action with Gaussian ``explore_noise``, no label (no DAgger). The grasp phase
starts on the student policy's grasp decision (:meth:`hoi_agents.handover_policy.ActorPolicy.grasp`:
the expert's or the grasp predictor's) whoever drives. No goal labels (SPEC: the aux loss only in
pretraining). Reward and layout as stage 1's (:mod:`hoi_agents.handover_stage1`; ``expert_action``
holds the teacher's label); an episode is cut after ``max_steps`` steps (truncated).
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from hoi_agents.handover_config import Stage2Params
from hoi_agents.handover_models import observation_td
from hoi_agents.handover_policy import ActorPolicy
from hoi_agents.handover_stage1 import transition
from hoi_agents.td3bc_loss import EXPERT_MASK
from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat
from hoi_gym.robot.ik import ACTION_DIM


class Stage2Collector:
    """Stage-2 episodes (module docstring) on ``env`` (simultaneous) with the ``student`` policy (its
    actor trained, its grasp decision used) and the frozen ``teacher``; ``explore_noise``: the std of
    the student's exploration noise (action units)."""

    def __init__(self, env: HandoverEnv, student: ActorPolicy, teacher: ActorPolicy, params: Stage2Params,
                 explore_noise: float):
        if env.setting != "simultaneous":
            raise ValueError(f"stage 2 runs on the simultaneous setting, got env.setting {env.setting!r}")
        self.env, self.student, self.teacher, self.params = env, student, teacher, params
        self.explore_noise = explore_noise

    def episode(self, rng: np.random.Generator) -> tuple[TensorDict, dict]:
        """One episode drawn from ``rng``: its transitions and its summary (rl, random_start (always
        False: from home), steps, labels, success)."""
        p, env, student = self.params, self.env, self.student
        scene, rl = int(rng.integers(len(env.scenes))), bool(rng.random() < p.explore_ratio)
        obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"scene": scene})  # home, the human moving
        student.reset(env)
        rows, info, points = [], {}, student.points
        for step in range(p.max_steps):
            if rl:
                noise = rng.normal(0.0, self.explore_noise, ACTION_DIM)
                action, label = np.clip(student.action(obs) + noise, -1.0, 1.0).astype(np.float32), None
            else:
                action = label = self.teacher.action(obs)
            grasp = student.grasp(obs, env)
            next_obs, reward, terminated, truncated, info = grasp_and_retreat(env) if grasp else env.step(action)
            truncated = truncated or (not terminated and step == p.max_steps - 1)
            rows.append(transition(observation_td(obs, points), action, label, None,
                                   observation_td(next_obs, points), reward, terminated, truncated))
            if terminated or truncated:
                break
            obs = next_obs
        data = torch.stack(rows)
        summary = {"rl": rl, "random_start": False, "steps": len(rows), "labels": int(data[EXPERT_MASK].sum()),
                   "success": info["status"] == "success"}
        return data, summary
