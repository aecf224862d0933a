"""``hoi eval handover``: a policy through the handover benchmark of ``hoi_gym.handover_benchmark``
(HandoverSim's table) in one or both settings on one split's subset (or some of its scenes);
writes <out>.json and <out>.md.

Policies: ``expert`` (:class:`hoi_gym.experts.HandoverExpert`), ``expert-no-hand`` (its "no hand
awareness" variant), ``bundled`` (the shipped actor), or the path of a ``hoi train handover --algo
td3bc`` checkpoint (or a policy file exported from one): its actor
(:class:`hoi_agents.handover_policy.ActorPolicy`), whose grasp decision is ``--grasp``'s: its own (the
predictor its policy file holds, else the expert's), the expert's, or a grasp predictor's (``hoi train handover --algo grasp-predictor``: its run folder or
checkpoint).

Robustness (the thesis' study of noisy observations): ``--depth-noise`` scales the simulated Kinect
depth noise of the clouds, ``--mislabel-parts K ...`` relabels K of the hand's 6 parts (palm and
fingers, drawn per episode) as object in the segmentation, one row per K (``0 1 2 3 4 5 6``: the
thesis' 0/6 ... 6/6). The expert plans from the simulator's state, not the clouds: only a learned
actor's rows change.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Callable

from hoi_gym import checks
from hoi_gym.envs.handover import MAX_GRASP_STANDOFF, N_HAND_PARTS, SETTINGS
from hoi_gym.experts import ExpertConfig, HandoverExpert
from hoi_gym.handover_benchmark import benchmark, write_report
from hoi_gym.human.sets import SPLIT_KINDS, SUBSETS, load_handover_set
from hoi_gym.tasks.handover import GRASP_STANDOFF
from hoi_agents.evaluate import check_out

POLICIES = {"expert": lambda: HandoverExpert(),
            "expert-no-hand": lambda: HandoverExpert(ExpertConfig(hand_aware=False))}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hoi eval handover``."""
    parser.add_argument("--policy", default="expert",
                        help="the policy: expert (hand-aware grasp planner), expert-no-hand, bundled (the shipped "
                             "TD3 + BC actor), or a TD3 + BC checkpoint or policy file (hoi train handover) "
                             "(default: expert)")
    parser.add_argument("--grasp", default="own",
                        help="a TD3 + BC checkpoint's grasp decision: own (the predictor a policy file holds, else "
                             "the expert's), expert, or a grasp-predictor run folder or checkpoint (hoi train "
                             "handover --algo grasp-predictor) (default: own)")
    parser.add_argument("--grasp-threshold", type=float, default=None,
                        help="the predicted grasp decision fires above this probability (default: the predictor's "
                             "own; SPEC 0.9)")
    parser.add_argument("--setting", nargs="+", default=["sequential"], choices=list(SETTINGS),
                        help="sequential (the robot moves once the human stops) and/or simultaneous")
    parser.add_argument("--split", default="s0", choices=list(SPLIT_KINDS), help="scene split (default: s0)")
    parser.add_argument("--subset", default="test", choices=[*SUBSETS, "all"], help="subset of the split (default: test)")
    parser.add_argument("--scenes", nargs="+", type=int, default=None,
                        help="only these scenes (indices into the subset; default: all)")
    parser.add_argument("--limit", type=int, default=None, help="only the first N scenes (default: all)")
    parser.add_argument("--depth-noise", type=float, default=0.0,
                        help="scale of the simulated Kinect depth noise on the clouds (0: none, the default; 1: the "
                             "sensor's)")
    parser.add_argument("--mislabel-parts", type=int, nargs="+", default=[0],
                        help=f"hand parts (of {N_HAND_PARTS}: palm and fingers, drawn per episode) labelled as object "
                             "in the clouds; several values give a row each (default: 0)")
    parser.add_argument("--grasp-standoff", type=float, default=None,
                        help="the grasp phase's forward distance [m] (0: the 'w/o standoff' ablation; default: a "
                             "checkpoint's own, else SPEC's 0.08; a checkpoint refuses another)")
    parser.add_argument("--out", default=None,
                        help="output stem: <out>.json and <out>.md (default: out/handover_<policy>_<split>_<subset>)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch threads of a checkpoint's forward passes (default: 1; a PointNet++ forward took "
                             "143 ms with 2 threads, 6 ms with 1, beside the simulation on 2 busy cores)")


