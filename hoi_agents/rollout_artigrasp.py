"""``hoi rollout artigrasp``: ArtiGrasp sequences over one or more objects
(:mod:`hoi_gym.artigrasp_sequence`: grasp, relocate, release, approach, articulate; the objects
chained in the order given) with the scripted per-hand controllers (``--controller``) or trained
hands (``--policy`` a stage-3 run, or ``--policy-right`` a stage-1 with ``--policy-left`` a stage-2
run, in the env settings they were trained with: :func:`sequence_setup`); writes ``<out>/rollout.gif``
(the sequence, captioned with the object and phase) and ``<out>/rollout.npz`` (the 4D track,
:func:`hoi_gym.artigrasp_sequence.load_track`), and prints each phase's outcome and each object's
final angle and base displacement.

``--references`` takes one ``GRASP:ARTICULATE`` token per object: GRASP the hands that grasp and
relocate, each as side and index into its grasp references (``left0``, ``left1+right0``),
ARTICULATE the hand that articulates as side and index into its articulation references
(``right0``).
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

import numpy as np

from hoi_agents import captions
from hoi_agents.evaluate_artigrasp import POLICY_FLAGS, add_policy_arguments
from hoi_gym import artigrasp_sequence as sequence
from hoi_gym.artigrasp_controllers import CONTROLLERS, SCRIPTED_ENV
from hoi_gym.artigrasp_evaluation import Method, episode_pool
from hoi_gym.envs import artigrasp_v0
from hoi_gym.io import check_writable_dir
from hoi_gym.tasks import dgrasp

DEFAULT_OUT = Path("out") / "rollout"
DEFAULT_OBJECTS = ("arctic/phone", "arctic/mixer")
# the bundled objects' default tokens: references the scripted controllers do best on (the phone is
# relocated, the mixer grasped and articulated, the ketchup bottle relocated, its lid flipping open on
# the way and turned back to the target; none both: the controllers' limits, not the sequence's)
DEFAULT_REFERENCES = {"arctic/phone": "left1:right1", "arctic/mixer": "right2:right1", "arctic/ketchup": "left1:right2"}
FALLBACK_REFERENCES = "left0:right0"  # other objects: the reference's stage-3 split (left grasps, right articulates)
DEFAULT_CONTROLLER = "D-Grasp-adapted"
VIDEO_EVERY = 4  # one GIF frame every 4 control steps (40 ms, the GIF plays in real time)
_HAND = re.compile(r"(left|right)(\d+)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hoi rollout artigrasp``."""
    parser.add_argument("--object", nargs="+", default=list(DEFAULT_OBJECTS),
                        help=f"articulated objects in the order of the sequence (default: {' '.join(DEFAULT_OBJECTS)})")
    parser.add_argument("--references", nargs="+", default=None,
                        help="one GRASP:ARTICULATE token per object, e.g. left1+right0:right0 (grasp references "
                             "of the grasping hands, the articulating hand's articulation reference); one token "
                             f"serves every object (default per object: {DEFAULT_REFERENCES}, else "
                             f"{FALLBACK_REFERENCES})")
    parser.add_argument("--angles", nargs="+", type=float, default=[1.0],
                        help="target hinge angle per object [rad] (one serves every object; default: 1.0)")
    parser.add_argument("--move", nargs=3, type=float, default=list(sequence.ObjectPlan.move), metavar=("DX", "DY", "YAW"),
                        help="the relocation of each base on the table: x, y [m] and yaw [rad] (default: 0.05 0.05 0.3)")
    parser.add_argument("--controller", default=None, choices=list(CONTROLLERS),
                        help=f"the scripted per-hand controller of both hands (default: {DEFAULT_CONTROLLER}; "
                             "not with the trained hands of --policy)")
    add_policy_arguments(parser)
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default: 0)")
    parser.add_argument("--size", nargs=2, type=int, default=[320, 240], metavar=("W", "H"),
                        help="video frame size [px] (default: 320 240)")
    parser.add_argument("--out", default=str(DEFAULT_OUT),
                        help=f"output folder: rollout.gif and rollout.npz (default: {DEFAULT_OUT})")


