"""The ArtiGrasp evaluation protocol (SPEC §2 Metrics; the reference's
``floating_evaluation/runner_eval.py``): per-hand policies through articulation and relocation
episodes on free-base articulated objects (``artigrasp_v0``), tabulated.

- Articulation: each articulation reference of each hand (the other hand held static, as the
  reference's ``right_arti`` labels), once per target angle ω̄ in :data:`ARTICULATION_TARGETS`
  (``relative``: the targets are turns from the start angle, clipped into the hinge limits);
  :data:`ARTICULATION_STEPS` control steps. Metrics Suc.A, AAE, SD (and Suc.T, the base's goal
  being its start pose).
- Relocation: each grasp reference of each hand alone, and both hands together (their i-th
  references paired), each with ``goals`` random 6D goals of the base
  (:func:`hoi_gym.tasks.artigrasp.relocation_goals`, seeded per object); grasp for
  :data:`RELOCATION_GRASP_STEPS`, then the grasping hands' wrists switch to D-Grasp's motion
  synthesis towards the goal (:meth:`ArtiGraspCore.start_motion
  <hoi_gym.envs.artigrasp_core.ArtiGraspCore.start_motion>`, the reference's control switch) until
  :data:`RELOCATION_STEPS`. Metrics Suc.G, PE, AE (and Suc.T, the hinge's target its start angle).

Starts without reset noise (the reference evaluates from its ``qpos_reset`` as is). Per-episode
metrics: :func:`hoi_gym.metrics.artigrasp_metrics` on the tracks recorded every control step from
the reset. A run that blows up counts as a failure with NaN errors (left out of the means).

Suc.T here is per decoupled episode; the thesis' Suc.T is on composed relocate-then-articulate
sequences (its sequence generation), which this protocol does not build.

A method is a :class:`Method`: per-agent policies ``policy(hand, obs) -> action`` (51,) over a
:class:`~hoi_gym.artigrasp_controllers.HandView` (a learned policy reads ``obs``, Φ (276,)), and
the env kwargs it needs; the scripted baselines are :func:`baseline_methods`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_gym import metrics
from hoi_gym.artigrasp_controllers import CONTROLLERS, SCRIPTED_ENV, HandView
from hoi_gym.checks import check_choice, check_finite, check_int
from hoi_gym.envs import artigrasp_v0
from hoi_gym.envs.artigrasp_config import FRAME_SKIP
from hoi_gym.envs.artigrasp_episodes import ReferencePool, common_base_pose
from hoi_gym.envs.hand_state import check_action
from hoi_gym.evaluation import in_slices
from hoi_gym.grasps import load_reference_set
from hoi_gym.tasks import artigrasp as task

AGENTS = tuple(artigrasp_v0.AGENT_SIDES)
ARTICULATION_TARGETS = task.ARTICULATION_TARGETS  # ω̄ [rad]: 0.5, 0.75, 1.0, 1.25, 1.5
ARTICULATION_GRASP_STEPS = 100  # the reference's pre_grasp_steps: a scripted hand's grasp phase before the turn
ARTICULATION_STEPS = 300  # the reference: pre_grasp_steps 100 + trail_steps 200 (10 ms each)
RELOCATION_GRASP_STEPS = 300  # the reference switches the grasping hands to motion synthesis here
RELOCATION_STEPS = 600  # ... and runs trans_steps 300 more
TASKS = ("articulation", "relocation")
EVAL_SPLIT = "test"  # the held-out references of the bundled sets (training draws from 'train')
EVAL_ENV = dict(reset_noise_pos=0.0, reset_noise_rot=0.0, episode_steps=None)  # the protocol's env kwargs

Policy = Callable[[HandView, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Method:
    """A row of the table: ``policies`` (agent -> ``policy(hand, obs) -> action`` (51,)), and the
    ``env_kwargs`` (ArtiGraspConfig fields) its episodes run with. With ``workers`` > 1 the policies
    are pickled into each worker."""

    name: str
    policies: Mapping[str, Policy]
    env_kwargs: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.policies, Mapping) or set(self.policies) != set(AGENTS):
            raise ValueError(f"method {self.name!r}: policies must map each of {list(AGENTS)} to a policy, "
                             f"got {sorted(self.policies) if isinstance(self.policies, Mapping) else self.policies!r}")
        for agent, policy in self.policies.items():
            if not callable(policy):
                raise TypeError(f"method {self.name!r}: the policy of {agent!r} is not callable")


def baseline_methods() -> dict[str, Method]:
    """The scripted baselines (:data:`~hoi_gym.artigrasp_controllers.CONTROLLERS`), one controller per hand."""
    return {name: Method(name, {agent: cls() for agent in AGENTS}, SCRIPTED_ENV) for name, cls in CONTROLLERS.items()}


@dataclass(frozen=True)
class Episode:
    """One evaluation episode: ``kind`` ('articulation' or 'relocation') on ``object``, each
    agent's role and reference (an index into its references of the role's kind), ω̄ ``angle``
    (articulation) or the base's ``goal`` (pos (3,), quat (4,) WORLD; relocation), and a ``setup``
    label (which hands, which references)."""

    kind: str
    object: str
    roles: Mapping[str, str]
    references: Mapping[str, int]
    setup: str
    angle: float | None = None
    goal: tuple[np.ndarray, np.ndarray] | None = None
    split: str = EVAL_SPLIT  # the bundled split the reference indices point into


def bundled_objects() -> list[str]:
    """The objects of the bundled 'arctic' references that have every kind for both hands."""
    have = {side: {(r.object_name, r.kind) for r in load_reference_set("arctic", side, "all")} for side in ("left", "right")}
    names = sorted({name for pairs in have.values() for name, _ in pairs})
    return [n for n in names if all((n, kind) in pairs for pairs in have.values() for kind in ("grasp", "articulate"))]


def episode_pool(objects: Sequence[str], split: str = EVAL_SPLIT) -> ReferencePool:
    """The bundled ``split`` references of both hands on ``objects`` (ValueError naming an unknown
    object or one that lacks a kind for a hand)."""
    if isinstance(objects, str) or not objects:
        raise ValueError(f"objects: expected a non-empty list of object names, got {objects!r}")
    return ReferencePool(list(objects), {side: ("grasp", "articulate") for side in artigrasp_v0.AGENT_SIDES.values()},
                         split=split)


def articulation_targets(limits: tuple[float, float], start: float, targets: Sequence[float], relative: bool,
                         name: str) -> list[float]:
    """ω̄ [rad] of the articulation episodes on an object with hinge ``limits`` starting at angle
    ``start``: ``targets`` as given (each within the limits, else ValueError naming ``name``), or
    with ``relative`` ``start`` + each target (each > 0) clipped into the limits."""
    out = []
    for t in targets:
        t = check_finite("target angle", t)
        if relative:
            if not t > 0:
                raise ValueError(f"target angle: a relative target must be a turn > 0 rad, got {t}")
            out.append(float(np.clip(start + t, *limits)))
        elif not limits[0] <= t <= limits[1]:
            raise ValueError(f"target angle {t} rad is outside the hinge limits {limits} of {name!r}")
        else:
            out.append(t)
    return out


def articulation_episodes(pool: ReferencePool, targets: Sequence[float] = ARTICULATION_TARGETS,
                          relative: bool = False) -> list[Episode]:
    """Every articulation reference of each hand on every object of ``pool``, the other hand held
    static, at each target (:func:`articulation_targets`)."""
    if len(targets) == 0:
        raise ValueError("targets: expected at least one target angle")
    episodes = []
    for name, asset in pool.assets.items():
        for agent, side in artigrasp_v0.AGENT_SIDES.items():
            other = next(a for a in AGENTS if a != agent)
            for i, ref in enumerate(pool.references(name, side, "articulate")):
                for angle in articulation_targets(asset.limits, ref.angle, targets, relative, name):
                    episodes.append(Episode("articulation", name, {agent: "articulate", other: "hold_static"},
                                            {agent: i, other: 0}, f"{side} {i}", angle=angle, split=pool.split))
    return episodes


def relocation_setups(pool: ReferencePool, name: str) -> list[tuple[str, dict[str, str], dict[str, int]]]:
    """(label, roles, reference indices) of the relocation episodes on object ``name``: each grasp
    reference of each hand alone (the other held static), then both hands on their i-th references."""
    counts = {agent: len(pool.references(name, side, "grasp")) for agent, side in artigrasp_v0.AGENT_SIDES.items()}
    setups = []
    for agent, side in artigrasp_v0.AGENT_SIDES.items():
        other = next(a for a in AGENTS if a != agent)
        setups += [(f"{side} {i}", {agent: "grasp", other: "hold_static"}, {agent: i, other: 0})
                   for i in range(counts[agent])]
    setups += [(f"both {i}", dict.fromkeys(AGENTS, "grasp"), dict.fromkeys(AGENTS, i)) for i in range(min(counts.values()))]
    return setups


def relocation_episodes(pool: ReferencePool, goals: int = task.N_RELOCATION_GOALS, seed: int = 0) -> list[Episode]:
    """Each relocation setup (:func:`relocation_setups`) of every object of ``pool`` with the same
    ``goals`` random goals of the base (seeded by ``seed``) around its start pose."""
    goals = check_int("goals", goals, 1)
    episodes = []
    for name, asset in pool.assets.items():
        grasps = [r for side in artigrasp_v0.AGENT_SIDES.values() for r in pool.references(name, side, "grasp")]
        positions, quats = task.relocation_goals(seed, *common_base_pose(asset, grasps), goals)
        for label, roles, refs in relocation_setups(pool, name):
            episodes += [Episode("relocation", name, roles, refs, label, goal=(p, q), split=pool.split)
                         for p, q in zip(positions, quats)]
    return episodes


# ------------------------------------------------------------------------------------ running

def run_episode(env: artigrasp_v0.ArtiGraspParallelEnv, policies: Mapping[str, Policy], episode: Episode,
                seed: int) -> dict:
    """One episode of ``policies`` (agent -> policy) in ``env``; its metrics
    (:func:`hoi_gym.metrics.artigrasp_metrics`) and identification. A held-static hand's policy is
    not consulted. ValueError naming the agent for a policy output that is not a finite (51,)."""
    relocating = episode.kind == "relocation"
    grasp_steps, steps = ((RELOCATION_GRASP_STEPS, RELOCATION_STEPS) if relocating
                          else (ARTICULATION_GRASP_STEPS, ARTICULATION_STEPS))
    obs, _ = env.reset(seed=seed, options={"object": episode.object, "roles": dict(episode.roles),
                                           "references": dict(episode.references), "angle": episode.angle})
    views = {agent: HandView(env, agent, grasp_steps) for agent in AGENTS}
    acting = [agent for agent in AGENTS if episode.roles[agent] != "hold_static"]
    idle = np.zeros(env.action_space(AGENTS[0]).shape, np.float32)
    state = env.articulation_state()
    start_angle = state.angle
    base_pos, base_quat, angles = [state.base_pos], [state.base_quat], [state.angle]
    unstable = False
    for step in range(steps):
        if relocating and step == grasp_steps:
            for agent in acting:
                env.cores[agent].start_motion(episode.goal)
        actions = dict.fromkeys(AGENTS, idle)
        for agent in acting:
            actions[agent] = check_action(policies[agent](views[agent], obs[agent]), f"the policy of {agent!r}")
        obs, _, _, _, infos = env.step(actions)
        if infos[AGENTS[0]]["sim_unstable"]:
            unstable = True
            break
        state = env.articulation_state()
        base_pos.append(state.base_pos)
        base_quat.append(state.base_quat)
        angles.append(state.angle)
    if relocating:
        goal_pos, goal_quat, target = *episode.goal, start_angle
    else:
        goal_pos, goal_quat, target = base_pos[0], base_quat[0], episode.angle
    if unstable:
        figures = dict(suc_g=0.0, pe=np.nan, ae=np.nan, suc_a=0.0, aae=np.nan, sd=np.nan, suc_t=0.0)
    else:
        figures = metrics.artigrasp_metrics(np.array(base_pos), np.array(base_quat), np.array(angles), goal_pos,
                                            goal_quat, target)
    return {"kind": episode.kind, "object": episode.object, "setup": episode.setup, "target_angle": target,
            "start_angle": start_angle, "final_angle": angles[-1], **figures, "frames": len(angles) - 1,
            "sim_unstable": unstable}


def _run_slice(method: Method, seed: int, episodes: list[Episode], offset: int, desc: str | None) -> list[dict]:
    """:func:`run_episode` of ``method`` on ``episodes`` (from index ``offset``; seeds ``seed + index``)
    in one env on their objects."""
    objects = tuple(dict.fromkeys(e.object for e in episodes))
    splits = {e.split for e in episodes}
    if len(splits) != 1:
        raise ValueError(f"episodes: expected references of one split, got {sorted(splits)}")
    env = artigrasp_v0.parallel_env(objects=objects, **{**EVAL_ENV, "split": splits.pop(), **method.env_kwargs})
    try:
        return [run_episode(env, method.policies, e, seed + offset + i)
                for i, e in enumerate(tqdm(episodes, desc=desc, leave=False, disable=desc is None))]
    finally:
        env.close()


def evaluate_method(method: Method, episodes: Sequence[Episode], seed: int = 0, workers: int = 1) -> dict:
    """``method`` on every episode (in ``workers`` processes, the same results); returns its
    :func:`summarize` with the per-episode records (``episodes``) and the wall-clock [s]."""
    start = time.perf_counter()
    records = in_slices(partial(_run_slice, method, seed), list(episodes), workers, method.name, "evaluate_method")
    return {**summarize(records), "wall_clock_s": round(time.perf_counter() - start, 1), "episodes": records}


def summarize(records: Sequence[dict]) -> dict:
    """Means per kind (NaN errors left out): relocation Suc.G, PE, AE, Suc.T; articulation Suc.A,
    AAE, SD, Suc.T; each with its episode count, blow-ups and frames (control steps); the same per
    object (``objects``), and the totals ``frames`` and ``sim_steps``."""
    keys = {"relocation": ("suc_g", "pe", "ae", "suc_t"), "articulation": ("suc_a", "aae", "sd", "suc_t")}

    def group(rows: list[dict]) -> dict:
        out = {}
        for kind, names in keys.items():
            of_kind = [r for r in rows if r["kind"] == kind]
            if of_kind:
                out[kind] = {"n": len(of_kind), **{k: _mean([r[k] for r in of_kind]) for k in names},
                             "unstable": sum(r["sim_unstable"] for r in of_kind),
                             "frames": sum(r["frames"] for r in of_kind)}
        return out

    records = list(records)
    frames = sum(r["frames"] for r in records)
    objects = {name: group([r for r in records if r["object"] == name]) for name in dict.fromkeys(r["object"] for r in records)}
    return {**group(records), "objects": objects, "frames": frames, "sim_steps": frames * FRAME_SKIP}


def _mean(values: list[float]) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def protocol_episodes(objects: Sequence[str], targets: Sequence[float] = ARTICULATION_TARGETS,
                      goals: int = task.N_RELOCATION_GOALS, seed: int = 0, relative: bool = False,
                      kinds: Sequence[str] = TASKS, split: str = EVAL_SPLIT) -> list[Episode]:
    """The protocol's episodes on ``objects`` (the bundled ``split`` references): the articulation episodes,
    then the relocation episodes, of those of :data:`TASKS` in ``kinds``. Every input checked
    (ValueError naming it)."""
    if isinstance(kinds, str) or not kinds:
        raise ValueError(f"kinds: expected some of {TASKS}, got {kinds!r}")
    for kind in kinds:
        check_choice("kind", kind, TASKS)
    pool = episode_pool(objects, split)
    return ((articulation_episodes(pool, targets, relative) if "articulation" in kinds else [])
            + (relocation_episodes(pool, goals, seed) if "relocation" in kinds else []))


def evaluate_artigrasp(methods: Mapping[str, Method], episodes: Sequence[Episode], seed: int = 0,
                       workers: int = 1) -> dict[str, dict]:
    """Every method of ``methods`` (name -> :class:`Method`, e.g. :func:`baseline_methods` plus a
    learned one) on ``episodes`` (:func:`protocol_episodes`): name -> :func:`evaluate_method`'s result."""
    return {name: evaluate_method(method, episodes, seed, workers) for name, method in methods.items()}


