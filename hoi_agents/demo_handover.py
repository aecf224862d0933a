"""The handover demo: a robot policy takes an object from a simulated human on a test scene of the
handover benchmark (SPEC §3), seen from HandoverSim's camera with the wrist camera's segmented
point cloud inset.

    python -m hoi_agents.demo handover [--policy bundled] [--scene 3] [--seed 0] [--out out/handover]

Which scene is shown is chosen, not fixed: the subset's scenes are tried in an order drawn from
``--seed`` and the demo shows the first the policy hands over within ``--budget`` tries, else the
first it tried (it says which and why); ``--scene I`` shows the I-th scene without a search. The
expert runs the shown scene too, for comparison.

Prints both episodes' status and execution time and writes to ``--out``: ``handover.gif`` (the
policy's episode at the simulation's rate, one frame per action period, labelled with the time,
phase and, at the end, the status; top right, the point cloud the policy sees: object orange, hand
blue, :func:`hoi_gym.envs.handover.render_points`) and ``handover.png`` (the frame at which the grasp
was decided, else the last).
"""

from __future__ import annotations

import hoi_agents.headless  # noqa: F401  (first: MUJOCO_GL before mujoco is imported)

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from hoi_gym.envs.handover import SETTINGS, HandoverEnv, render_points
from hoi_gym.experts import HandoverExpert
from hoi_gym.handover_benchmark import Episode, run_episode
from hoi_gym.human.sets import SUBSETS

from hoi_agents.captions import caption, durations_ms, font, write_gif
from hoi_agents.demo import HOLD_S

BUDGET = 6  # scenes tried before showing one the policy fails
INSET = 1 / 3  # the point-cloud inset's side, as a share of the frame's height
GREEN, RED, WHITE, GREY = (90, 255, 90), (255, 90, 90), (255, 255, 255), (220, 220, 220)


@dataclass
class Recording:
    """One episode's frames (labelled, with the inset), their simulated times [s] and the index of
    the frame at which the grasp was decided (None: no grasp)."""

    frames: list[np.ndarray] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    grasp_frame: int | None = None


def _phase(env: HandoverEnv, phase: str) -> str:
    if phase == "grasp":
        return "open-loop grasp and retreat"
    return "robot approaching (policy)" if env.robot_active else "human handing over, robot waits"


def record_episode(env: HandoverEnv, policy, scene: int, name: str) -> tuple[Episode, Recording]:
    """Run ``policy`` on scene ``scene`` of ``env`` (seed = the scene's index, as the benchmark) and
    record its frames (``env`` renders rgb_array)."""
    rec, face = Recording(), font(env.sim.size[1])
    inset = max(int(env.sim.size[1] * INSET), 32)

    def record(env: HandoverEnv, obs: dict, phase: str) -> None:
        if phase == "grasp" and rec.grasp_frame is None:
            rec.grasp_frame = len(raw) - 1  # the frame the grasp was decided on
        frame = env.render().copy()
        frame[4:4 + inset, -4 - inset:-4] = render_points(obs["points"], size=inset)
        raw.append(frame)
        lines.append([(name, WHITE), (f"t = {env.time:.2f} s  {_phase(env, phase)}", GREY)])
        rec.times.append(env.time)

    raw, lines = [], []
    episode = run_episode(env, policy, scene, seed=scene, record=record)
    lines[-1].append(("HANDED OVER", GREEN) if episode.success else (episode.status.upper(), RED))
    rec.frames = [caption(frame, text, face) for frame, text in zip(raw, lines)]
    return episode, rec


def write_media(rec: Recording, out: Path) -> dict:
    """``handover.gif`` at the simulated rate (the last frame held ``HOLD_S``) and ``handover.png``;
    returns the GIF's frame count and durations [ms]."""
    out.mkdir(parents=True, exist_ok=True)
    durations = durations_ms(rec.times, HOLD_S)
    write_gif(out / "handover.gif", rec.frames, durations)
    still = rec.frames[rec.grasp_frame if rec.grasp_frame is not None else -1]
    Image.fromarray(still).save(out / "handover.png")
    return {"frames": len(rec.frames), "durations": durations}


