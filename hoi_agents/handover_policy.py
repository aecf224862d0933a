"""A trained handover actor as a policy of the handover benchmark (:mod:`hoi_gym.handover_benchmark`:
``reset(env)``, ``act(obs, env) -> (action (6,), grasp)``), and loading one from a TD3 + BC checkpoint.

The grasp decision is the expert's (:class:`hoi_gym.experts.HandoverExpert` asked every step: it
fires once the end-effector has reached, or stalled near, the standoff of the expert's grasp): SPEC
§3's learned grasp predictor (an MLP on the cloud embedding, threshold 0.9) is a later part of issue
15, so the figures of this policy measure its approach, not a grasp decision of its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from hoi_agents import checkpoint
from hoi_agents.config import from_dict
from hoi_agents.handover_config import TD3BCConfig
from hoi_agents.handover_models import ACTION, POINTS, PROPRIO_KEYS, make_actor, subsample_points
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.experts import HandoverExpert


def observation_td(obs: dict, points: int) -> TensorDict:
    """An env observation as the networks' input (batch size []): ``points`` (points, 5), evenly
    subsampled from the env's 1,024 (:func:`subsample_points`), and the proprioception keys, float32."""
    out = {POINTS: subsample_points(torch.as_tensor(obs[POINTS]), points)}
    return TensorDict({**out, **{k: torch.as_tensor(obs[k]) for k in PROPRIO_KEYS}}, [])


class ActorPolicy:
    """``actor`` (hoi_agents.handover_models.make_actor) on clouds of ``points`` points, with the
    expert's grasp decision (module docstring)."""

    def __init__(self, actor, points: int, name: str = "td3bc stage 1 (expert grasp)",
                 expert: HandoverExpert | None = None):
        self.actor, self.points, self.name = actor, points, name
        self.expert = expert or HandoverExpert()

    @torch.no_grad()
    def action(self, obs: dict) -> np.ndarray:
        """The actor's action (6,) float32 in [-1, 1] for an env observation."""
        return self.actor(observation_td(obs, self.points))[ACTION].numpy()

    def reset(self, env: HandoverEnv) -> None:
        self.expert.reset(env)

    def act(self, obs: dict, env: HandoverEnv) -> tuple[np.ndarray, bool]:
        return self.action(obs), self.expert.act(obs, env)[1]


def load_actor_policy(path: str | Path) -> ActorPolicy:
    """The actor of a ``hoi train handover --algo td3bc`` checkpoint as an :class:`ActorPolicy`
    (FileNotFoundError / ValueError: no such checkpoint, or not a TD3 + BC one)."""
    state = checkpoint.load(path)
    if "actor" not in state or "learner" not in state:
        raise ValueError(f"{path} is not a TD3 + BC handover checkpoint (hoi train handover --algo td3bc)")
    cfg = from_dict(TD3BCConfig, state["config"])
    actor = make_actor(cfg.proprio, cfg.net)
    actor.load_state_dict(state["actor"])
    return ActorPolicy(actor, cfg.net.points, name=f"td3bc stage 1 (expert grasp), iteration {state['iteration']}")
