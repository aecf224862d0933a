"""Trained policies as plain callables: load a training checkpoint (or an exported policy file),
act deterministically (PPO: the Gaussian mean; TD3: the actor's action), plug into ``hoi_gym.evaluation`` and the demo.

A checkpoint names its algorithm (``state["algorithm"]``: "ppo" or "td3"; PPO's saved before they
did have none; "mappo": an ArtiGrasp run, a one-hand one acts here as it is, a stage-3 one's hands
through ``hoi_agents.artigrasp_policy``). Policy files hold the algorithm, the config, the observation normalizer and the actor only (a few hundred kB);
``export_policy`` writes one from a training checkpoint, ``save_run`` a run's policy file with its record. The bundled right-hand YCB policy lives in
``hoi_agents/policies`` (``bundled_policy_path()``).
"""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from hoi_agents import checkpoint
from hoi_agents.artigrasp_config import ArtiGraspRun
from hoi_agents.config import TD3RunConfig, TrainConfig, from_dict
from hoi_agents.models import ACTION, OBS, collection_policy, make_agent, make_td3_agent
from hoi_agents.run_folder import CHECKPOINT, CONFIG, POLICY, PROGRESS

BUNDLED = "dgrasp_right_ycb.pt"
PPO_CONFIGS = {"ppo": TrainConfig, "mappo": ArtiGraspRun}  # the run config of each PPO-trained algorithm's checkpoints


def bundled_policy_path() -> Path:
    """The shipped right-hand grasping policy (trained on the bundled YCB-proxy train references)."""
    path = Path(str(resources.files("hoi_agents.policies") / BUNDLED))
    if not path.is_file():
        raise FileNotFoundError(f"bundled policy {BUNDLED} is missing from {path.parent}")
    return path


class TrainedPolicy:
    """``policy(env, obs) -> action`` (51,) float32, the mean action of a trained actor.

    ``task``: the registry task it was trained on; ``algorithm``: "ppo", "td3" or "mappo"; ``config``: the
    run config it was trained with (TrainConfig, TD3RunConfig, ArtiGraspRun); ``meta``: training figures (frames,
    wall-clock); ``iteration``: its training iterations. ``state``: a checkpoint as ``checkpoint.load`` returns it."""

    def __init__(self, state: dict):
        self.task: str = state["task"]
        self.algorithm: str = state.get("algorithm", "ppo")
        self.meta: dict = state.get("meta", {})
        self.iteration: int = int(state.get("iteration", 0))  # training iterations behind it (0: a warm start alone)
        self.obs_dim, self.act_dim = int(state["obs_dim"]), int(state["act_dim"])
        if self.algorithm == "td3":
            self.config: TrainConfig | TD3RunConfig | ArtiGraspRun = from_dict(TD3RunConfig, state["config"])
            bounds = torch.zeros(self.act_dim)  # the actor's own bounds come with its state
            norm, actor, _ = make_td3_agent(self.obs_dim, bounds, bounds, self.config.td3)
            self._out = ACTION
        elif self.algorithm in PPO_CONFIGS:
            if state["norm"]["module.mean"].ndim > 1:
                raise ValueError("a checkpoint of several agents (an ArtiGrasp stage-3 run): "
                                 "hoi_agents.artigrasp_policy.hand_policies gives each hand's policy")
            self.config = from_dict(PPO_CONFIGS[self.algorithm], state["config"])
            norm, actor, _ = make_agent(self.obs_dim, self.act_dim, self.config.ppo)
            self._out = "loc"
        else:
            raise ValueError(f"a policy of algorithm {self.algorithm!r}: only ppo, mappo and td3 policies act here")
        norm.load_state_dict(state["norm"])
        actor.load_state_dict(state["actor"])
        self._module = collection_policy(norm, actor).eval()

    @property
    def warm_start_only(self) -> bool:
        """Whether it is a PPO run's warm start alone: iteration 0, fitted to demonstrations (``ppo.demos``)."""
        ppo = getattr(self.config, "ppo", None)
        return self.iteration == 0 and ppo is not None and ppo.demos != "none" and ppo.bc_pretrain > 0

    @property
    def env_kwargs(self) -> dict:
        """The env kwargs the policy was trained with that evaluation must match (what it observes,
        how its actions act, the physics: ``DGraspConfig.policy_kwargs``, ``ArtiGraspTask.policy_kwargs``)."""
        return self.config.env.policy_kwargs()

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """obs (obs_dim,) or (N, obs_dim) → deterministic action(s), float32."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        if x.shape[-1] != self.obs_dim:
            raise ValueError(f"observation has {x.shape[-1]} features, the policy expects {self.obs_dim} "
                             f"(trained on {self.task} with {self.env_kwargs})")
        td = self._module(TensorDict({OBS: x}, x.shape[:-1]))
        return td[self._out].numpy()

    def __call__(self, env, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)


def load_policy(path: str | Path | None = None) -> TrainedPolicy:
    """A policy from a training checkpoint or an exported policy file; None: the bundled one."""
    return TrainedPolicy(checkpoint.load(bundled_policy_path() if path is None else path))


def export_policy(checkpoint_path: str | Path, out: str | Path, meta: dict | None = None) -> Path:
    """Write the policy part of a training checkpoint (task, algorithm, config, normalizer, actor, dims,
    ``meta``)."""
    state = checkpoint.load(checkpoint_path)
    keep = {k: state[k] for k in ("task", "config", "norm", "actor", "obs_dim", "act_dim", "iteration", "frames")}
    if "warm_start_s" in state:  # a warm start's cost, for run_folder.training_cost of a saved run
        keep["warm_start_s"] = state["warm_start_s"]
    return checkpoint.save_atomic({**keep, "algorithm": state.get("algorithm", "ppo"), "meta": meta or {}}, out)


def save_run(run_dir: str | Path, out: str | Path) -> Path:
    """Keep a trained run small enough for git in folder ``out``: its policy (:func:`export_policy` of the
    checkpoint, as ``run_folder.POLICY``) with the run's progress.csv (and config.json, if the CLI wrote
    one), so that ``load_policy`` runs it and ``run_folder.training_cost(out, state)`` gives its cost.
    Returns ``out``; FileNotFoundError naming what ``run_dir`` lacks, or FileExistsError for an ``out``
    holding another training run (its checkpoint would shadow the saved policy), before anything is
    written. A file of ``out`` the run lacks is removed (it told of another run)."""
    run_dir, out = Path(run_dir), Path(out)
    if not (run_dir / CHECKPOINT).is_file():
        raise FileNotFoundError(f"{run_dir / CHECKPOINT} is missing: nothing saved to {out}")
    same = out.resolve() == run_dir.resolve()
    if (out / CHECKPOINT).exists() and not same:
        raise FileExistsError(f"{out} holds a training run ({CHECKPOINT}): save {run_dir} to another folder")
    state = checkpoint.load(run_dir / CHECKPOINT)
    if state["iteration"] > 0 and not (run_dir / PROGRESS).is_file():
        raise FileNotFoundError(f"{run_dir / PROGRESS} is missing (the run's {state['iteration']} iterations' cost): "
                                f"nothing saved to {out}")
    out.mkdir(parents=True, exist_ok=True)
    for name in (CONFIG, PROGRESS):
        if same:
            continue
        if (run_dir / name).is_file():
            shutil.copy2(run_dir / name, out / name)
        else:
            (out / name).unlink(missing_ok=True)
    export_policy(run_dir / CHECKPOINT, out / POLICY, {"run_dir": str(run_dir)})
    return out