def _describe(name: str, episode: Episode) -> str:
    return f"{name}: {episode.status} after {episode.time:.2f} s simulated (planning {episode.plan_time:.2f} s)"


def _load(policy: str, grasp: str):
    if policy == "expert":
        return HandoverExpert()
    from hoi_agents.handover_policy import load_actor_policy

    return load_actor_policy(None if policy == "bundled" else policy, grasp=grasp)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m hoi_agents.demo handover", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="bundled",
                        help="bundled (the shipped TD3 + BC actor), expert, or a TD3 + BC checkpoint or policy file")
    parser.add_argument("--grasp", default="own", help="the actor's grasp decision: own (the predictor its policy file "
                        "holds, else the expert's), expert, or a grasp-predictor run (default: own)")
    parser.add_argument("--setting", default="sequential", choices=list(SETTINGS))
    parser.add_argument("--split", default="s0", help="scene split (s0-s3)")
    parser.add_argument("--subset", default="test", choices=[*SUBSETS, "all"])
    parser.add_argument("--scene", type=int, default=None, help="show this scene (index into the subset), no search")
    parser.add_argument("--seed", type=int, default=0, help="the order in which scenes are tried")
    parser.add_argument("--budget", type=int, default=BUDGET, help="scenes tried before showing a failure")
    parser.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"))
    parser.add_argument("--out", type=Path, default=Path("out/handover"))
    args = parser.parse_args(argv)
    if args.budget < 1:
        parser.error(f"--budget must be at least 1, got {args.budget}")
    try:
        policy = _load(args.policy, args.grasp)
        env = HandoverEnv(setting=args.setting, split=args.split, subset=args.subset, render_mode="rgb_array",
                          width=args.size[0], height=args.size[1], **getattr(policy, "env_kwargs", {}))
    except (ValueError, OSError) as exc:
        parser.error(str(exc))
    n = len(env.scenes)
    if args.scene is not None and not 0 <= args.scene < n:
        env.close()
        parser.error(f"--scene {args.scene}: the {args.split} {args.subset} subset has scenes 0-{n - 1}")
    name = getattr(policy, "name", args.policy)
    meta = getattr(policy, "meta", {})
    if meta:
        print(f"policy: {args.policy} ({name}; {meta.get('frames', '?')} training frames, "
              f"{meta.get('wall_clock_h', '?')} h)")
    start = time.perf_counter()
    try:
        if args.scene is not None:
            scene, tried = args.scene, [args.scene]
            episode, rec = record_episode(env, policy, scene, name)
            why = "chosen with --scene"
        else:
            order = np.random.default_rng(args.seed).permutation(n)[:args.budget]
            print(f"choosing a scene: {n} {args.split} {args.subset} scenes ({args.setting}) in an order drawn from "
                  f"seed {args.seed}, at most {len(order)} tried")
            tried, first = [], None
            for scene in map(int, order):
                tried.append(scene)
                episode, rec = record_episode(env, policy, scene, name)
                print(f"  scene {scene} ({episode.object_name}): {episode.status}")
                first = first or (scene, episode, rec)
                if episode.success:
                    why = f"the first of {len(tried)} tried that the policy hands over"
                    break
            else:
                scene, episode, rec = first
                why = f"the policy hands over none of the {len(tried)} tried; showing the first"
        print(f"showing scene {scene} of the {n} {args.split} {args.subset} scenes: {episode.object_name}, "
              f"{episode.side} hand, subject {episode.subject} — {why}")
        expert = run_episode(env, HandoverExpert(), scene, seed=scene) if args.policy != "expert" else episode
        layout = write_media(rec, args.out)
    finally:
        env.close()
    print(_describe(name, episode))
    if args.policy != "expert":
        print(_describe("expert (hand-aware grasp planner)", expert))
    for file in ("handover.gif", "handover.png"):
        print(f"wrote {args.out / file}")
    print(f"({time.perf_counter() - start:.0f} s)")
    return {"scene": scene, "why": why, "tried": tried, "policy": episode, "expert": expert, "gif": layout,
            "grasp_frame": rec.grasp_frame}
