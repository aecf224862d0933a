"""A trained handover actor as a policy of the handover benchmark (:mod:`hoi_gym.handover_benchmark`:
``reset(env)``, ``act(obs, env) -> (action (6,), grasp)``), and loading one from a TD3 + BC checkpoint
or a behaviour-cloning warm start's (``hoi train handover --algo bc``).

The grasp decision is ``grasp``'s: ``"own"`` (the default: the predictor the policy file holds,
:func:`export_actor_policy`'s ``predictor``, or the expert's where it holds none), ``"expert"`` (:class:`hoi_gym.experts.HandoverExpert` asked every
step: it fires once the end-effector has reached, or stalled near, the standoff of the expert's
grasp; the figures then measure the actor's approach, not a grasp decision of its own), or the
learned grasp predictor (SPEC §3: :class:`hoi_agents.grasp_predictor.GraspPredictor`, or the path
of its run), which fires when its probability exceeds its threshold (its run's, SPEC 0.9, or the one
a policy file was exported with: the bundled file's is 0.3, chosen on held-out scenes).

Policy files (:func:`export_actor_policy`) hold a checkpoint's config, actor and training figures
only (a few MB less than the checkpoint, no replay buffer), and optionally a grasp predictor; the bundled one, ``BUNDLED``, lives in
``hoi_agents/policies`` (:func:`bundled_actor_path`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import torch

from hoi_agents import checkpoint
from hoi_agents.config import from_dict
from hoi_agents.grasp_predictor import GraspPredictor, load_grasp_predictor, predictor_from_state, read_predictor_state
from hoi_agents.handover_config import BCConfig, TD3BCConfig
from hoi_agents.handover_models import ACTION, make_actor, observation_td
from hoi_gym import checks
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.experts import ExpertConfig, HandoverExpert

EXPERT_GRASP = "expert"
OWN_GRASP = "own"  # a policy file's own predictor, else the expert's decision
BUNDLED = "handover_s0.pt"  # the shipped actor (a BC warm start on the s0 train scenes) with its grasp predictor
OWN_PREDICTOR = "grasp_predictor"  # a policy file's entry holding its predictor (predictor_state's dict)
WARM_START = "bc"  # the "algo" entry of a warm start's checkpoint (hoi_agents.handover_bc writes it)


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
    by stage 1's collector, for its labels). ``run``: what trained the actor, as its table rows begin
    (``variant_label`` included); ``iteration``: its training iteration, if known."""

    def __init__(self, actor, points: int, expert: HandoverExpert | None = None,
                 grasp: str | Path | GraspPredictor = EXPERT_GRASP, run: str = "td3bc stage 1",
                 iteration: int | None = None):
        self.actor, self.points = actor, points
        self.expert = expert or HandoverExpert()
        self.predictor = grasp_decision(grasp)
        self.run, self.iteration = run, iteration
        self.meta: dict = {}  # training figures (load_actor_policy's)
        self.env_kwargs: dict = {}  # the HandoverEnv settings it was trained with that its benchmark keeps

    @property
    def decision(self) -> str:
        """Who decides the grasp, as the tables name it."""
        return "expert grasp" if self.predictor is None else f"predicted grasp, threshold {self.predictor.threshold:g}"

    @property
    def name(self) -> str:
        """The policy as the tables name it: its run, its grasp decision now, its iteration."""
        return f"{self.run} ({self.decision})" + ("" if self.iteration is None else f", iteration {self.iteration}")

    @torch.no_grad()
    def action(self, obs: dict) -> np.ndarray:
        """The actor's action (6,) float32 in [-1, 1] for an env observation."""
        return self.actor(observation_td(obs, self.points))[ACTION].numpy()

    def reset(self, env: HandoverEnv) -> None:
        self.expert.reset(env)

    def grasp(self, obs: dict, env: HandoverEnv) -> bool:
        """Whether to run the grasp phase now: the predictor's decision, or the expert's (asked once a step)."""
        if self.predictor is not None:
            return self.predictor.fires(obs)
        return self.expert.act(obs, env, drives=False)[1]

    def act(self, obs: dict, env: HandoverEnv) -> tuple[np.ndarray, bool]:
        return self.action(obs), self.grasp(obs, env)


def run_expert(cfg: TD3BCConfig | BCConfig) -> HandoverExpert:
    """The expert of a run: its teacher and grasp decision, hand-aware unless ``stage1.expert_hand_aware``
    is false."""
    return HandoverExpert(ExpertConfig(hand_aware=cfg.stage1.expert_hand_aware))


def bundled_actor_path() -> Path:
    """The shipped handover actor (:data:`BUNDLED`; FileNotFoundError if the install lacks it)."""
    path = Path(str(resources.files("hoi_agents.policies") / BUNDLED))
    if not path.is_file():
        raise FileNotFoundError(f"bundled handover policy {BUNDLED} is missing from {path.parent}")
    return path


