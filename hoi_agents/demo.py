"""The main demo: a grasping method grasps a YCB proxy, the table drops away and the motion synthesis
module carries the object to a 6D goal; the bundled learned policy and the Label+PD baseline run on
the same reference and goal.

    python -m hoi_agents.demo [--object ycb/025_mug] [--reference 3] [--seed 0] [--out out]
    python -m hoi_agents.demo handover [...]   # the handover demo (hoi_agents.demo_handover)

Which reference is shown is chosen, not fixed: the test references are tried in an order drawn from
``--seed``, and the demo shows the first the bundled policy holds within ``--budget`` candidates,
else the first Label+PD holds (it says which and why). ``--object`` limits the candidates to one
object, ``--reference I`` shows the I-th of them without a search.

Prints the D-Grasp metrics of both episodes (success, SimDist, MPE, geodesic error, interpenetration,
contact ratio) and writes to ``--out``: ``demo.gif`` (the policy's episode, then Label+PD's, each
labelled, at the simulation's rate, each from a fixed camera that keeps hand, object and goal in
view; the goal pose is the green sphere with its axes), ``grasp.png`` (the end of the grasping phase,
seen from the side of the contact) and ``goal.png`` (the end of the motion), both of the first method
that holds (else of the policy).
"""

from __future__ import annotations

import hoi_agents.headless  # noqa: F401  (first: MUJOCO_GL before mujoco is imported)

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from hoi_gym.envs import DGraspMotionEnv
from hoi_gym.evaluation import run_episode, zero_policy
from hoi_gym.grasps import GraspReference, load_reference_set
from hoi_gym.metrics import WINDOW_S
from hoi_gym.sim.render import SceneRenderer, goal_markers

from hoi_agents import captions
from hoi_agents.policy import load_policy

VIDEO_EVERY = 2  # one GIF frame every 2 control steps (2 × 28.9 ms of simulated time)
HOLD_S = 1.5  # the last frame of each episode stays this long, with its verdict
POLICY_BUDGET = 6  # test references tried with the bundled policy before falling back to Label+PD
LABEL_PD_BUDGET = 30  # and with Label+PD
OBJECT_RGBA = (0.10, 0.45, 0.95, 1.0)  # saturated blue, against the hand's skin colour
POLICY_NAME = "learned policy + motion synthesis"
LABEL_PD_NAME = "Label+PD (the reference held by PD)"


@dataclass
class Episode:
    """One episode's figures (``run_episode``'s dict) and its states, one per control step."""

    name: str
    result: dict
    qpos: list[np.ndarray] = field(default_factory=list)
    mocap_pos: list[np.ndarray] = field(default_factory=list)

    @property
    def held(self) -> bool:
        return not self.result["sim_unstable"] and self.result["success"] == 1.0


class _Recorder:
    """Wraps a policy: records the state the policy sees before every step (the state after the
    last step is added by ``record``)."""

    def __init__(self, policy):
        self.policy, self.qpos, self.mocap_pos = policy, [], []

    def record(self, env: DGraspMotionEnv) -> None:
        self.qpos.append(env.data.qpos.copy())
        self.mocap_pos.append(env.data.mocap_pos.copy())

    def __call__(self, env, obs):
        self.record(env)
        return self.policy(env, obs)


def _describe(name: str, r: dict) -> str:
    if r["sim_unstable"]:
        return f"{name}: the simulation became unstable"
    verdict = "HELD" if r["success"] == 1.0 else "DROPPED"
    return (f"{name}: {verdict} — SimDist {r['sim_dist']:.1f} mm/s, MPE {r['mpe'] * 100:.1f} cm, geodesic "
            f"{r['geodesic']:.2f} rad, interpenetration {r['interpenetration_cm3']:.2f} cm³, "
            f"target contacts {r['contact_ratio']:.0%}")


def _options(ref: GraspReference, from_label: bool, goal) -> dict:
    """Reset options as ``run_episode`` builds them."""
    options = {"reference": ref}
    if goal is not None:
        options["goal"] = goal
    if from_label:
        options["start_qpos"] = options["hold_pose"] = ref.qpos
    return options


