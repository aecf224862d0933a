"""ArtiGrasp's success while training (``eval_every``; :class:`hoi_agents.mappo.MAPPOTrainer`): the
current policy's deterministic actions on a fixed held-out slice of the test split, in the run's
own env settings, seeded alike every time, in this process.

Stages 1–2: ``n`` test references of the stage's hand (both kinds, evenly spread over
:func:`~hoi_gym.envs.artigrasp_hand.stage_references`), ``seeds`` episodes each (episode k = r · n + i
on reference i, reset seed k: ω̄ drawn from it) in the one-hand env, success as the batch's
(:meth:`~hoi_agents.demonstrations.HandEpisodes.run`: the last step's ``info["is_success"]``, no
blow-up). Stage 3: ``n`` × ``seeds`` episodes of the parallel env on the test split (reset seeds 0,
1, ...; the env draws each hand's reference for its role), success the share of hands whose last
step has ``info["is_success"]`` and did not blow up (the batch's ``success`` averages the same).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hoi_agents.artigrasp_config import STAGE_HANDS, ArtiGraspTask
from hoi_agents.artigrasp_policy import hand_policies
from hoi_agents.demonstrations import HandEpisodes
from hoi_agents.dgrasp_trainer import evenly_spread
from hoi_gym.envs.artigrasp_hand import stage_references

TEST = "test"  # the split the slice is drawn from


def stage_slice(task: ArtiGraspTask, stage: int, n: int) -> tuple[list, dict]:
    """The stage-1/2 slice (module docstring) and its env's kwargs; ValueError (the reference pool's)
    when the test split lacks the stage hand's references of a kind on an object (a run asks before
    training)."""
    kwargs = {"stage": stage, **dataclasses.replace(task, split=TEST).env_options()}
    return evenly_spread(stage_references(**kwargs), n), kwargs


def stage_success(task: ArtiGraspTask, stage: int, state: dict, n: int, seeds: int) -> float:
    """Mean success of the stage-1/2 checkpoint ``state`` on the slice (module docstring)."""
    references, kwargs = stage_slice(task, stage, n)
    policy = hand_policies(state)[STAGE_HANDS[stage]]
    episodes = HandEpisodes(references, kwargs)
    env = episodes.make_env()
    try:
        return float(np.mean([episodes.run(env, lambda hand, obs: policy(env, obs), ref, r * len(references) + i)
                              for r in range(seeds) for i, ref in enumerate(references)]))
    finally:
        env.close()


def parallel_success(task: ArtiGraspTask, state: dict, n: int, seeds: int) -> float:
    """Mean success over the hands and the ``n`` × ``seeds`` episodes of the stage-3 checkpoint
    ``state`` (module docstring)."""
    policies = hand_policies(state)
    env = dataclasses.replace(task, split=TEST).parallel_env()
    successes = []
    try:
        for seed in range(n * seeds):
            observations, infos = env.reset(seed=seed)
            while env.agents:
                actions = {agent: policies[agent](env, observations[agent]) for agent in env.agents}
                observations, _, _, _, infos = env.step(actions)
            successes += [bool(info["is_success"]) and not info["sim_unstable"] for info in infos.values()]
    finally:
        env.close()
    return float(np.mean(successes))
