"""``hoi eval dgrasp``: a trained policy (and optionally the non-learned baselines) through the
D-Grasp evaluation protocol of ``hoi_gym.evaluation``; writes <out>.json and <out>.md."""

from __future__ import annotations

import json
import time
from pathlib import Path

from hoi_gym.evaluation import BASELINES, evaluate, evaluate_motion, summarize, write_results, zero_policy

from hoi_agents.envs import references
from hoi_agents.policy import TrainedPolicy, load_policy

POLICY_ROW = "Ours (PPO)"
STATIC_ROW = "Ours + static grasp"


def _references(policy: TrainedPolicy, split: str, limit: int | None) -> list:
    refs = references(policy.config.env, split)
    return refs[:limit] if limit else refs


def evaluate_dgrasp(policy_spec: str | Path = "bundled", splits=("train", "test"), baselines: bool = False,
                    motion: bool = False, goals: int = 100, limit: int | None = None,
                    out: Path = Path("results/dgrasp_policy"), seed: int = 0, compare: Path | None = None) -> Path:
    """Evaluate the policy (``policy_spec``: a checkpoint / policy file, or 'bundled') on each
    reference split of its training collection; ``baselines`` adds Label+PD and Label+IK rows,
    ``motion`` the easy / hard goal table (policy, and the policy with fingers frozen in motion);
    ``compare``: a results JSON written earlier (e.g. results/dgrasp_baselines.json) whose rows are
    added to the table for the same splits."""
    policy = load_policy(None if str(policy_spec) == "bundled" else policy_spec)
    if policy.config.env.flat:
        raise ValueError("hoi eval dgrasp evaluates grasping policies; a Flat-RL policy has no grasp phase")
    env_kwargs = policy.env_kwargs
    start = time.perf_counter()
    rows: dict[str, dict] = {POLICY_ROW: {}}
    for split in splits:
        refs = _references(policy, split, limit)
        rows[POLICY_ROW][split] = summarize(evaluate(policy, refs, seed=seed, desc=f"policy {split}", **env_kwargs))
        if baselines:
            for name, prepare in BASELINES.items():
                rows.setdefault(name, {})[split] = summarize(
                    evaluate(zero_policy, prepare(refs), from_label=True, seed=seed, desc=f"{name} {split}"))
    if compare is not None:
        rows.update(_rows_from(Path(compare), splits))
    motion_rows = None
    if motion:
        refs = _references(policy, "test" if "test" in splits else splits[0], limit)
        motion_rows = {POLICY_ROW: {}, STATIC_ROW: {}}
        for goal_range in ("easy", "hard"):
            for row, static in ((POLICY_ROW, False), (STATIC_ROW, True)):
                motion_rows[row][goal_range] = summarize(evaluate_motion(
                    policy, refs, goal_range, goals, seed, desc=f"{row} {goal_range}", static_grasp=static, **env_kwargs))
    meta = {"policy": str(policy_spec), "compared_with": str(compare) if compare else None, "side": policy.config.env.side, "collection": policy.config.env.collection,
            "training": policy.meta, "limit": limit, "seed": seed, "goals": goals if motion else None,
            "wall_clock_s": round(time.perf_counter() - start, 1)}
    write_results(rows, out, meta, motion_rows)
    return out


def _rows_from(path: Path, splits) -> dict[str, dict]:
    """The rows of a results JSON for ``splits``; a clear error when it lacks one."""
    if not path.is_file():
        raise FileNotFoundError(f"--compare: no results file {path}")
    rows = json.loads(path.read_text())["results"]
    for method, by_split in rows.items():
        missing = [s for s in splits if s not in by_split]
        if missing:
            raise ValueError(f"--compare: {path} has no {missing} results for {method!r}")
    return {method: {s: by_split[s] for s in splits} for method, by_split in rows.items()}
