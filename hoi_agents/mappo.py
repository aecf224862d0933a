"""ArtiGrasp's curriculum (SPEC §2) trained with PPO (``hoi train artigrasp --stage 1|2|3``).

Stages 1 and 2: one hand (right, then left) on ``HOI/ArtiGraspHand-v0`` (fixed base; half the
episodes articulation, half grasp references), D-Grasp's PPO as it is (``hoi_agents.ppo``: the
agent, loss, GAE, adaptive-KL schedule, collectors, seeding).
Stage 3: both hands on ``artigrasp_v0.parallel_env`` (free base) through TorchRL's
``PettingZooWrapper``, both agents in one group (:data:`~hoi_agents.envs.GROUP`, keys ``("hands",
"observation")`` (..., 2, 276), ``("hands", "action")``, per-agent rewards and dones), multi-agent
PPO: independent actors (``MultiAgentMLP``, ``share_params=False``, each hand its own normalizer
statistics and std), each hand's critic on both observations (``critic`` 'central', MAPPO: the
env's ``state()``) or on its own ('local', IPPO); ``ClipPPOLoss`` and ``GAE`` on the group's keys,
each hand's advantages normalized on their own. With ``init_right`` / ``init_left`` (the stage-1
and stage-2 runs) each hand's actor and normalizer start as its stage run's (checked: the stage,
the network and action scaling must be this run's); the critics start fresh (stage 3's free base
changes the returns).

Each iteration logs, besides PPO's figures, the batch's episode outcomes: ``success`` (the share
of episodes whose last step has ``info["is_success"]``: |ω̄ − ω| < 0.5 rad when articulating, the
D-Grasp contact criterion when grasping) and ``angle_error`` (mean |ω̄ − ω| [rad] at the last
step of the articulation episodes, ω̄ > 0); stage 3 also per hand (``success_left_hand``, ...);
and every ``eval_every`` iterations ``eval_success``, the deterministic policy's on a held-out slice
of the test split (:mod:`hoi_agents.artigrasp_success`).
Stages 1–2 may start from a behaviour-cloning warm start and keep its BC term (``ppo.demos``
'scripted', as D-Grasp's: :class:`~hoi_agents.demonstrations.HandEpisodes`).
Run folder, checkpoints, exact resume and Ctrl-C as D-Grasp's PPO (``RunFolder``).
"""

from __future__ import annotations

import functools
from pathlib import Path

import torch
from tensordict import TensorDict

from hoi_agents import checkpoint, demonstrations
from hoi_agents.artigrasp_config import STAGE_HANDS, ArtiGraspRun
from hoi_agents.config import differences, from_dict
from hoi_agents.envs import GROUP, make_parallel_env, make_vector_env, serial_env
from hoi_agents.models import OBS, OBS_NORM, copy_into_agent, make_agent, make_group_agent
from hoi_agents.ppo import PPOTrainer, episode_stats
from hoi_agents.run_folder import policy_path
from hoi_gym.envs.artigrasp_hand import stage_references

AGENTS = ("left_hand", "right_hand")  # the parallel env's agents, in its (and the group's) order
INFO_KEYS = ("is_success", "angle", "target_angle")  # the envs' info entries the outcomes are read from
INITS = {"init_right": 1, "init_left": 2}  # stage 3's start: the stage whose run each field names
# what stage 3 keeps from a stage run: a run that differs in these acts otherwise on the same observation
# (with wrist guidance a wrist action is a residual on the guided target, without it the wrist's own)
KEPT = ("ppo.hidden", "ppo.min_std", "ppo.obs_clip", "env.action_bound", "env.action_scale",
        "env.wrist_guidance")