def parse_references(token: str) -> tuple[dict[str, int], tuple[str, int]]:
    """``GRASP:ARTICULATE`` (module docstring) as (agent -> grasp reference index, (agent, index));
    ValueError naming the token."""
    grasp, sep, articulate = token.partition(":")
    hands = grasp.split("+") if grasp else []
    matches = [_HAND.fullmatch(h) for h in hands]
    art = _HAND.fullmatch(articulate)
    if not sep or not hands or not all(matches) or art is None:
        raise ValueError(f"--references {token!r}: expected GRASP:ARTICULATE like left1+right0:right0")
    sides = [m.group(1) for m in matches]
    if len(set(sides)) != len(sides):
        raise ValueError(f"--references {token!r}: a hand grasps once")
    return ({f"{m.group(1)}_hand": int(m.group(2)) for m in matches}, (f"{art.group(1)}_hand", int(art.group(2))))


def _per_object(name: str, values: list, n: int) -> list:
    if len(values) not in (1, n):
        raise ValueError(f"{name}: expected one value or one per object ({n}), got {len(values)}")
    return values * n if len(values) == 1 else values


def hands_of(args: argparse.Namespace) -> Method:
    """The hands that run the sequence: the trained runs of ``--policy`` (or ``--policy-right`` with
    ``--policy-left``), else the scripted ``--controller``; ValueError for both, or for a bad run."""
    if not any(getattr(args, name) for name in POLICY_FLAGS):
        name = args.controller or DEFAULT_CONTROLLER
        return Method(name, sequence.default_policies(name), SCRIPTED_ENV)
    if args.controller:
        given = " ".join("--" + name.replace("_", "-") for name in POLICY_FLAGS if getattr(args, name))
        raise ValueError(f"--controller {args.controller} drives scripted hands, {given} trained ones: pass one")
    from hoi_agents.artigrasp_policy import learned_method  # torch, only for trained hands

    return learned_method(args.policy, args.policy_right, args.policy_left)[0]


class ScaledPolicy:
    """A per-hand policy trained at action bound ``bound`` and scale ``scale`` (51,) in an env of
    scale ``env_scale`` (51,) and a bound as large as its leads: its actions clipped to ±``bound``
    and rescaled, the PD targets it would set in its own env."""

    def __init__(self, policy: sequence.Policy, bound: float, scale: np.ndarray, env_scale: np.ndarray):
        self.policy, self.bound, self.ratio = policy, float(bound), np.asarray(scale) / np.asarray(env_scale)

    def __call__(self, hand, obs: np.ndarray) -> np.ndarray:
        return np.clip(self.policy(hand, obs), -self.bound, self.bound) * self.ratio


def sequence_setup(hands: Method) -> tuple[dict, dict]:
    """(agent -> policy, env kwargs) of the sequence run by ``hands``: the sequence's env
    (``SEQUENCE_ENV``) in the hands' settings but the action bound and scale, which stay the
    scripted ones (the release and approach lead the joints by up to them; the bound grows to the
    hands' leads if those are larger); hands of another bound or scale are mapped to it
    (:class:`ScaledPolicy`), the same PD targets as in their own env."""
    bound = hands.env_kwargs.get("action_bound", SCRIPTED_ENV["action_bound"])
    scale = dgrasp.action_scale(*hands.env_kwargs.get("action_scale", dgrasp.ACTION_SCALE_GROUPS))
    env_bound = max(SCRIPTED_ENV["action_bound"], float(np.max(bound * scale / dgrasp.ACTION_SCALE)))
    same = bound == env_bound and np.array_equal(scale, dgrasp.ACTION_SCALE)
    policies = {agent: policy if same else ScaledPolicy(policy, bound, scale, dgrasp.ACTION_SCALE)
                for agent, policy in hands.policies.items()}
    env_kwargs = {**sequence.SEQUENCE_ENV, **hands.env_kwargs, "action_bound": env_bound,
                  "action_scale": dgrasp.ACTION_SCALE_GROUPS}
    return policies, env_kwargs


