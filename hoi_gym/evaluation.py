"""The D-Grasp evaluation protocol (SPEC §1 Metrics): run a policy over grasp references and tabulate.

Each episode: reset on one reference, grasp for ``grasp_steps`` with the table, then the table drops
away and the hand must hold the object for the 5 s window (the motion goal is the label's object pose,
so the wrist holds still). Per episode: success, SimDist [mm/s], interpenetration [cm³] of the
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
from hoi_gym.envs.dgrasp_motion import GRASP_STEPS, DGraspMotionEnv
from hoi_gym.grasps import GraspReference
from hoi_gym.objects import ObjectAsset

Policy = Callable[[DGraspMotionEnv, np.ndarray], np.ndarray]


def zero_policy(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
    """No residual (with ``hold=True`` the env ignores actions anyway)."""
    return np.zeros(env.action_space.shape, np.float32)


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
                seed: int, asset: ObjectAsset | None = None, images: list | None = None) -> dict:
    """One evaluation episode on ``reference``; returns its figures. ``from_label``: start at the
    label and hold it by PD (the Label+PD protocol; ``policy`` is then not consulted). ``asset``: the
    object, when it is not loadable by the reference's name. ``images``: if given, receives
    ``env.render()`` at the last grasping step and at the end."""
    # the goal is the object's label pose: the motion module holds the wrist still
    options = {"reference": reference, "goal": (reference.object_pos, reference.object_quat)}
    if asset is not None:
        options["object"] = asset
    if from_label:
        options["start_qpos"] = options["hold_pose"] = reference.qpos
    obs, _ = env.reset(seed=seed, options=options)
    achieved, interp = [], float("nan")
    while True:
        obs, _, terminated, truncated, info = env.step(policy(env, obs))
        achieved.append(info["achieved_contacts"])
        if env._steps == env.grasp_steps:
            interp = hand_interpenetration(env)
            if images is not None:
                images.append(env.render())
        if terminated or truncated:
            break
    if images is not None:
        images.append(env.render())
    if info["sim_unstable"]:
        return {"object": reference.object_name, "success": 0.0, "sim_dist": float("nan"), "drop_m": float("nan"),
                "interpenetration_cm3": interp, "contact_ratio": float("nan"), "sim_unstable": True}
    return {"object": reference.object_name, "success": info["success"], "sim_dist": info["sim_dist"],
            "drop_m": float(reference.object_pos[2] - env.data.xpos[env._body, 2]),
            "interpenetration_cm3": interp,
            "contact_ratio": metrics.contact_ratio(np.array(achieved), reference.target_contacts),
            "sim_unstable": False}


def evaluate(policy: Policy, references: Sequence[GraspReference], from_label: bool = False,
             grasp_steps: int | None = None, seed: int = 0, desc: str = "episodes", **env_kwargs) -> list[dict]:
    """Run ``policy`` once on every reference (progress bar); ``from_label`` starts at the label
    with the table removed after the first step (the baselines' protocol)."""
    steps = 1 if from_label else (grasp_steps or GRASP_STEPS)
    env = DGraspMotionEnv(side=references[0].side, references=list(references), grasp_steps=steps, **env_kwargs)
    try:
        return [run_episode(env, policy, ref, from_label, seed + i)
                for i, ref in enumerate(tqdm(references, desc=desc, leave=False))]
    finally:
        env.close()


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