def _drawn_goal(env: DGraspMotionEnv, ref: GraspReference, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The random goal the env draws for the policy's episode on ``ref`` with ``seed``."""
    env.reset(seed=seed, options=_options(ref, False, None))
    return env.goal_pos.copy(), env.goal_quat.copy()


def _holds(env: DGraspMotionEnv, policy, ref: GraspReference, from_label: bool, seed: int, goal) -> bool:
    """Whether the episode succeeds; stops at the first failure (the env's ``info["is_success"]``
    turns False once the object has slipped or dropped, and the episode cannot succeed after)."""
    obs, _ = env.reset(seed=seed, options=_options(ref, from_label, goal))
    while True:
        obs, _, terminated, truncated, info = env.step(policy(env, obs))
        if info.get("sim_unstable"):
            return False
        if terminated or truncated:
            return info.get("success") == 1.0
        if info["phase"] == "motion" and not info["is_success"]:
            return False


def choose_reference(env: DGraspMotionEnv, policy, refs: list[GraspReference], seed: int,
                     budget: int = POLICY_BUDGET, fallback_budget: int = LABEL_PD_BUDGET,
                     log=print) -> tuple[int, str]:
    """Index into ``refs`` of the reference to show, and why: the first (in an order drawn from
    ``seed``) the policy holds within ``budget`` candidates, else the first Label+PD holds within
    ``fallback_budget``, else the first candidate."""
    order = [int(i) for i in np.random.default_rng(seed).permutation(len(refs))]
    tried = order[:budget]
    for n, i in enumerate(tried, 1):
        held = _holds(env, policy, refs[i], False, seed, None)
        log(f"  {n}. reference {i} ({refs[i].object_name}): the policy {'holds it' if held else 'drops it'}")
        if held:
            return i, f"the bundled policy holds it ({'the first' if n == 1 else f'candidate {n}'} of the seeded order)"
    none = f"the bundled policy holds none of the first {len(tried)} candidates"
    log(f"  {none}; trying Label+PD in the same order")
    for n, i in enumerate(order[:fallback_budget], 1):
        held = _holds(env, zero_policy, refs[i], True, seed, _drawn_goal(env, refs[i], seed))
        log(f"  {n}. reference {i} ({refs[i].object_name}): Label+PD {'holds it' if held else 'drops it'}")
        if held:
            return i, f"{none}; showing one Label+PD holds"
    return order[0], f"{none}, and Label+PD none of the first {min(fallback_budget, len(order))}; showing the first"


def _run(env: DGraspMotionEnv, name: str, policy, ref: GraspReference, from_label: bool, seed: int, goal) -> Episode:
    recorder = _Recorder(policy)
    result = run_episode(env, recorder, ref, from_label, seed, goal=goal)
    recorder.record(env)
    return Episode(name, result, recorder.qpos, recorder.mocap_pos)


# ---------------------------------------------------------------------------- pictures

def _set_state(model: mujoco.MjModel, data: mujoco.MjData, episode: Episode, k: int) -> None:
    data.qpos[:] = episode.qpos[k]
    data.mocap_pos[:] = episode.mocap_pos[k]
    mujoco.mj_forward(model, data)


def _camera(model, data, env: DGraspMotionEnv, episode: Episode, goal, width: int, height: int,
            azimuth: float, elevation: float = -20.0, margin: float = 1.3) -> dict:
    """A fixed free camera for one episode that keeps in view, in every recorded state, the object
    (its whole path, a fall included), the goal, and the hand while it is at the object (the
    grasping phase, then as long as the palm stays near the object: after a drop the motion module
    carries the empty hand away upwards, out of the picture). Its lookat is the centre of their
    bounding box; its distance fits the box's sphere into the narrower field of view."""
    hand = np.flatnonzero(np.isin(model.geom_bodyid, env.hand.link_bodies) | (model.geom_bodyid == env.hand.palm_body))
    obj = np.flatnonzero(model.geom_bodyid == env.object_body)
    palm = env.hand.palm_body
    lo, hi = np.array(goal[0]) - 0.04, np.array(goal[0]) + 0.04
    reach = None
    for k in range(len(episode.qpos)):
        _set_state(model, data, episode, k)
        gap = float(np.linalg.norm(data.xpos[palm] - data.xpos[env.object_body]))
        if k == min(env.grasp_steps, len(episode.qpos) - 1):
            reach = gap + 0.05
        near = k <= env.grasp_steps or (reach is not None and gap <= reach)
        for geoms in ((hand, obj) if near else (obj,)):
            r = model.geom_rbound[geoms][:, None]
            lo = np.minimum(lo, (data.geom_xpos[geoms] - r).min(axis=0))
            hi = np.maximum(hi, (data.geom_xpos[geoms] + r).max(axis=0))
    fovy = math.radians(model.vis.global_.fovy)
    fovx = 2 * math.atan(math.tan(fovy / 2) * width / height)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    distance = margin * radius / math.sin(min(fovx, fovy) / 2)
    # aim a little above the centre: the labels take the top of the frame
    lookat = (lo + hi) / 2 + np.array([0.0, 0.0, 0.25 * distance * math.tan(fovy / 2)])
    return dict(lookat=lookat, distance=distance, azimuth=azimuth, elevation=elevation)


def _contact_view(model, data, env: DGraspMotionEnv, episode: Episode, k: int) -> dict:
    """A close camera on the grasp at state ``k``: it looks from the side where the hand touches the
    object (object centre → mean contact point, or → palm without contacts), turned 60° about the
    vertical so the fingers around the object are not hidden behind the back of the hand."""
    _set_state(model, data, episode, k)
    centre = data.xipos[env.object_body].copy()
    hand_bodies = set(env.hand.link_bodies.tolist()) | {env.hand.palm_body}
    points = [data.contact[i].pos.copy() for i in range(data.ncon)
              if {model.geom_bodyid[data.contact[i].geom1], model.geom_bodyid[data.contact[i].geom2]} & hand_bodies
              and env.object_body in (model.geom_bodyid[data.contact[i].geom1], model.geom_bodyid[data.contact[i].geom2])]
    side = (np.mean(points, axis=0) if points else data.xpos[env.hand.palm_body]) - centre
    azimuth = math.degrees(math.atan2(-side[1], -side[0])) + 60.0  # MuJoCo's camera looks along its azimuth
    obj = np.flatnonzero(model.geom_bodyid == env.object_body)
    size = max(float(model.geom_rbound[obj].max()), 0.05)
    return dict(lookat=centre, distance=4.0 * size, azimuth=azimuth, elevation=-30.0)


def render_media(env: DGraspMotionEnv, episodes: list[Episode], goal, out: Path, width: int, height: int,
                 every: int = VIDEO_EVERY) -> dict:
    """Write ``demo.gif`` (one labelled segment per episode, each from its fixed camera), ``grasp.png`` and
    ``goal.png`` (of the first episode that holds, else the first); returns the GIF's layout."""
    model = env.model
    data = mujoco.MjData(model)
    obj_geoms = np.flatnonzero(model.geom_bodyid == env.object_body)
    renderer = SceneRenderer(model, width, height, geom_rgba={int(g): OBJECT_RGBA for g in obj_geoms})
    markers = goal_markers(*goal, radius=0.025)
    font = captions.font(height)
    shown = next((ep for ep in episodes if ep.held), episodes[0])
    # the video's cameras look across the grasp (hand and object side by side, not one behind the other)
    grasp_view = _contact_view(model, data, env, shown, env.grasp_steps)
    frames, durations, segments = [], [], []
    try:
        for ep in episodes:
            camera = _camera(model, data, env, ep, goal, width, height, azimuth=grasp_view["azimuth"] + 30.0)
            picks = list(range(0, len(ep.qpos), every))
            if picks[-1] != len(ep.qpos) - 1:
                picks.append(len(ep.qpos) - 1)
            times = [k * env.dt for k in picks]
            verdict = ("unstable", (255, 200, 0)) if ep.result["sim_unstable"] else \
                (("HELD", (90, 255, 90)) if ep.held else ("DROPPED", (255, 90, 90)))
            for n, k in enumerate(picks):
                _set_state(model, data, ep, k)
                phase = "grasping (table)" if k < env.grasp_steps else "table gone: motion to the goal"
                lines = [(ep.name, (255, 255, 255)), (f"t = {times[n]:.2f} s  {phase}", (220, 220, 220))]
                if n == len(picks) - 1:
                    lines.append((verdict[0], verdict[1]))
                frames.append(captions.caption(renderer.render(data, markers=markers, **camera), lines, font))
            durations += captions.durations_ms(times, HOLD_S)  # the real rate; the last interval may be shorter
            segments.append(len(picks))
        stills = {}
        for name, k in (("grasp.png", env.grasp_steps), ("goal.png", len(shown.qpos) - 1)):
            view = _contact_view(model, data, env, shown, k)
            _set_state(model, data, shown, k)
            stills[name] = captions.caption(renderer.render(data, markers=markers, **view),
                                  [(f"{shown.name}: {'end of grasping' if name == 'grasp.png' else 'end of motion'}",
                                    (255, 255, 255))], font)
    finally:
        renderer.close()
    out.mkdir(parents=True, exist_ok=True)
    captions.write_gif(out / "demo.gif", frames, durations)
    for name, image in stills.items():
        Image.fromarray(image).save(out / name)
    return {"segments": segments, "durations": durations, "frame_ms": 1000 * env.dt * every}


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["handover"]:  # python -m hoi_agents.demo handover ...: the handover demo
        from hoi_agents import demo_handover

        return demo_handover.main(argv[1:])
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default="bundled", help="checkpoint or policy file, or 'bundled'")
    parser.add_argument("--object", default=None, help="only this object's references (default: all objects)")
    parser.add_argument("--reference", type=int, default=None,
                        help="show this reference (index into the candidates) instead of searching")
    parser.add_argument("--split", default="test", choices=["train", "test"], help="reference split to draw from")
    parser.add_argument("--goal-range", default="easy", choices=["easy", "hard"])
    parser.add_argument("--seed", type=int, default=0, help="order of the candidates, and the goal")
    parser.add_argument("--budget", type=int, default=POLICY_BUDGET,
                        help="candidates tried with the policy before showing one Label+PD holds")
    parser.add_argument("--window", type=float, default=WINDOW_S,
                        help="seconds the object must be held after the table drops (D-Grasp: 5)")
    parser.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"))
    parser.add_argument("--out", type=Path, default=Path("out"))
    args = parser.parse_args(argv)
    width, height = args.size
    if not (0 < width <= 1280 and 0 < height <= 960):  # the scene's offscreen buffer (hoi_gym.sim.scene)
        parser.error(f"--size {width} {height}: width must be in 1..1280 and height in 1..960")
    if not args.window > 0 or args.budget < 0:
        parser.error("--window must be positive and --budget at least 0")

    policy = load_policy(None if args.policy == "bundled" else args.policy)
    side = policy.config.env.side
    refs = load_reference_set(policy.config.env.collection, side, args.split)
    if args.object is not None:
        refs = [r for r in refs if r.object_name == args.object]
    if not refs:
        raise SystemExit(f"no {args.split} references of {args.object!r} for the {side} hand")
    pool = f"{args.split} references" + (f" of {args.object}" if args.object else "")
    meta = policy.meta
    trained = ("a BC warm start on the scripted controller's demonstrations, no PPO iteration"
               if policy.warm_start_only else f"{meta.get('frames', '?')} training frames")
    print(f"policy: {args.policy} ({trained}, {meta.get('wall_clock_h', '?')} h)")
    env = DGraspMotionEnv(side=side, references=refs, goal_range=args.goal_range, window_s=args.window,
                          **policy.env_kwargs)
    try:
        if args.reference is not None:
            if not 0 <= args.reference < len(refs):
                raise SystemExit(f"--reference {args.reference}: there are {len(refs)} {pool} (0 to {len(refs) - 1})")
            index, why = args.reference, "chosen with --reference"
        else:
            print(f"choosing a reference: {len(refs)} {pool} ({side} hand) in an order drawn from seed {args.seed}, "
                  f"goal: random {args.goal_range}")
            index, why = choose_reference(env, policy, refs, args.seed, budget=args.budget)
        ref = refs[index]
        print(f"showing reference {index} of the {len(refs)} {pool}: {ref.object_name} — {why}")
        ours = _run(env, POLICY_NAME, policy, ref, False, args.seed, None)
        goal = (env.goal_pos.copy(), env.goal_quat.copy())
        baseline = _run(env, LABEL_PD_NAME, zero_policy, ref, True, args.seed, goal)
        print(f"goal: {args.goal_range} (seed {args.seed}), {np.linalg.norm(goal[0] - ref.object_pos) * 100:.1f} cm "
              f"from the object's start")
        print(_describe(POLICY_NAME, ours.result))
        print(_describe(LABEL_PD_NAME, baseline.result))
        layout = render_media(env, [ours, baseline], goal, args.out, *args.size)
    finally:
        env.close()
    for name in ("demo.gif", "grasp.png", "goal.png"):
        print(f"wrote {args.out / name}")
    return {"policy": ours.result, "label_pd": baseline.result, "reference": index, "object": ref.object_name,
            "why": why, "gif": layout}


if __name__ == "__main__":
    main()