def prepare_args(args: argparse.Namespace) -> tuple[list[sequence.ObjectPlan], Path, Method]:
    """Every input check before the first step: the hands (:func:`hands_of`), the objects (known,
    with references of both kinds), the reference tokens and angles (one or one per object; indices
    in range, angles within the hinge limits), ``--size`` (positive) and ``--out`` (a writable folder)."""
    hands = hands_of(args)
    objects = list(args.object)
    tokens = (_per_object("--references", args.references, len(objects)) if args.references
              else [DEFAULT_REFERENCES.get(name, FALLBACK_REFERENCES) for name in objects])
    angles = _per_object("--angles", list(args.angles), len(objects))
    if any(isinstance(v, bool) or v < 1 for v in args.size):
        raise ValueError(f"--size: expected two positive integers W H, got {args.size}")
    pool = episode_pool(list(dict.fromkeys(objects)), sequence.SEQUENCE_ENV["split"])
    plans = []
    for name, token, angle in zip(objects, tokens, angles):
        grasp, articulate = parse_references(token)
        plans.append(sequence.check_plan(sequence.ObjectPlan(name, grasp, articulate, angle, tuple(args.move)), pool))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    check_writable_dir(out)
    return plans, out, hands


def run_args(args: argparse.Namespace, prepared: tuple[list[sequence.ObjectPlan], Path, Method]) -> dict:
    """Run the sequence with the prepared hands, in their env settings (:func:`sequence_setup`), write
    the GIF and the track, print the outcome; returns the :class:`~hoi_gym.artigrasp_sequence.Rollout`,
    the hands' name and the wall-clock [s]."""
    plans, out, hands = prepared
    width, height = args.size
    policies, env_kwargs = sequence_setup(hands)
    env = artigrasp_v0.parallel_env(objects=tuple(dict.fromkeys(p.object for p in plans)), render_mode="rgb_array",
                                    width=width, height=height, **env_kwargs)
    face, frames, count = captions.font(height), [], [0]
    dt = env.config.timestep * env.config.frame_skip

    def on_step(env, phase: str) -> None:
        if count[0] % VIDEO_EVERY == 0:
            lines = [(f"{env.cores['left_hand'].asset.name}: {phase}", (255, 255, 255)),
                     (f"t = {count[0] * dt:.2f} s", (220, 220, 220)), (hands.name, (220, 220, 220))]
            frames.append(captions.caption(env.render(), lines, face))
        count[0] += 1

    start = time.perf_counter()
    try:
        rollout = sequence.run_chain(plans, policies, seed=args.seed, env=env, on_step=on_step)
    finally:
        env.close()
    wall = time.perf_counter() - start
    sequence.save_track(out / "rollout.npz", rollout.track)
    frame_ms = round(1000 * VIDEO_EVERY * dt)
    captions.write_gif(out / "rollout.gif", frames, frame_ms)
    for result in rollout.phases:
        print(f"{result.object:24s} {result.phase:10s} {'reached' if result.reached else 'NOT reached':12s} "
              f"{result.steps:4d} steps")
    for final in rollout.finals:
        print(f"{final['object']}: angle {final['start_angle']:.2f} -> {final['final_angle']:.2f} rad (target "
              f"{final['target_angle']:.2f}), base displacement {final['base_displacement']:.3f} m")
    if rollout.unstable:
        print("the physics blew up: the sequence stopped there")
    print(f"{hands.name}: {len(rollout.track)} control steps ({rollout.track.time[-1]:.2f} s simulated) in "
          f"{wall:.1f} s; wrote {out / 'rollout.gif'} ({len(frames)} frames) and {out / 'rollout.npz'}")
    return {"rollout": rollout, "hands": hands.name, "wall_clock_s": wall, "frames": len(frames), "frame_ms": frame_ms,
            "size": (width, height), "steps": int(np.size(rollout.track.time))}