def load_run(path: str | Path, label: str, stage: int, purpose: str) -> dict:
    """The checkpoint of the ArtiGrasp stage-``stage`` run at ``path`` (its folder, a saved run's
    folder (``policy.save_run``), checkpoint or exported policy file); ValueError starting with
    ``label`` when it is missing, not an ArtiGrasp run, or a run of another stage (then saying
    ``purpose``: what is asked for)."""
    path = Path(path)
    try:
        state = checkpoint.load(policy_path(path))
    except (FileNotFoundError, ValueError) as exc:
        raise ValueError(f"{label}: {exc}") from None
    if state["task"] != "artigrasp" or state.get("algorithm") != "mappo":
        raise ValueError(f"{label}: {path} is not an ArtiGrasp run (hoi train artigrasp --stage {stage}) but a "
                         f"checkpoint of task {state['task']!r}")
    run = from_dict(ArtiGraspRun, state["config"])
    if run.stage != stage:
        raise ValueError(f"{label}: {path} is a stage-{run.stage} run ({STAGE_HANDS.get(run.stage, 'both hands')}); "
                         f"{purpose}")
    return state


def stage_checkpoint(cfg: ArtiGraspRun, name: str) -> dict:
    """The checkpoint of the stage run ``getattr(cfg, name)`` (``name`` in :data:`INITS`; its
    folder, a saved run's folder or its checkpoint file); ValueError naming ``name`` when it is
    missing, not an ArtiGrasp run, a run of another stage (hand), or one whose :data:`KEPT`
    settings are not ``cfg``'s."""
    path, stage = Path(getattr(cfg, name)), INITS[name]
    label = f"{name} (--{name.replace('_', '-')})"
    state = load_run(path, label, stage, f"the {STAGE_HANDS[stage]} starts from a stage-{stage} run")
    run = from_dict(ArtiGraspRun, state["config"])
    changed = [(n, a, b) for n, a, b in differences(run, cfg) if n in KEPT]
    if changed:
        raise ValueError(f"{label}: stage 3 keeps the stage run's actor, but "
                         + ", ".join(f"{n} is {a!r} in {path}, {b!r} asked" for n, a, b in changed))
    return state


