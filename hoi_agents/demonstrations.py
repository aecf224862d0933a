"""Demonstrations for PPO's DAPG-style behaviour-cloning term (``PPOConfig.demos``; issue 13's
candidate recipes, not the thesis'): the scripted approach+close controller's episodes that hold,
run through the D-Grasp evaluation protocol in the policy's own env settings, as the (observation,
action) pairs of every step. The learner adds ``bc_weight · bc_decay^k · mean (μ(s) - a)²`` over a
minibatch of them to each PPO step of iteration k (:func:`bc_weight`), pulling its mean action (what
the evaluation runs) toward the controller's, in the spirit of Rajeswaran et al. 2018's DAPG (which
weights a log-likelihood by the advantage; here the plain squared error on the mean)."""

from __future__ import annotations

import dataclasses
import hashlib
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_agents.checkpoint import save_arrays_atomic
from hoi_gym.approach_close import ApproachClosePolicy
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.evaluation import run_episode
from hoi_gym.grasps import GraspReference

FILE = "demonstrations.npz"  # in the run folder: a resumed run trains on the same pairs
FIRST_SEED = 1_000_000  # the demonstrations' reset seeds start here, clear of the evaluation's (0, 1, ...)
DAGGER_FILE = "dagger.npz"  # the run's DAgger rounds' states (``PPOConfig.demo_dagger``), for its resumes


class _Recorder:
    """A policy that acts as ``act`` and keeps each step's observation and the action ``label``
    takes on it (``label`` is called every step, so a stateful controller follows the episode)."""

    def __init__(self, act, label):
        self.act, self.label, self.obs, self.actions = act, label, [], []

    def __call__(self, env, obs: np.ndarray) -> np.ndarray:
        labelled = self.label(env, obs)
        self.obs.append(np.asarray(obs, np.float32))
        self.actions.append(np.asarray(labelled, np.float32))
        return labelled if self.act is self.label else self.act(env, obs)


def _labelled_episodes(act, references: list[GraspReference], seeds: int, env_kwargs: dict, first_seed: int,
                       held_only: bool, desc: str) -> dict[str, np.ndarray]:
    """Episodes of ``act`` (None: the scripted controller itself) on every reference ``seeds`` times
    (episode k = r · n + i on reference i, seeded ``first_seed + k``) through the evaluation protocol
    in ``DGraspMotionEnv(**env_kwargs)``, every step labelled with the scripted controller's action;
    ``held_only``: only the episodes that hold. ``obs`` (N, obs_dim), ``action`` (N, 51) float32,
    ``episodes`` and ``held`` (counts)."""
    env = DGraspMotionEnv(side=references[0].side, references=list(references), **env_kwargs)
    obs, actions, held, n = [], [], 0, len(references)
    try:
        for k in tqdm(range(seeds * n), desc=desc, leave=False):
            expert = ApproachClosePolicy()
            recorder = _Recorder(expert if act is None else act, expert)
            success = run_episode(env, recorder, references[k % n], False, first_seed + k)["success"] == 1.0
            held += success
            if success or not held_only:
                obs += recorder.obs
                actions += recorder.actions
    finally:
        env.close()
    if not obs:
        raise ValueError(f"ppo.demos 'scripted': the controller held none of {seeds} x {n} episodes "
                         "on these references, so there is nothing to imitate; use ppo.demos none")
    return {"obs": np.stack(obs), "action": np.stack(actions), "episodes": np.array(seeds * n), "held": np.array(held)}


def scripted_demonstrations(references: list[GraspReference], seeds: int, env_kwargs: dict) -> dict[str, np.ndarray]:
    """The held episodes of :class:`ApproachClosePolicy` on every reference ``seeds`` times (repeat r
    of reference i seeded FIRST_SEED + r · n + i: other reset noise than the evaluation's), in
    ``DGraspMotionEnv(**env_kwargs)``
    (the policy's settings, ``DGraspTask.policy_kwargs``). Returns ``obs`` (N, obs_dim) float32,
    ``action`` (N, 51) float32 (every step of the held episodes), ``episodes`` and ``held`` (counts)."""
    return _labelled_episodes(None, references, seeds, env_kwargs, FIRST_SEED, True, "scripted demonstrations")


def dagger_states(policy, references: list[GraspReference], seeds: int, env_kwargs: dict,
                  round_: int) -> dict[str, np.ndarray]:
    """One DAgger round (Ross et al. 2011): every step of ``policy``'s episodes (``policy(env, obs)``,
    held or not) on every reference ``seeds`` times, labelled with the action the scripted controller
    takes there; round r >= 1 seeds its episodes after the demonstrations' and earlier rounds' (from
    FIRST_SEED).
    Arrays as :func:`scripted_demonstrations` (``held``: the policy's held episodes)."""
    first = FIRST_SEED + round_ * seeds * len(references)
    return _labelled_episodes(policy, references, seeds, env_kwargs, first, False, f"DAgger round {round_}")


def source_key(references: list[GraspReference], seeds: int, env_kwargs: dict) -> str:
    """A digest of what :func:`scripted_demonstrations` makes its pairs from: every field of every
    reference, the seeds (and FIRST_SEED), the env settings."""
    h = hashlib.sha256(repr((FIRST_SEED, seeds, sorted(env_kwargs.items()))).encode())
    for r in references:
        for f in dataclasses.fields(r):
            value = getattr(r, f.name)
            part = np.ascontiguousarray(value).tobytes() if isinstance(value, np.ndarray) else repr(value).encode()
            h.update(f"{f.name}:{len(part)}:".encode() + part)
    return h.hexdigest()


def load_or_make(run_dir: Path, references: list[GraspReference], seeds: int, env_kwargs: dict,
                 resume: bool) -> dict[str, np.ndarray]:
    """The run's demonstrations (arrays as :func:`scripted_demonstrations`, plus ``seconds``: how long
    they took to make, when recorded): ``run_dir/demonstrations.npz`` if it was made from the same
    references, seeds and env settings (:func:`source_key`: a resumed run, or a new run in a folder
    holding a copy), else :func:`scripted_demonstrations`, saved there atomically with its key.
    ``resume``: a file made from other sources is an error (ValueError), not remade."""
    path, key = Path(run_dir) / FILE, source_key(references, seeds, env_kwargs)
    if path.exists():
        with np.load(path) as f:
            if "key" in f and str(f["key"]) == key:
                return {k: f[k] for k in f if k != "key"}
        if resume:
            raise ValueError(f"{path} was made from other references, seeds or env settings than this run's; "
                             "resuming on other demonstrations would not continue the run")
    start = time.perf_counter()
    demos = scripted_demonstrations(references, seeds, env_kwargs)
    demos["seconds"] = np.array(time.perf_counter() - start)  # their cost, counted by every run that uses them
    save_arrays_atomic({**demos, "key": np.array(key)}, path)
    return demos


def bc_weight(weight: float, decay: float, iteration: int) -> float:
    """The BC term's weight at (0-based) ``iteration``: ``weight · decay^iteration``."""
    return weight * decay ** iteration
