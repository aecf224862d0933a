"""Demonstrations for PPO's DAPG-style behaviour-cloning term (``PPOConfig.demos``; issue 13's
candidate recipes, not the thesis'): a scripted controller's episodes that succeed, in the policy's
own env settings, as the (observation, action) pairs of every step. D-Grasp
(:class:`DGraspEpisodes`): the approach+close controller through the D-Grasp evaluation protocol;
ArtiGrasp's one-hand stages (:class:`HandEpisodes`, issue 16): the D-Grasp-adapted controller
through the stage env's own episodes; both through one code path (:func:`load_or_make`). The
learner adds ``bc_weight · bc_decay^k · mean (μ(s) - a)²`` over a minibatch of them to each PPO
step of iteration k (:func:`bc_weight`), pulling its mean action (what the evaluation runs) toward
the controller's, in the spirit of Rajeswaran et al. 2018's DAPG (which weights a log-likelihood by
the advantage; here the plain squared error on the mean)."""

from __future__ import annotations

import dataclasses
import hashlib
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_agents.checkpoint import save_arrays_atomic
from hoi_gym.approach_close import ApproachClosePolicy
from hoi_gym.artigrasp_controllers import DGraspAdaptedController, HandView
from hoi_gym.artigrasp_evaluation import ARTICULATION_GRASP_STEPS
from hoi_gym.envs.artigrasp_hand import ArtiGraspHandEnv
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.evaluation import run_episode
from hoi_gym.grasps import GraspReference
from hoi_gym.tasks import dgrasp

FILE = "demonstrations.npz"  # in the run folder: a resumed run trains on the same pairs
FIRST_SEED = 1_000_000  # the demonstrations' reset seeds start here, clear of the evaluation's (0, 1, ...)
DAGGER_FILE = "dagger.npz"  # the run's DAgger rounds' states (``PPOConfig.demo_dagger``), for its resumes


class _Recorder:
    """A policy that acts as ``act`` and keeps each step's observation and the action ``label``
    takes on it (``label`` is called every step, so a stateful controller follows the episode)."""

    def __init__(self, act, label):
        self.act, self.label, self.obs, self.actions = act, label, [], []

    def __call__(self, episode, obs: np.ndarray) -> np.ndarray:
        labelled = self.label(episode, obs)
        self.obs.append(np.asarray(obs, np.float32))
        self.actions.append(np.asarray(labelled, np.float32))
        return labelled if self.act is self.label else self.act(episode, obs)


@dataclass(frozen=True)
class DGraspEpisodes:
    """D-Grasp's demonstration episodes: the evaluation protocol's (:func:`hoi_gym.evaluation.run_episode`)
    in ``DGraspMotionEnv(**env_kwargs)`` (the policy's settings, ``DGraspTask.policy_kwargs``) on
    ``references``, labelled by :class:`ApproachClosePolicy` (``policy(env, obs)``); success: the
    episode holds."""

    references: list[GraspReference]
    env_kwargs: dict
    expert = ApproachClosePolicy  # a fresh one labels each episode

    def make_env(self) -> DGraspMotionEnv:
        return DGraspMotionEnv(side=self.references[0].side, references=list(self.references), **self.env_kwargs)

    def run(self, env: DGraspMotionEnv, policy, reference: GraspReference, seed: int) -> bool:
        """One episode of ``policy`` on ``reference`` from reset ``seed``; whether it held."""
        return run_episode(env, policy, reference, False, seed)["success"] == 1.0


@dataclass(frozen=True)
class HandEpisodes:
    """ArtiGrasp's demonstration episodes (curriculum stages 1–2): whole episodes of the run's
    one-hand env ``ArtiGraspHandEnv(**env_kwargs)`` (``stage`` and the ArtiGraspConfig fields) on
    each of ``references`` (its kind's role; ω̄ drawn by the env from the reset seed, as training
    draws it), labelled by :class:`DGraspAdaptedController` through a :class:`HandView` of the env's
    hand (``policy(hand, obs)``, the grasp phase :data:`ARTICULATION_GRASP_STEPS`); success: the
    last step's ``info["is_success"]`` (articulating: |ω̄ − ω| < 0.5 rad; grasping: D-Grasp's
    contact criterion), no blow-up."""

    references: list[GraspReference]
    env_kwargs: dict
    expert = DGraspAdaptedController

    def __post_init__(self) -> None:
        if "episode_steps" in self.env_kwargs and self.env_kwargs["episode_steps"] is None:
            raise ValueError("HandEpisodes: episode_steps None: the env's episodes would never end")

    def make_env(self) -> ArtiGraspHandEnv:
        return ArtiGraspHandEnv(references=list(self.references), **self.env_kwargs)

    def run(self, env: ArtiGraspHandEnv, policy, reference: GraspReference, seed: int) -> bool:
        """One episode of ``policy`` on ``reference`` from reset ``seed`` to the env's truncation;
        whether it succeeded."""
        obs, _ = env.reset(seed=seed, options={"reference": reference})
        hand = HandView(env, env.agent, ARTICULATION_GRASP_STEPS)
        truncated = False
        while not truncated:
            obs, _, _, truncated, info = env.step(policy(hand, obs))
        return bool(info["is_success"]) and not info["sim_unstable"]