def _actor_state(path: str | Path) -> dict:
    """A TD3 + BC checkpoint, a warm start's (``--algo bc``) or a policy file (ValueError: another kind
    of checkpoint)."""
    state = checkpoint.load(path)
    warm_start = state.get("algo") == WARM_START and "optim" in state
    if "actor" not in state or not (warm_start or "learner" in state or "meta" in state):
        raise ValueError(f"{path} is neither a TD3 + BC handover checkpoint (hoi train handover --algo td3bc or bc) nor "
                         "a policy file exported from one")
    return state


def actor_config(state: dict) -> TD3BCConfig | BCConfig:
    """The run config of an actor checkpoint or policy file: a warm start's or a TD3 + BC run's (its
    ``net`` and ``proprio`` build the actor)."""
    return from_dict(BCConfig if state.get("algo") == WARM_START else TD3BCConfig, state["config"])


def export_actor_policy(checkpoint_path: str | Path, out: str | Path, meta: dict | None = None,
                        predictor: str | Path | None = None, threshold: float | None = None) -> Path:
    """Write the policy part of a TD3 + BC checkpoint (config, actor, iteration, frames, ``meta``) to
    ``out``, a file :func:`load_actor_policy` loads; with ``predictor`` (a grasp-predictor run or
    checkpoint), its weights and config too, the file's own grasp decision (``grasp="own"``), firing
    above ``threshold`` (default: the predictor run's); returns ``out``. ValueError before writing
    anything for a ``threshold`` outside [0, 1] or without ``predictor``."""
    if threshold is not None:
        if predictor is None:
            raise ValueError("threshold is the predictor's: pass predictor= too")
        checks.check_in_range("threshold", threshold, 0.0, 1.0)
    state = _actor_state(checkpoint_path)
    keep = {k: state[k] for k in ("config", "actor", "iteration", "frames", "algo") if k in state}
    if predictor is not None:
        keep[OWN_PREDICTOR] = read_predictor_state(predictor)
        if threshold is not None:
            keep[OWN_PREDICTOR]["config"] = {**keep[OWN_PREDICTOR]["config"], "threshold": float(threshold)}
    return checkpoint.save_atomic({**keep, "meta": {**state.get("meta", {}), **(meta or {})}}, out)


def variant_label(cfg: TD3BCConfig | BCConfig) -> str:
    """What sets a run's agent apart from SPEC's, for its table rows: ``", without hand points"`` and / or
    ``", hand-unaware expert"`` (its teacher), ``", without standoff"``; empty for SPEC's agent."""
    tags = [("without hand points", not cfg.net.hand_points), ("hand-unaware expert", not cfg.stage1.expert_hand_aware),
            ("without standoff", cfg.env.grasp_standoff == 0)]
    return "".join(f", {tag}" for tag, on in tags if on)


def run_label(cfg: TD3BCConfig | BCConfig) -> str:
    """What trained a run's actor, as its table rows begin: ``td3bc stage N`` or ``bc warm start``,
    then its :func:`variant_label`."""
    return (f"td3bc stage {cfg.stage}" if isinstance(cfg, TD3BCConfig) else "bc warm start") + variant_label(cfg)


def load_actor_policy(path: str | Path | None = None, grasp: str | Path | GraspPredictor = OWN_GRASP) -> ActorPolicy:
    """The actor of a ``hoi train handover --algo td3bc`` checkpoint or exported policy file (None:
    the bundled one) as an :class:`ActorPolicy` with the grasp decision ``grasp`` (module docstring)
    (FileNotFoundError / ValueError: no such file, or not a TD3 + BC one; the same for a
    grasp-predictor path). ``policy.meta``: the file's training figures (iteration, frames, and an
    exported file's ``meta``); ``policy.env_kwargs``: the env settings of its training its benchmark keeps."""
    state = _actor_state(bundled_actor_path() if path is None else path)
    if isinstance(grasp, str) and grasp == OWN_GRASP:
        grasp = predictor_from_state(state[OWN_PREDICTOR]) if OWN_PREDICTOR in state else EXPERT_GRASP
    predictor = grasp_decision(grasp)  # before building the actor
    cfg = actor_config(state)
    actor = make_actor(cfg.proprio, cfg.net)
    actor.load_state_dict(state["actor"])
    policy = ActorPolicy(actor, cfg.net.points, expert=run_expert(cfg), grasp=predictor or EXPERT_GRASP,
                         run=run_label(cfg), iteration=state["iteration"])
    policy.meta = {"iteration": state["iteration"], "frames": state["frames"], **state.get("meta", {})}
    policy.env_kwargs = {"grasp_standoff": cfg.env.grasp_standoff}
    return policy
