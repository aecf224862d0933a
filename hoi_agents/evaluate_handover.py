"""``hoi eval handover``: a policy through the handover benchmark of ``hoi_gym.handover_benchmark``
(HandoverSim's table) in one or both settings on one split's subset; writes <out>.json and <out>.md.

Policies: ``expert`` (:class:`hoi_gym.experts.HandoverExpert`) and ``expert-no-hand`` (its "no hand
awareness" variant). Learned handover policies (TD3+BC) join this list when they exist.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hoi_gym.envs.handover import SETTINGS
from hoi_gym.experts import ExpertConfig, HandoverExpert
from hoi_gym.handover_benchmark import benchmark, write_report
from hoi_gym.human.sets import SPLIT_KINDS, SUBSETS
from hoi_agents.evaluate import check_out

POLICIES = {"expert": lambda: HandoverExpert(),
            "expert-no-hand": lambda: HandoverExpert(ExpertConfig(hand_aware=False))}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hoi eval handover``."""
    parser.add_argument("--policy", default="expert", choices=list(POLICIES),
                        help="the policy: expert (hand-aware grasp planner) or expert-no-hand (default: expert)")
    parser.add_argument("--setting", nargs="+", default=["sequential"], choices=list(SETTINGS),
                        help="sequential (the robot moves once the human stops) and/or simultaneous")
    parser.add_argument("--split", default="s0", choices=list(SPLIT_KINDS), help="scene split (default: s0)")
    parser.add_argument("--subset", default="test", choices=[*SUBSETS, "all"], help="subset of the split (default: test)")
    parser.add_argument("--limit", type=int, default=None, help="only the first N scenes (default: all)")
    parser.add_argument("--out", default=None,
                        help="output stem: <out>.json and <out>.md (default: out/handover_<policy>_<split>_<subset>)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def prepare_args(args: argparse.Namespace) -> Path:
    """Every input check before the first episode: ``--limit`` and ``--out`` (writable); returns the out stem."""
    if args.limit is not None and args.limit < 1:
        raise ValueError(f"--limit must be positive, got {args.limit}")
    out = Path(args.out) if args.out else Path("out") / f"handover_{args.policy}_{args.split}_{args.subset}"
    check_out(out)
    return out


def run_args(args: argparse.Namespace, out: Path) -> None:
    """The benchmark rows of the policy in each setting; prints the table."""
    start = time.perf_counter()
    rows, episodes = {}, {}
    for setting in args.setting:
        label = f"{args.policy}, {setting}, {args.split} {args.subset}"
        rows[label], episodes[label] = benchmark(POLICIES[args.policy](), setting, args.split, args.subset,
                                                 args.limit, show_progress=not args.quiet)
    meta = {"policy": args.policy, "split": args.split, "subset": args.subset, "limit": args.limit,
            "wall_clock_s": round(time.perf_counter() - start, 1)}
    write_report(rows, episodes, out, meta)
    print(Path(f"{out}.md").read_text())
    print(f"wrote {out}.json and {out}.md")