Episodes = DGraspEpisodes | HandEpisodes  # a task's demonstrations: references, env_kwargs, expert, make_env, run


def _labelled_episodes(act, episodes: Episodes, seeds: int, first_seed: int, held_only: bool,
                       desc: str) -> dict[str, np.ndarray]:
    """Episodes of ``act`` (None: the expert itself) on every reference of ``episodes`` ``seeds``
    times (episode k = r · n + i on reference i, seeded ``first_seed + k``) in one env of theirs,
    every step labelled with a fresh expert's action; ``held_only``: only the episodes that succeed.
    ``obs`` (N, obs_dim), ``action`` (N, 51) float32, ``episodes`` and ``held`` (counts)."""
    references = episodes.references
    env = episodes.make_env()
    obs, actions, held, n = [], [], 0, len(references)
    try:
        for k in tqdm(range(seeds * n), desc=desc, leave=False, disable=None):  # None: no bar off a terminal (a log file)
            expert = episodes.expert()
            recorder = _Recorder(expert if act is None else act, expert)
            success = episodes.run(env, recorder, references[k % n], first_seed + k)
            held += success
            if success or not held_only:
                obs += recorder.obs
                actions += recorder.actions
    finally:
        env.close()
    if not obs:
        raise ValueError(f"ppo.demos 'scripted': the controller succeeded in none of {seeds} x {n} episodes "
                         "on these references, so there is nothing to imitate; use ppo.demos none")
    return {"obs": np.stack(obs), "action": np.stack(actions), "episodes": np.array(seeds * n), "held": np.array(held)}


def scripted_demonstrations(episodes: Episodes, seeds: int) -> dict[str, np.ndarray]:
    """The succeeding episodes of the expert of ``episodes`` on every reference ``seeds`` times
    (repeat r of reference i seeded FIRST_SEED + r · n + i: other reset noise than the evaluation's).
    Returns ``obs`` (N, obs_dim) float32, ``action`` (N, 51) float32 (every step of those
    episodes), ``episodes`` and ``held`` (counts)."""
    return _labelled_episodes(None, episodes, seeds, FIRST_SEED, True, "scripted demonstrations")


def dagger_states(policy, episodes: Episodes, seeds: int, round_: int) -> dict[str, np.ndarray]:
    """One DAgger round (Ross et al. 2011): every step of ``policy``'s episodes (called as the
    expert is, succeeding or not) on every reference of ``episodes`` ``seeds`` times, labelled
    with the action the expert takes there; round r >= 1 seeds its episodes after the
    demonstrations' and earlier rounds' (from FIRST_SEED).
    Arrays as :func:`scripted_demonstrations` (``held``: the policy's succeeding episodes)."""
    first = FIRST_SEED + round_ * seeds * len(episodes.references)
    return _labelled_episodes(policy, episodes, seeds, first, False, f"DAgger round {round_}")


# env settings added after demonstrations were first keyed, with their defaults: left out of the key
# at the default, so the files made before them still match (they were made at it)
LATER_SETTINGS = {"action_scale": dgrasp.ACTION_SCALE_GROUPS}


def source_key(episodes: Episodes, seeds: int) -> str:
    """A digest of what :func:`scripted_demonstrations` makes its pairs from: every field of every
    reference, the seeds (and FIRST_SEED), the env settings (:data:`LATER_SETTINGS` only off their
    defaults)."""
    settings = {k: v for k, v in episodes.env_kwargs.items()
                if k not in LATER_SETTINGS or tuple(v) != LATER_SETTINGS[k]}
    h = hashlib.sha256(repr((FIRST_SEED, seeds, sorted(settings.items()))).encode())
    for r in episodes.references:
        for f in dataclasses.fields(r):
            value = getattr(r, f.name)
            part = np.ascontiguousarray(value).tobytes() if isinstance(value, np.ndarray) else repr(value).encode()
            h.update(f"{f.name}:{len(part)}:".encode() + part)
    return h.hexdigest()


def load_or_make(run_dir: Path, episodes: Episodes, seeds: int, resume: bool) -> dict[str, np.ndarray]:
    """The run's demonstrations (arrays as :func:`scripted_demonstrations`, plus ``seconds``: how long
    they took to make, when recorded): ``run_dir/demonstrations.npz`` if it was made from the same
    references, seeds and env settings (:func:`source_key`: a resumed run, or a new run in a folder
    holding a copy), else :func:`scripted_demonstrations`, saved there atomically with its key.
    ``resume``: a file made from other sources is an error (ValueError), not remade."""
    path, key = Path(run_dir) / FILE, source_key(episodes, seeds)
    if path.exists():
        with np.load(path) as f:
            if "key" in f and str(f["key"]) == key:
                return {k: f[k] for k in f if k != "key"}
        if resume:
            raise ValueError(f"{path} was made from other references, seeds or env settings than this run's; "
                             "resuming on other demonstrations would not continue the run")
    start = time.perf_counter()
    demos = scripted_demonstrations(episodes, seeds)
    demos["seconds"] = np.array(time.perf_counter() - start)  # their cost, counted by every run that uses them
    save_arrays_atomic({**demos, "key": np.array(key)}, path)
    return demos


def bc_weight(weight: float, decay: float, iteration: int) -> float:
    """The BC term's weight at (0-based) ``iteration``: ``weight · decay^iteration``."""
    return weight * decay ** iteration