def prepare_args(args: argparse.Namespace) -> tuple[Callable, str, dict, Path]:
    """Every input check before the first episode: the policy (a name, or a checkpoint that loads, with
    its ``--grasp`` decision), ``--scenes``, ``--limit``, ``--depth-noise``, ``--mislabel-parts``,
    ``--grasp-standoff`` (a checkpoint's own) and ``--out`` (writable); returns the policy factory, its label in the table, the benchmark's env
    kwargs and the out stem."""
    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit must be positive, got {args.limit}")
    checks.check_non_negative("--depth-noise", args.depth_noise)
    bad = [k for k in args.mislabel_parts if not 0 <= k <= N_HAND_PARTS]
    if bad:
        raise ValueError(f"--mislabel-parts {bad}: each must be in [0, {N_HAND_PARTS}] (palm and five fingers)")
    standoff = args.grasp_standoff
    if args.policy in POLICIES:
        if args.grasp not in ("own", "expert") or args.grasp_threshold is not None:
            flag = f"--grasp {args.grasp}" if args.grasp not in ("own", "expert") else "--grasp-threshold"
            raise ValueError(f"{flag}: the grasp decision of a TD3 + BC checkpoint; --policy {args.policy} makes "
                             "its own")
        make, label = POLICIES[args.policy], args.policy
    else:
        from hoi_agents.handover_policy import load_actor_policy

        import torch

        bundled = args.policy == "bundled"
        if not bundled and not Path(args.policy).is_file():
            raise FileNotFoundError(f"--policy {args.policy}: neither {', '.join(POLICIES)}, bundled nor a checkpoint "
                                    "file")
        if args.torch_threads < 1:
            raise ValueError(f"--torch-threads must be positive, got {args.torch_threads}")
        torch.set_num_threads(args.torch_threads)
        policy = load_actor_policy(None if bundled else args.policy, grasp=args.grasp)
        if args.grasp_threshold is not None:
            if policy.predictor is None:
                raise ValueError(f"--grasp-threshold: {args.policy} decides with the expert (--grasp {args.grasp}); "
                                 "the threshold is a grasp predictor's")
            policy.predictor.threshold = checks.check_in_range("--grasp-threshold", args.grasp_threshold, 0.0, 1.0)
        make, label = (lambda: policy), policy.name
        own = policy.env_kwargs["grasp_standoff"]
        if standoff not in (None, own):
            raise ValueError(f"--grasp-standoff {standoff}: {args.policy} was trained with {own} (its own "
                             "is used without the flag)")
        standoff = own
    env_kwargs = {"depth_noise": args.depth_noise}
    if standoff is not None:
        env_kwargs["grasp_standoff"] = checks.check_in_range("--grasp-standoff", standoff, 0.0, MAX_GRASP_STANDOFF)
    if args.scenes is not None:
        every = load_handover_set("ycb", args.split, args.subset)
        bad = [i for i in args.scenes if not 0 <= i < len(every)]
        if bad:
            raise ValueError(f"--scenes {bad}: the {args.split} {args.subset} subset has scenes 0-{len(every) - 1}")
        env_kwargs["scenes"] = [every[i] for i in args.scenes]
    stem = args.policy if args.policy in (*POLICIES, "bundled") else "td3bc"
    out = Path(args.out) if args.out else Path("out") / f"handover_{stem}_{args.split}_{args.subset}"
    check_out(out)
    return make, label, env_kwargs, out


def run_args(args: argparse.Namespace, prepared: tuple[Callable, str, dict, Path]) -> None:
    """The benchmark rows of the policy in each setting; prints the table."""
    make, name, env_kwargs, out = prepared
    start = time.perf_counter()
    rows, episodes = {}, {}
    noise = f", depth noise {args.depth_noise:g}" if args.depth_noise else ""
    for setting in args.setting:
        for parts in args.mislabel_parts:
            mislabelled = f", {parts}/{N_HAND_PARTS} hand parts mislabelled" if args.mislabel_parts != [0] else ""
            label = f"{name}, {setting}, {args.split} {args.subset}{noise}{mislabelled}"
            rows[label], episodes[label] = benchmark(make(), setting, args.split, args.subset, args.limit,
                                                     show_progress=not args.quiet, mislabel_parts=parts, **env_kwargs)
    meta = {"policy": args.policy, "grasp": str(args.grasp), "split": args.split, "subset": args.subset, "scenes": args.scenes,
            "grasp_standoff": env_kwargs.get("grasp_standoff", GRASP_STANDOFF), "grasp_threshold": args.grasp_threshold,
            "limit": args.limit, "depth_noise": args.depth_noise, "mislabel_parts": args.mislabel_parts,
            "wall_clock_s": round(time.perf_counter() - start, 1)}
    write_report(rows, episodes, out, meta)
    print(Path(f"{out}.md").read_text())
    print(f"wrote {out}.json and {out}.md")
