"""``hoi eval artigrasp``: the ArtiGrasp evaluation protocol of ``hoi_gym.artigrasp_evaluation``
(articulation at the SPEC's target angles, relocation to random 6D goals) for the scripted
baselines PD+IK and D-Grasp-adapted; writes <out>.json and <out>.md.

Learned per-hand policies plug in through ``hoi_gym.artigrasp_evaluation.Method`` (per-agent
callables); this command does not load checkpoints yet.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from hoi_agents.evaluate import check_out
from hoi_gym import artigrasp_evaluation as protocol

DEFAULT_OUT = Path("out") / "artigrasp_eval"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hoi eval artigrasp``."""
    parser.add_argument("--baselines", action="store_true", help="evaluate the PD+IK and D-Grasp-adapted baselines")
    parser.add_argument("--objects", nargs="+", default=None,
                        help="articulated objects, e.g. arctic/ketchup (default: every bundled one with references "
                             "of both kinds for both hands)")
    parser.add_argument("--tasks", nargs="+", default=list(protocol.TASKS), choices=list(protocol.TASKS),
                        help="which episodes to run (default: both)")
    parser.add_argument("--targets", nargs="+", type=float, default=list(protocol.ARTICULATION_TARGETS),
                        help="articulation target angles [rad] (default: 0.5 0.75 1.0 1.25 1.5, as SPEC)")
    parser.add_argument("--relative-targets", action="store_true",
                        help="the targets are turns from the start angle, clipped into the hinge limits")
    parser.add_argument("--goals", type=int, default=protocol.task.N_RELOCATION_GOALS,
                        help="random 6D goals per relocation setup (default: 30, as SPEC)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the goals and episodes (default: 0)")
    parser.add_argument("--workers", type=int, default=1, help="processes (the results do not depend on it)")
    parser.add_argument("--out", default=str(DEFAULT_OUT),
                        help=f"output stem: <out>.json and <out>.md (default: {DEFAULT_OUT})")


def prepare_args(args: argparse.Namespace) -> tuple[dict, list, Path]:
    """Every input check before the first episode: something to evaluate, the objects (known, with
    references), the targets (within each object's hinge limits), ``--goals``, ``--workers``,
    ``--out`` (writable). Returns the methods, the episodes and the out stem."""
    if not args.baselines:
        raise ValueError("nothing to evaluate: pass --baselines (learned ArtiGrasp policies are not wired into "
                         "this command yet)")
    if isinstance(args.workers, bool) or args.workers < 1:
        raise ValueError(f"--workers must be a positive integer, got {args.workers}")
    objects = args.objects if args.objects is not None else protocol.bundled_objects()
    episodes = protocol.protocol_episodes(objects, args.targets, args.goals, args.seed, args.relative_targets, args.tasks)
    out = Path(args.out)
    check_out(out)
    return protocol.baseline_methods(), episodes, out


def header(args: argparse.Namespace, objects: list[str]) -> str:
    """The table's first lines: what ran, and where it departs from the full protocol."""
    reduced = []
    if args.goals != protocol.task.N_RELOCATION_GOALS:
        reduced.append(f"{args.goals} goals per relocation setup instead of {protocol.task.N_RELOCATION_GOALS}")
    if list(args.targets) != list(protocol.ARTICULATION_TARGETS):
        reduced.append(f"targets {args.targets} rad instead of {list(protocol.ARTICULATION_TARGETS)}")
    if set(args.tasks) != set(protocol.TASKS):
        reduced.append(f"only {args.tasks}")
    lines = [f"ArtiGrasp protocol on {', '.join(objects)} (free base, {', '.join(args.tasks)}; "
             f"targets {'relative to the start angle' if args.relative_targets else 'absolute'})."]
    if reduced:
        lines.append("REDUCED: " + "; ".join(reduced) + ".")
    lines.append("Suc.G / PE / AE from the relocation episodes, Suc.A / AAE / SD from the articulation episodes; "
                 "Suc.T per decoupled episode (not the thesis' composed sequences). Frames: control steps (10 ms).")
    return "\n\n".join(lines) + "\n"


def run_args(args: argparse.Namespace, prepared: tuple[dict, list, Path]) -> None:
    """Run every method on the episodes ``prepare_args`` made; write and print the table."""
    methods, episodes, out = prepared
    start = time.perf_counter()
    results = protocol.evaluate_artigrasp(methods, episodes, args.seed, args.workers)
    objects = list(dict.fromkeys(e.object for e in episodes))
    command = ("hoi eval artigrasp --baselines"
               + (f" --objects {' '.join(args.objects)}" if args.objects else "")
               + (f" --tasks {' '.join(args.tasks)}" if set(args.tasks) != set(protocol.TASKS) else "")
               + (f" --targets {' '.join(map(str, args.targets))}" if list(args.targets) != list(protocol.ARTICULATION_TARGETS) else "")
               + (" --relative-targets" if args.relative_targets else "")
               + (f" --goals {args.goals}" if args.goals != protocol.task.N_RELOCATION_GOALS else "")
               + (f" --seed {args.seed}" if args.seed else "") + f" --workers {args.workers} --out {args.out}")
    meta = {"command": command, "objects": objects, "tasks": args.tasks, "targets": args.targets,
            "relative_targets": args.relative_targets, "goals": args.goals, "seed": args.seed, "workers": args.workers,
            "mujoco": mujoco.__version__, "wall_clock_s": round(time.perf_counter() - start, 1)}
    protocol.write_results(results, out, meta, header(args, objects) + f"\nCommand: `{command}`\n")
    print(out.with_suffix(".md").read_text())
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")