# ----------------------------------------------------------------------------------- reporting

COLUMNS = (("Suc.G", "relocation", "suc_g", "{:.2f}"), ("PE [m]", "relocation", "pe", "{:.3f}"),
           ("AE [rad]", "relocation", "ae", "{:.2f}"), ("Suc.A", "articulation", "suc_a", "{:.2f}"),
           ("AAE [rad]", "articulation", "aae", "{:.2f}"), ("SD [m]", "articulation", "sd", "{:.3f}"),
           ("Suc.T reloc.", "relocation", "suc_t", "{:.2f}"), ("Suc.T arti.", "articulation", "suc_t", "{:.2f}"))


def _cells(summary: dict) -> list[str]:
    return [fmt.format(summary[kind][key]) if kind in summary else "–" for _, kind, key, fmt in COLUMNS]


def markdown_table(results: Mapping[str, dict], header: str = "") -> str:
    """The thesis-style table (one row per method, with its episodes, frames and wall-clock), then
    one per object."""
    names = [c[0] for c in COLUMNS]
    lines = [header] if header else []
    lines += ["| Method | " + " | ".join(names) + " | episodes | frames | wall-clock [s] |", "|---" * (len(names) + 4) + "|"]
    for name, r in results.items():
        n = sum(r[k]["n"] for k in TASKS if k in r)
        lines.append(f"| {name} | " + " | ".join(_cells(r)) + f" | {n} | {r['frames']} | {r['wall_clock_s']} |")
    lines += ["", "Per object:", "", "| Method | Object | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for name, r in results.items():
        for obj, summary in r["objects"].items():
            lines.append(f"| {name} | {obj} | " + " | ".join(_cells(summary)) + " |")
    return "\n".join(lines) + "\n"


def write_results(results: Mapping[str, dict], out: Path, meta: dict, header: str = "") -> None:
    """``out``.json (``meta``, the summaries with their episodes) and ``out``.md (:func:`markdown_table`)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "results": results}, indent=1))
    out.with_suffix(".md").write_text(markdown_table(results, header))
