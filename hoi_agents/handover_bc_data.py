"""The dataset of the handover agent's behaviour-cloning warm start (``hoi train handover --algo bc``):
labelled frames of stage-1 episodes (:class:`hoi_agents.handover_stage1.Stage1Collector`, its
episode code as is, no learning), collected in worker processes and kept on disk so a rerun extends it.

Two kinds of episodes, each drawn from its own generator so a chunk is the same whenever it is made:
- expert (round 0): stage 1's expert episodes (``explore_ratio`` 0: SPEC's DART on the first
  ``dart_steps`` steps, random arm starts at ``random_start``), episode i from (seed, 0, i);
- DAgger round r >= 1: the actor of the round's start drives after the first
  ``expert_steps_min..max`` expert steps (``explore_ratio`` 1, no exploration noise) and the expert
  relabels every state it reaches where a grasp is feasible (:meth:`HandoverExpert.label`: towards its
  grasp from there; ``dagger_*`` cover every step),
  episode i from (seed, r, i).

A chunk file (``<kind>-<round>-<chunk>.pt`` in the folder, written atomically): ``frames``, a dict
of (n, ...) tensors: the observation keys (``points`` subsampled to the run's ``net.points``, the
proprioception), ``action``, ``expert_action``, ``expert_mask``, ``expert_goal``, ``goal_mask``
(stage 1's layout without ``next``: behaviour cloning reads none of it) and ``episode`` (n,) the
episode's index; ``episodes``: one summary dict per episode (stage 1's: rl, random_start, steps,
labels, success); ``points``: the cloud size. Chunks of ``chunk_episodes`` episodes; the last of a
round may be shorter.
"""

from __future__ import annotations

import dataclasses
from functools import partial
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from tqdm import tqdm

from hoi_agents import checkpoint
from hoi_agents.handover_config import BCConfig, Stage1Params
from hoi_agents.handover_models import make_actor
from hoi_agents.handover_policy import ActorPolicy, run_expert
from hoi_agents.handover_stage1 import Stage1Collector
from hoi_gym.envs.handover import HandoverEnv
from hoi_gym.evaluation import in_slices

CHUNK = "{kind}-{round:02d}-{chunk:05d}.pt"
EXPERT, DAGGER = "expert", "dagger"
KEEP = ("points", "joints", "gripper_width", "ee_pose", "action", "expert_action", "expert_mask", "expert_goal",
        "goal_mask")


def episode_recipe(stage1: Stage1Params, dagger: bool) -> Stage1Params:
    """Stage 1's recipe for the expert episodes (explore ratio 0) or a DAgger round's (explore ratio 1,
    the expert relabelling every actor step)."""
    if not dagger:
        return dataclasses.replace(stage1, explore_ratio=0.0)
    return dataclasses.replace(stage1, explore_ratio=1.0, dagger_after=-1, dagger_before=stage1.max_steps,
                               dagger_p=1.0)


def chunk_sizes(episodes: int, per_chunk: int) -> list[int]:
    """The episodes of each chunk of a round of ``episodes``: ``per_chunk`` each, the last the rest."""
    full, rest = divmod(episodes, per_chunk)
    return [per_chunk] * full + ([rest] if rest else [])


def chunk_path(folder: Path, round_: int, chunk: int) -> Path:
    return Path(folder) / CHUNK.format(kind=DAGGER if round_ else EXPERT, round=round_, chunk=chunk)


def collect_chunk(collector: Stage1Collector, seed: int, round_: int, chunk: int, per_chunk: int,
                  n: int) -> dict:
    """Chunk ``chunk`` of round ``round_`` (its ``n`` episodes from index ``chunk × per_chunk``) with
    ``collector`` (module docstring's file layout)."""
    frames, summaries = [], []
    for i in range(chunk * per_chunk, chunk * per_chunk + n):
        data, summary = collector.episode(np.random.default_rng([seed, round_, i]))
        frames.append(data.select(*KEEP).update({"episode": torch.full((len(data),), i)}))
        summaries.append(summary)
    data = torch.cat(frames)
    return {"frames": {k: data[k] for k in (*KEEP, "episode")}, "episodes": summaries,
            "points": collector.policy.points}


