"""A trained handover actor as a policy of the handover benchmark (:mod:`hoi_gym.handover_benchmark`:
``reset(env)``, ``act(obs, env) -> (action (6,), grasp)``), and loading one from a TD3 + BC checkpoint.

The grasp decision is ``grasp``'s: ``"expert"`` (:class:`hoi_gym.experts.HandoverExpert` asked every
step: it fires once the end-effector has reached, or stalled near, the standoff of the expert's
grasp; the figures then measure the actor's approach, not a grasp decision of its own), or the
learned grasp predictor (SPEC §3: :class:`hoi_agents.grasp_predictor.GraspPredictor`, or the path
of its run), which fires when its probability exceeds its threshold (0.9).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from hoi_agents import checkpoint
from hoi_agents.config import from_dict
from hoi_agents.grasp_predictor import GraspPredictor, load_grasp_predictor
from hoi_agents.handover_config import TD3BCConfig
from hoi_agents.handover_models import ACTION, make_actor, observation_td
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.experts import HandoverExpert

EXPERT_GRASP = "expert"


def grasp_decision(grasp: str | Path | GraspPredictor) -> GraspPredictor | None:
    """``grasp`` as a predictor: None for ``"expert"`` (the expert decides), a GraspPredictor as
    it is, a path loaded (:func:`load_grasp_predictor`); TypeError for anything else."""
    if isinstance(grasp, GraspPredictor):
        return grasp
    if grasp == EXPERT_GRASP:
        return None
    if isinstance(grasp, (str, Path)):
        return load_grasp_predictor(grasp)
    raise TypeError(f"grasp must be 'expert', a GraspPredictor or the path of a grasp-predictor run, got "
                    f"{type(grasp).__name__}")


class ActorPolicy:
    """``actor`` (hoi_agents.handover_models.make_actor) on clouds of ``points`` points, its grasp
    decision ``grasp``'s (module docstring). ``expert``: the expert asked for the grasp decision (and,
    by stage 1's collector, for its labels)."""

    def __init__(self, actor, points: int, name: str | None = None, expert: HandoverExpert | None = None,
                 grasp: str | Path | GraspPredictor = EXPERT_GRASP):
        self.actor, self.points = actor, points
        self.expert = expert or HandoverExpert()
        self.predictor = grasp_decision(grasp)
        self.decision = "expert grasp" if self.predictor is None else "predicted grasp"
        self.name = name or f"td3bc stage 1 ({self.decision})"

    @torch.no_grad()
    def action(self, obs: dict) -> np.ndarray:
        """The actor's action (6,) float32 in [-1, 1] for an env observation."""
        return self.actor(observation_td(obs, self.points))[ACTION].numpy()

    def reset(self, env: HandoverEnv) -> None:
        self.expert.reset(env)

    def grasp(self, obs: dict, env: HandoverEnv) -> bool:
        """Whether to run the grasp phase now: the predictor's decision, or the expert's (asked once a step)."""
        return self.predictor.fires(obs) if self.predictor is not None else self.expert.act(obs, env)[1]

    def act(self, obs: dict, env: HandoverEnv) -> tuple[np.ndarray, bool]:
        return self.action(obs), self.grasp(obs, env)


def load_actor_policy(path: str | Path, grasp: str | Path | GraspPredictor = EXPERT_GRASP) -> ActorPolicy:
    """The actor of a ``hoi train handover --algo td3bc`` checkpoint as an :class:`ActorPolicy` with
    the grasp decision ``grasp`` (FileNotFoundError / ValueError: no such checkpoint, or not a TD3 +
    BC one; the same for a grasp-predictor path)."""
    state = checkpoint.load(path)
    if "actor" not in state or "learner" not in state:
        raise ValueError(f"{path} is not a TD3 + BC handover checkpoint (hoi train handover --algo td3bc)")
    predictor = grasp_decision(grasp)  # before building the actor
    cfg = from_dict(TD3BCConfig, state["config"])
    actor = make_actor(cfg.proprio, cfg.net)
    actor.load_state_dict(state["actor"])
    policy = ActorPolicy(actor, cfg.net.points, grasp=predictor or EXPERT_GRASP)
    policy.name = f"td3bc stage {cfg.stage} ({policy.decision}), iteration {state['iteration']}"
    return policy
