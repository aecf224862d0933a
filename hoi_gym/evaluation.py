"""The D-Grasp evaluation protocol (SPEC §1 Metrics): run a policy over grasp references and tabulate.

Each episode: reset on one reference, grasp for ``grasp_steps`` with the table, then the table drops
away and the hand must hold the object for the 5 s window (the motion goal is the label's object pose,
so the wrist holds still). Per episode: success, SimDist [mm/s], interpenetration [cm³] of the
hand's collision geometry in the full-resolution object mesh at the last grasping step, and the
contact ratio over the episode. Non-learned baselines start at the label instead (the thesis' protocol
for Label+PD: "directly start the sequence in the target pose ... without a table present").

Motion protocol (``evaluate_motion``): grasp, then the motion synthesis module carries the object to
a random goal of the SPEC's easy or hard set; per episode MPE [m] and geodesic error [rad].

A policy is a callable ``policy(env, obs) -> action`` (51,), so learned agents and scripted
baselines (the approach+close controller of :mod:`hoi_gym.approach_close`, re-exported here) share
the runner.
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from tqdm import tqdm

from hoi_gym import frames, metrics
from hoi_gym.approach_close import ApproachClosePolicy, bounded_action
from hoi_gym.envs.dgrasp_config import GRASP_STEPS
from hoi_gym.envs.dgrasp_motion import DGraspMotionEnv
from hoi_gym.grasps import GraspReference
from hoi_gym.synthesis.correction import correct_reference
from hoi_gym.objects import ObjectAsset, load_object
from hoi_gym.tasks import dgrasp as task

Policy = Callable[[DGraspMotionEnv, np.ndarray], np.ndarray]


def zero_policy(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
    """No residual (with ``hold=True`` the env ignores actions anyway)."""
    return np.zeros(env.action_space.shape, np.float32)


def label_tracking_policy(env: DGraspMotionEnv, obs: np.ndarray) -> np.ndarray:
    """Scripted imitation of the label: residuals that drive the wrist rotation and the fingers
    straight at the label's angles, as far as the env's action bound allows; none on the wrist
    position (wrist guidance already aims it at the label). What a policy that only copies the
    label achieves when it has to approach from the start pose."""
    q = env.hand_qpos()
    a = np.zeros(env.action_space.shape)
    a[3:] = (env.reference.qpos[3:] - q[3:]) / task.ACTION_SCALE[3:]
    return bounded_action(env, a)


def hand_interpenetration(env: DGraspMotionEnv, pitch: float = 0.002) -> float:
    """Volume [cm³] of the hand's collision geometry inside the object's full-resolution mesh, now."""
    m, d = env.model, env.data
    geoms = np.flatnonzero(np.isin(m.geom_bodyid, env.hand.link_bodies) & (m.geom_contype > 0))
    hand = metrics.hand_collision_meshes(m.geom_type[geoms], m.geom_size[geoms], d.geom_xpos[geoms],
                                         d.geom_xmat[geoms])
    mesh = env.asset.visual.copy()
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = frames.matrix(d.xquat[env.object_body]), d.xpos[env.object_body]
    return metrics.interpenetration_volume(hand, mesh.apply_transform(transform), pitch)


# Non-learned baselines: name -> how the labels are prepared; PD then holds the label (from_label)
BASELINES: dict[str, Callable[[list[GraspReference]], list[GraspReference]]] = {
    "Label+PD": lambda refs: list(refs),
    "Label+IK": lambda refs: [correct_reference(r, load_object(r.object_name)) for r in refs],
}


def run_episode(env: DGraspMotionEnv, policy: Policy, reference: GraspReference, from_label: bool,
                seed: int, asset: ObjectAsset | None = None, images: list | None = None,
                goal: str | tuple | None = "label", video: list | None = None, video_every: int = 2,
                stop_on_failure: bool = False) -> dict:
    """One evaluation episode on ``reference``; returns its figures. ``from_label``: start at the
    label and hold it by PD (the Label+PD protocol; ``policy`` is then not consulted). ``asset``: the
    object, when it is not loadable by the reference's name. ``images``: if given, receives
    ``env.render()`` at the last grasping step and at the end. ``goal``: "label" (the object's label
    pose: the motion module holds the wrist still), a (pos, quat) world pose, or None (drawn from
    the env's ``goal_range``). ``video``: if given, receives ``env.render()`` every ``video_every``
    steps. ``stop_on_failure``: end the episode at its first failure after the table is removed
    (success 0, the other metrics NaN), which is all a success test needs."""
    options = {"reference": reference}
    if goal is not None:
        options["goal"] = (reference.object_pos, reference.object_quat) if isinstance(goal, str) and goal == "label" else goal
    if asset is not None:
        options["object"] = asset
    if from_label:
        options["start_qpos"] = options["hold_pose"] = reference.qpos
    obs, _ = env.reset(seed=seed, options=options)
    achieved, interp = [], float("nan")
    while True:
        obs, _, terminated, truncated, info = env.step(policy(env, obs))
        achieved.append(info["achieved_contacts"])
        if video is not None and env.steps % video_every == 0:
            video.append(env.render())
        if env.steps == env.grasp_steps:
            interp = hand_interpenetration(env)
            if images is not None:
                images.append(env.render())
        if terminated or truncated:
            break
        if stop_on_failure and info["phase"] == "motion" and not info["is_success"]:
            return _failed(reference, interp, unstable=False)
    if images is not None:
        images.append(env.render())
    if info["sim_unstable"]:
        return _failed(reference, interp, unstable=True)
    return {"object": reference.object_name, "success": info["success"], "sim_dist": info["sim_dist"],
            "drop_m": float(reference.object_pos[2] - env.data.xpos[env.object_body, 2]),
            "interpenetration_cm3": interp,
            "contact_ratio": metrics.contact_ratio(np.array(achieved), reference.target_contacts),
            "mpe": info["mpe"], "geodesic": info["geodesic"], "sim_unstable": False}


def _failed(reference: GraspReference, interp: float, unstable: bool) -> dict:
    """The figures of an episode that blew up (``unstable``) or was ended at its failure."""
    nan = float("nan")
    return {"object": reference.object_name, "success": 0.0, "sim_dist": nan, "drop_m": nan,
            "interpenetration_cm3": interp, "contact_ratio": nan, "mpe": nan, "geodesic": nan,
            "sim_unstable": unstable}


def evaluate(policy: Policy, references: Sequence[GraspReference], from_label: bool = False,
             grasp_steps: int | None = None, seed: int = 0, desc: str = "episodes", workers: int = 1,
             **env_kwargs) -> list[dict]:
    """Run ``policy`` once on every reference (progress bar); ``from_label`` starts at the label
    with the table removed after the first step (the baselines' protocol). Episode i is seeded
    ``seed + i``; ``workers`` > 1 runs contiguous slices of the references in that many processes
    (``policy`` must pickle) with the same results."""
    return in_slices(partial(_evaluate_slice, policy, from_label, grasp_steps, seed, env_kwargs), list(references),
                     workers, desc, "evaluate")


def in_slices(run: Callable[[list, int, str | None], list], items: list, workers: int, desc: str,
              caller: str = "in_slices") -> list:
    """``run(items, 0, desc)`` in this process if ``workers`` is 1 (or there is one item), else
    ``run(slice, offset, None)`` on contiguous slices of ``items`` in ``workers`` processes (``run``
    must pickle), the results concatenated in order. ValueError (naming ``caller``) unless
    ``workers`` is a positive integer."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"{caller}: workers must be a positive integer, got {workers!r}")
    if workers == 1 or len(items) < 2:
        return run(items, 0, desc)
    bounds = np.linspace(0, len(items), min(workers, len(items)) + 1).round().astype(int).tolist()
    with ProcessPoolExecutor(len(bounds) - 1) as pool:
        jobs = [pool.submit(run, items[a:b], a, None) for a, b in zip(bounds[:-1], bounds[1:])]
        return [e for job in tqdm(jobs, desc=f"{desc} ({len(jobs)} workers)", leave=False, disable=desc is None) for e in job.result()]


def _evaluate_slice(policy: Policy, from_label: bool, grasp_steps: int | None, seed: int, env_kwargs: dict,
                    refs: list[GraspReference], offset: int, desc: str | None) -> list[dict]:
    """:func:`evaluate` on ``refs`` (from index ``offset`` of its references) in this process (a
    progress bar unless ``desc`` is None)."""
    seed += offset
    steps = 1 if from_label else (grasp_steps or GRASP_STEPS)
    env = DGraspMotionEnv(side=refs[0].side, references=refs, grasp_steps=steps, **env_kwargs)
    try:
        return [run_episode(env, policy, ref, from_label, seed + i)
                for i, ref in enumerate(tqdm(refs, desc=desc, leave=False, **({"disable": True} if desc is None else {})))]
    finally:
        env.close()


def evaluate_motion(policy: Policy, references: Sequence[GraspReference], goal_range: str = "easy",
                    goals: int = 100, seed: int = 0, desc: str = "goals", **env_kwargs) -> list[dict]:
    """``goals`` episodes (references taken in turn) of grasp, table removal and motion synthesis
    to a random goal of ``goal_range`` ('easy' / 'hard'), drawn by the env from ``seed + i``."""
    env = DGraspMotionEnv(side=references[0].side, references=list(references), goal_range=goal_range, **env_kwargs)
    try:
        return [run_episode(env, policy, references[i % len(references)], False, seed + i, goal=None)
                for i in tqdm(range(goals), desc=desc, leave=False)]
    finally:
        env.close()


def scripted_holds(reference: GraspReference, seeds: Sequence[int] = (0,), asset: ObjectAsset | None = None) -> float:
    """Reachability of ``reference``: the fraction of ``seeds`` (reset noise) on which
    :class:`ApproachClosePolicy` holds it from its pre-grasp start through the whole protocol (60
    grasping steps on the table, table removed, 5 s). ``asset``: the object, when it is not
    loadable by the reference's name. Each episode ends at its failure (``stop_on_failure``)."""
    env = DGraspMotionEnv(side=reference.side, references=[reference])
    try:
        return float(np.mean([run_episode(env, ApproachClosePolicy(), reference, False, seed, asset,
                                          stop_on_failure=True)["success"]
                              for seed in seeds]))
    finally:
        env.close()


def summarize(episodes: Sequence[dict]) -> dict:
    """Success rate, SimDist mean and std [mm/s], interpenetration mean [cm³], contact ratio, MPE [m]
    and geodesic error [rad] means (over the episodes that did not blow up), blow-up count."""
    def mean(key, reduce=np.mean):
        v = np.array([e[key] for e in episodes], dtype=np.float64)
        v = v[np.isfinite(v)]
        return float(reduce(v)) if len(v) else float("nan")

    return {"episodes": len(episodes), "success": mean("success"),
            "sim_dist_mean": mean("sim_dist"), "sim_dist_std": mean("sim_dist", np.std),
            "interpenetration_cm3": mean("interpenetration_cm3"), "contact_ratio": mean("contact_ratio"),
            "mpe": mean("mpe"), "geodesic": mean("geodesic"),
            "unstable": int(sum(e["sim_unstable"] for e in episodes))}


GRASP_COLUMNS = (("Success", lambda r: f"{r['success']:.2f}"),
                 ("SimDist [mm/s]", lambda r: f"{r['sim_dist_mean']:.1f} ± {r['sim_dist_std']:.1f}"),
                 ("Interp. [cm³]", lambda r: f"{r['interpenetration_cm3']:.2f}"))
CONTACT_COLUMN = ("Contact ratio", lambda r: f"{r['contact_ratio']:.2f}")
MOTION_COLUMNS = (("Success", lambda r: f"{r['success']:.2f}"), ("MPE [m]", lambda r: f"{r['mpe']:.3f}"),
                  ("Geod. [rad]", lambda r: f"{r['geodesic']:.3f}"))


def _table(rows: dict[str, dict[str, dict]], columns) -> str:
    """One row per method; per group (split or goal set, in the order given) the ``columns``."""
    groups = list(dict.fromkeys(g for r in rows.values() for g in r))
    head = "| Method | " + " | ".join(f"{g}: {name}" for g in groups for name, _ in columns) + " |"
    lines = [head, "|" + "---|" * (1 + len(columns) * len(groups))]
    for method, by_group in rows.items():
        cells = [fmt(by_group[g]) for g in groups for _, fmt in columns]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_table(rows: dict[str, dict[str, dict]], columns=GRASP_COLUMNS) -> str:
    """A thesis-style table: one row per method, Success / SimDist / Interp. (``columns``) per split."""
    return _table(rows, columns)


def markdown_motion_table(rows: dict[str, dict[str, dict]]) -> str:
    """The thesis' motion table: one row per method, Success / MPE / Geod. per goal set."""
    return _table(rows, MOTION_COLUMNS)


def write_results(rows: dict[str, dict[str, dict]], out: Path, meta: dict,
                  motion: dict[str, dict[str, dict]] | None = None, columns=GRASP_COLUMNS) -> None:
    """``out``.json (summaries and ``meta``) and ``out``.md (the grasp table with ``columns``, then the
    motion table)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"meta": meta, "results": rows, **({"motion": motion} if motion else {})}
    out.with_suffix(".json").write_text(json.dumps(payload, indent=2))
    text = markdown_table(rows, columns) + (f"\nMotion synthesis to random goals:\n\n{markdown_motion_table(motion)}" if motion else "")
    out.with_suffix(".md").write_text(text)
