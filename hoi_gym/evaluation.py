"""The D-Grasp evaluation protocol (SPEC §1 Metrics): run a policy over grasp references and tabulate.

Each episode: reset on one reference, grasp for ``grasp_steps`` with the table, then the table drops
away and the hand must hold the object for the 5 s window (the motion goal is the object's pose at the
switch, so the wrist holds still). Per episode: success, SimDist [mm/s], interpenetration [cm³] of the
hand's collision geometry in the full-resolution object mesh at the last grasping step, and the
contact ratio over the episode. Non-learned baselines start at the label instead (the thesis' protocol
for Label+PD: "directly start the sequence in the target pose ... without a table present").

A policy is a callable ``policy(env, obs) -> action`` (51,), so learned agents and scripted
baselines share the runner.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from tqdm import tqdm

from hoi_gym import frames, metrics
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.grasps import GraspReference
from hoi_gym.tasks import dgrasp as task

Policy = Callable[[DGraspMotionEnv, np.ndarray], np.ndarray]


def label_pd_policy(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
    """Label+PD: residual actions that put the PD targets on the label (wrist position by wrist
    guidance, wrist rotation and fingers at the label's angles), clipped to the action range."""
    q = env.data.qpos[env._hand.qpos]
    action = (env.reference.qpos - q) / task.ACTION_SCALE
    action[:3] = 0.0
    return np.clip(action, -1.0, 1.0).astype(np.float32)


def hand_interpenetration(env: DGraspMotionEnv, pitch: float = 0.002) -> float:
    """Volume [cm³] of the hand's collision geometry inside the object's full-resolution mesh, now."""
    m, d = env.model, env.data
    geoms = np.flatnonzero(np.isin(m.geom_bodyid, env._hand.link_bodies) & (m.geom_contype > 0))
    hand = metrics.hand_collision_meshes(m.geom_type[geoms], m.geom_size[geoms], d.geom_xpos[geoms],
                                         d.geom_xmat[geoms])
    mesh = env.asset.visual.copy()
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = frames.matrix(d.xquat[env._body]), d.xpos[env._body]
    return metrics.interpenetration_volume(hand, mesh.apply_transform(transform), pitch)


def run_episode(env: DGraspMotionEnv, policy: Policy, reference: GraspReference, from_label: bool,
                seed: int) -> dict:
    """One evaluation episode on ``reference``; returns its figures."""
    options = {"reference": reference}
    if from_label:
        options["start_qpos"] = reference.qpos
    obs, _ = env.reset(seed=seed, options=options)
    env.goal_pos, env.goal_quat = reference.object_pos.copy(), reference.object_quat.copy()
    achieved, interp = [], float("nan")
    while True:
        obs, _, terminated, truncated, info = env.step(policy(env, obs))
        achieved.append(info["achieved_contacts"])
        if env._steps == env.grasp_steps:
            interp = hand_interpenetration(env)
        if terminated or truncated:
            break
    if info["sim_unstable"]:
        return {"object": reference.object_name, "success": 0.0, "sim_dist": float("nan"),
                "interpenetration_cm3": interp, "contact_ratio": float("nan"), "sim_unstable": True}
    return {"object": reference.object_name, "success": info["success"], "sim_dist": info["sim_dist"],
            "interpenetration_cm3": interp,
            "contact_ratio": metrics.contact_ratio(np.array(achieved), reference.target_contacts),
            "sim_unstable": False}


def evaluate(policy: Policy, references: Sequence[GraspReference], from_label: bool = False,
             grasp_steps: int | None = None, seed: int = 0, desc: str = "episodes", **env_kwargs) -> list[dict]:
    """Run ``policy`` once on every reference (progress bar); ``from_label`` starts at the label
    with the table removed after the first step (the baselines' protocol)."""
    side = references[0].side
    steps = 1 if from_label else (grasp_steps or 60)
    env = DGraspMotionEnv(side=side, references=list(references), grasp_steps=steps, **env_kwargs)
    return [run_episode(env, policy, ref, from_label, seed + i)
            for i, ref in enumerate(tqdm(references, desc=desc, leave=False))]


def summarize(episodes: Sequence[dict]) -> dict:
    """Success rate, SimDist mean and std [mm/s], interpenetration mean [cm³], contact ratio mean."""
    def values(key):
        v = np.array([e[key] for e in episodes], dtype=np.float64)
        return v[np.isfinite(v)]

    sim = values("sim_dist")
    return {"episodes": len(episodes), "success": float(values("success").mean()),
            "sim_dist_mean": float(sim.mean()) if len(sim) else float("nan"),
            "sim_dist_std": float(sim.std()) if len(sim) else float("nan"),
            "interpenetration_cm3": float(values("interpenetration_cm3").mean()),
            "contact_ratio": float(values("contact_ratio").mean()),
            "unstable": int(sum(e["sim_unstable"] for e in episodes))}


def markdown_table(rows: dict[str, dict[str, dict]]) -> str:
    """A thesis-style table: one row per method, Success / SimDist / Interp. per split."""
    splits = list(dict.fromkeys(s for r in rows.values() for s in r))  # in the order given
    head = "| Method | " + " | ".join(f"{s}: Success | {s}: SimDist [mm/s] | {s}: Interp. [cm³]" for s in splits) + " |"
    lines = [head, "|" + "---|" * (1 + 3 * len(splits))]
    for method, by_split in rows.items():
        cells = []
        for s in splits:
            r = by_split[s]
            cells += [f"{r['success']:.2f}", f"{r['sim_dist_mean']:.1f} ± {r['sim_dist_std']:.1f}",
                      f"{r['interpenetration_cm3']:.2f}"]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_results(rows: dict[str, dict[str, dict]], out: Path, meta: dict) -> None:
    """``out``.json (summaries and ``meta``) and ``out``.md (the table)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "results": rows}, indent=2))
    out.with_suffix(".md").write_text(markdown_table(rows))