def _collect_slice(cfg: BCConfig, folder: Path, round_: int, actor_state: dict | None, jobs: list[tuple[int, int]],
                   offset: int, desc: str | None) -> list[Path]:
    """The chunks ``jobs`` ((chunk, episodes) pairs) of round ``round_`` in this process, each written
    as soon as it is made; ``actor_state``: the DAgger round's actor (None: expert episodes)."""
    torch.set_num_threads(1)
    actor = None  # expert episodes never ask the actor
    if actor_state is not None:
        actor = make_actor(cfg.proprio, cfg.net)
        actor.load_state_dict(actor_state)
    env = HandoverEnv(**cfg.env.env_kwargs())
    collector = Stage1Collector(env, ActorPolicy(actor, cfg.net.points, expert=run_expert(cfg)),
                                episode_recipe(cfg.stage1, round_ > 0), 0.0)
    written = []
    try:
        for chunk, n in tqdm(jobs, desc=desc, disable=desc is None, leave=False):
            written.append(checkpoint.save_atomic(collect_chunk(collector, cfg.seed, round_, chunk,
                                                                cfg.data.chunk_episodes, n),
                                                  chunk_path(folder, round_, chunk)))
    finally:
        env.close()
    return written


def collect_round(cfg: BCConfig, folder: Path, round_: int, actor_state: dict | None = None,
                  progress: bool = True) -> list[Path]:
    """Write the chunks of round ``round_`` missing from ``folder`` (round 0: ``data.episodes`` expert
    episodes; r >= 1: ``data.dagger_episodes`` with the actor ``actor_state``) in ``data.workers``
    processes; returns the paths written."""
    d = cfg.data
    sizes = chunk_sizes(d.dagger_episodes if round_ else d.episodes, d.chunk_episodes)
    jobs = [(k, n) for k, n in enumerate(sizes) if not _complete(chunk_path(folder, round_, k), n)]
    if not jobs:
        return []
    Path(folder).mkdir(parents=True, exist_ok=True)
    desc = f"warm-start data, {'DAgger round ' + str(round_) if round_ else 'expert'} (chunks)"
    return in_slices(partial(_collect_slice, cfg, Path(folder), round_, actor_state), jobs, d.workers,
                     desc if progress else None, "collect_round")


def _read(path: Path) -> dict:
    """A chunk file, its tensors memory-mapped (counting a chunk's episodes reads no frames; loading a
    round holds the chunks in the page cache, not beside their concatenation)."""
    return torch.load(path, map_location="cpu", weights_only=True, mmap=True)


def _complete(path: Path, n: int) -> bool:
    """Whether the chunk file ``path`` exists with ``n`` episodes (a smaller run's last chunk may hold fewer:
    made anew, its first episodes the same)."""
    return path.exists() and len(_read(path)["episodes"]) == n


def load_round(cfg: BCConfig, folder: Path, round_: int) -> list[dict]:
    """Round ``round_``'s chunks in order (ValueError: one is missing or holds clouds of another size)."""
    d = cfg.data
    chunks = []
    for k, n in enumerate(chunk_sizes(d.dagger_episodes if round_ else d.episodes, d.chunk_episodes)):
        path = chunk_path(folder, round_, k)
        if not path.exists():
            raise ValueError(f"warm-start data: {path} is missing (collect_round makes it)")
        chunk = _read(path)
        if chunk["points"] != cfg.net.points or len(chunk["episodes"]) != n:
            raise ValueError(f"warm-start data: {path} holds {len(chunk['episodes'])} episodes of "
                             f"{chunk['points']}-point clouds, the run asks {n} of {cfg.net.points}")
        chunks.append(chunk)
    return chunks


def frames_of(chunks: list[dict]) -> TensorDict:
    """The labelled frames (``expert_mask`` set) of ``chunks`` as one TensorDict (n,)."""
    if not chunks:
        return TensorDict({}, [0])
    data = TensorDict({k: torch.cat([c["frames"][k] for c in chunks]) for k in chunks[0]["frames"]},
                      [sum(len(c["frames"]["episode"]) for c in chunks)])
    return data[data["expert_mask"][:, 0]]