class MAPPOTrainer(PPOTrainer):
    """PPOTrainer on ArtiGrasp's stage ``cfg.stage`` (module docstring); ``train()``, ``resume``,
    ``close()`` as PPOTrainer's. Stage 3 with ``init_right`` / ``init_left``: both stage runs are
    read and checked before anything else starts (ValueError naming the field), and only for a new
    run (a resumed one has its weights)."""

    CONFIG = ArtiGraspRun
    RESUMABLE = ("iterations", "checkpoint_every", "eval_every", "eval_references", "eval_seeds")  # fields a
    # resumed run may change

    def __init__(self, cfg: ArtiGraspRun, run_dir: str | Path, resume: bool = False):
        cfg.validate()
        if cfg.eval_every and cfg.stage in STAGE_HANDS:  # the slice exists before any training
            from hoi_agents.artigrasp_success import stage_slice

            stage_slice(cfg.env, cfg.stage, cfg.eval_references)
        self.GROUP = GROUP if cfg.stage == 3 else None
        inits = {name: stage_checkpoint(cfg, name) for name in INITS if getattr(cfg, name) and not resume}
        super().__init__(cfg, run_dir, resume)
        for name, state in inits.items():
            self._start_hand(name, state)

    def _start_hand(self, name: str, state: dict) -> None:
        """The hand of stage run ``state`` (field ``name``) takes its actor and normalizer."""
        if (state["obs_dim"], state["act_dim"]) != (self.obs_dim, self.act_dim):
            raise ValueError(f"{name}: the stage run observes {state['obs_dim']} and acts on {state['act_dim']} "
                             f"features, stage 3's hands {self.obs_dim} and {self.act_dim}")
        run = from_dict(ArtiGraspRun, state["config"])
        norm, actor, _ = make_agent(self.obs_dim, self.act_dim, run.ppo)
        norm.load_state_dict(state["norm"])
        actor.load_state_dict(state["actor"])
        copy_into_agent(self.norm, self.actor, AGENTS.index(STAGE_HANDS[run.stage]), norm, actor)

    def _demo_episodes(self) -> demonstrations.HandEpisodes:
        """Stages 1–2's demonstration episodes: the stage env's own (its references of both kinds,
        its target angles, the run's env settings) under the D-Grasp-adapted controller."""
        env, stage = self.cfg.env, self.cfg.stage
        kwargs = {"stage": stage, **env.env_options()}
        return demonstrations.HandEpisodes(stage_references(**kwargs), kwargs)

    # ------------------------------------------------------------------ the stage's envs and agent

    def _env_source(self):
        if self.cfg.stage == 3:
            hands = functools.partial(serial_env, functools.partial(make_parallel_env, info_keys=INFO_KEYS))
            return self.cfg.env, hands, (GROUP, OBS), (GROUP, "reward")
        hand = functools.partial(make_vector_env, info_keys=INFO_KEYS)
        return self.cfg.env.hand_env(self.cfg.stage), hand, OBS, "reward"

    def _make_agent(self):
        if self.cfg.stage == 3:
            return make_group_agent(GROUP, len(AGENTS), self.obs_dim, self.act_dim, self.cfg.ppo,
                                    central_critic=self.cfg.critic == "central")
        return super()._make_agent()

    backend = "local"  # local collectors only (no Ray backend)

    def state_dict(self) -> dict:
        return {**super().state_dict(), "algorithm": "mappo"}

    # ------------------------------------------------------------------ the row

    def _batch_stats(self, data: TensorDict) -> dict:
        """PPO's episode figures and the outcomes (module docstring)."""
        done = data["next", "done"].squeeze(-1)
        if self.GROUP is None:
            info = data["next"][done]
            return {**episode_stats(data), **outcomes(info["is_success"], info["angle"], info["target_angle"])}
        info = data["next", GROUP, "info"][done]  # (episodes, agents)
        row = {**episode_stats(data, GROUP), **outcomes(info["is_success"], info["angle"], info["target_angle"])}
        for i, agent in enumerate(AGENTS):
            row[f"episode_return_{agent}"] = _mean(data["next", GROUP, "episode_reward"][done][:, i])
            row |= {f"{k}_{agent}": v for k, v in outcomes(info["is_success"][:, i], info["angle"][:, i],
                                                           info["target_angle"][:, i]).items()}
        return row

    def _eval_due(self) -> bool:
        """Whether this iteration evaluates (every ``eval_every``, and the last)."""
        every = self.cfg.eval_every
        return every > 0 and (self.iteration % every == 0 or self.iteration == self.cfg.iterations)

    def evaluate_success(self) -> float:
        """The current policy's success on the held-out slice (:mod:`hoi_agents.artigrasp_success`)."""
        from hoi_agents.artigrasp_success import parallel_success, stage_success

        cfg, state = self.cfg, self.state_dict()
        if cfg.stage == 3:
            return parallel_success(cfg.env, state, cfg.eval_references, cfg.eval_seeds)
        return stage_success(cfg.env, cfg.stage, state, cfg.eval_references, cfg.eval_seeds)

    def _std(self) -> float:
        """Mean policy std over the action dims (and the hands)."""
        if self.GROUP is None:
            return super()._std()
        with torch.no_grad():
            probe = TensorDict({(GROUP, OBS_NORM): torch.zeros(1, len(AGENTS), self.obs_dim)}, [1])
            return float(self.actor(probe)[GROUP, "scale"].mean())

    def train(self, progress: bool = True) -> list[dict]:
        return self.iterate(f"ArtiGrasp stage {self.cfg.stage} PPO iterations", progress,
                            lambda row: {"ret": f"{row['episode_return']:.1f}", "suc": f"{row['success']:.2f}",
                                         "fps": f"{row['fps']:.0f}"})


def outcomes(success: torch.Tensor, angle: torch.Tensor, target: torch.Tensor) -> dict:
    """Episode outcomes from the last steps' info (any equal shapes): the success share and the mean
    |ω̄ − ω| [rad] over the articulation episodes (ω̄ > 0; NaN if none, or if each blew up)."""
    articulating = target > 0
    return {"success": _mean(success), "angle_error": _mean((target - angle).abs()[articulating])}


def _mean(x: torch.Tensor) -> float:
    """The mean of the finite entries (NaN if none)."""
    x = x.float()
    x = x[torch.isfinite(x)]
    return float(x.mean()) if x.numel() else float("nan")
