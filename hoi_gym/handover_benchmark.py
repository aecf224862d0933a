"""The handover benchmark (SPEC §3; HandoverSim's ``benchmark_runner`` and result table): a policy runs
every scene of a split's subset once, in order, and the table reports success %, the failures by
cause (contact, drop, timeout; an episode may fail for several at once), the mean execution time
(simulated seconds, over successes) and the mean planning time (the policy's wall-clock per
episode, observation excluded).

A policy is an object with ``name``, ``reset(env)`` (each episode) and ``act(obs, env) ->
(action (6,), grasp: bool)``; on ``grasp`` the grasp phase (:func:`hoi_gym.envs.handover.grasp_and_retreat`)
runs, the thesis's setting (:class:`hoi_gym.experts.HandoverExpert` is one; a learned policy
wraps its network and grasp predictor the same way). While the robot may not move (sequential,
before the human stops) the env ignores actions; the policy is still asked and its time counted.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
from tqdm import tqdm

from hoi_gym.envs.handover import HandoverEnv, grasp_and_retreat
from hoi_gym.human import HandoverScene

FAILURES = ("contact", "drop", "timeout")


class HandoverPolicy(Protocol):
    name: str

    def reset(self, env: HandoverEnv) -> None: ...

    def act(self, obs: dict, env: HandoverEnv) -> tuple[np.ndarray, bool]: ...


@dataclass(frozen=True)
class Episode:
    """One benchmark episode: its scene (index, object, side, subject), final status, simulated
    time [s], planning time [s] and control steps."""

    scene: int
    object_name: str
    side: str
    subject: str
    status: str
    time: float
    plan_time: float
    steps: int

    @property
    def success(self) -> bool:
        return self.status == "success"


def run_episode(env: HandoverEnv, policy: HandoverPolicy, scene: int | HandoverScene, seed: int = 0,
                record: Callable[[HandoverEnv, dict, str], None] | None = None) -> Episode:
    """Run ``policy`` on ``scene`` (an index into ``env.scenes`` or a HandoverScene) until the episode
    ends. ``record(env, obs, phase)``, if given, sees the state after the reset and after every step
    (phase "policy", ``obs`` the policy's next observation) and after every waypoint of the open-loop
    grasp (phase "grasp", ``obs`` the observation the grasp was decided on)."""
    obs, info = env.reset(seed=seed, options={"scene": scene})
    env = env.unwrapped
    human = env.human_scene
    policy.reset(env)
    plan_time, done = 0.0, False
    while not done:
        if record is not None:
            record(env, obs, "policy")
        start = time.perf_counter()
        action, grasp = policy.act(obs, env)
        plan_time += time.perf_counter() - start
        if grasp:
            seen = obs
            obs, _, terminated, truncated, info = grasp_and_retreat(
                env, None if record is None else lambda: record(env, seen, "grasp"))
        else:
            obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    if record is not None and not grasp:
        record(env, obs, "policy")
    status = "sim_unstable" if info["sim_unstable"] else info["status"]
    index = scene if isinstance(scene, int) else -1
    return Episode(index, human.object_name, human.side, human.subject, status, float(info["time"]), plan_time,
                   env.steps)


def summarize(episodes: list[Episode]) -> dict:
    """The table row of ``episodes``: n, success and failure percentages, mean execution time over
    successes [s] (NaN without one) and mean planning time per episode [s]."""
    if not episodes:
        raise ValueError("summarize: no episodes")
    n = len(episodes)
    row = {"n": n, "success": 100.0 * sum(e.success for e in episodes) / n}
    for failure in FAILURES:
        row[failure] = 100.0 * sum(failure in e.status.split("+") for e in episodes) / n
    times = [e.time for e in episodes if e.success]
    row["exec_time"] = float(np.mean(times)) if times else float("nan")
    row["plan_time"] = float(np.mean([e.plan_time for e in episodes]))
    return row


def benchmark(policy: HandoverPolicy, setting: str = "sequential", split: str = "s0", subset: str = "test",
              limit: int | None = None, show_progress: bool = True, **env_kwargs) -> tuple[dict, list[Episode]]:
    """Run ``policy`` on every scene (the first ``limit``) of ``subset`` of ``split`` in ``setting``
    (further HandoverEnv kwargs: ``env_kwargs``, e.g. ``scenes=`` or ``depth_noise=``, over the
    policy's own ``env_kwargs`` where it has them: a trained actor's ``grasp_standoff``); returns the
    summary row and the episodes."""
    if limit is not None and limit < 1:
        raise ValueError(f"limit must be positive, got {limit}")
    env_kwargs = {**getattr(policy, "env_kwargs", {}), **env_kwargs}
    env = HandoverEnv(setting=setting, split=split, subset=subset, **env_kwargs)
    try:
        scenes = range(min(len(env.scenes), limit or len(env.scenes)))
        bar = tqdm(scenes, desc=f"{policy.name}, {setting} {split} {subset}", disable=not show_progress or None)
        episodes = [run_episode(env, policy, i, seed=i) for i in bar]
    finally:
        env.close()
    return summarize(episodes), episodes


def markdown_table(rows: dict[str, dict]) -> str:
    """The thesis-shaped table: one row per label (e.g. 'expert, sequential, s0')."""
    lines = ["| | n | success % | contact % | drop % | timeout % | exec time (s) | plan time (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for label, r in rows.items():
        lines.append(f"| {label} | {r['n']} | {r['success']:.2f} | {r['contact']:.2f} | {r['drop']:.2f} | "
                     f"{r['timeout']:.2f} | {r['exec_time']:.3f} | {r['plan_time']:.3f} |")
    return "\n".join(lines) + "\n"


def write_report(rows: dict[str, dict], episodes: dict[str, list[Episode]], out: Path, meta: dict) -> None:
    """``out``.json (rows, per-episode results, ``meta``) and ``out``.md (the table)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"meta": meta, "results": rows,
               "episodes": {label: [asdict(e) for e in eps] for label, eps in episodes.items()}}
    Path(f"{out}.json").write_text(json.dumps(payload, indent=2))
    Path(f"{out}.md").write_text(markdown_table(rows))
