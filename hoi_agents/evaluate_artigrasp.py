"""``hoi eval artigrasp``: the ArtiGrasp evaluation protocol of ``hoi_gym.artigrasp_evaluation``
(articulation at the SPEC's target angles, relocation to random 6D goals) for a trained policy
("ours": a stage-3 run with ``--policy``, or a stage-1 and a stage-2 run with ``--policy-right``
and ``--policy-left``; :mod:`hoi_agents.artigrasp_policy`) and the scripted baselines PD+IK and
D-Grasp-adapted (``--baselines``), in one table; writes <out>.json and <out>.md.

Imports no torch until a policy is loaded (the CLI builds its flags from here).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from hoi_agents.evaluate import check_out
from hoi_gym import artigrasp_evaluation as protocol

DEFAULT_OUT = Path("out") / "artigrasp_eval"


def add_policy_arguments(parser: argparse.ArgumentParser) -> None:
    """``--policy`` / ``--policy-right`` / ``--policy-left``: the trained hands (``POLICY_FLAGS``), as
    :func:`hoi_agents.artigrasp_policy.learned_method` takes them."""
    parser.add_argument("--policy", default=None, metavar="RUN",
                        help="a stage-3 run of hoi train artigrasp (its folder, checkpoint.pt or exported policy "
                             "file): both hands ('ours')")
    parser.add_argument("--policy-right", default=None, metavar="RUN",
                        help="a stage-1 run: the right hand (with --policy-left)")
    parser.add_argument("--policy-left", default=None, metavar="RUN",
                        help="a stage-2 run: the left hand (with --policy-right)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hoi eval artigrasp``."""
    add_policy_arguments(parser)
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


POLICY_FLAGS = ("policy", "policy_right", "policy_left")


def prepare_args(args: argparse.Namespace) -> tuple[dict, list, Path, dict]:
    """Every input check before the first episode: something to evaluate, the trained runs
    (loaded: ArtiGrasp runs of the flag's stage, hands that share their env settings), the objects
    (known, with references), the targets (within each object's hinge limits), ``--goals``,
    ``--workers``, ``--out`` (writable). Returns the methods, the episodes, the out stem and what
    the learned row was made of."""
    learned = any(getattr(args, name) for name in POLICY_FLAGS)
    if not (args.baselines or learned):
        raise ValueError("nothing to evaluate: pass --policy RUN (a stage-3 run), --policy-right RUN --policy-left RUN "
                         "(stage-1 and stage-2 runs) and/or --baselines")
    if isinstance(args.workers, bool) or args.workers < 1:
        raise ValueError(f"--workers must be a positive integer, got {args.workers}")
    objects = args.objects if args.objects is not None else protocol.bundled_objects()
    episodes = protocol.protocol_episodes(objects, args.targets, args.goals, args.seed, args.relative_targets, args.tasks)
    out = Path(args.out)
    check_out(out)
    methods, sources = {}, {}
    if learned:
        from hoi_agents.artigrasp_policy import learned_method

        method, sources = learned_method(args.policy, args.policy_right, args.policy_left)
        methods[method.name] = method
    if args.baselines:
        methods |= protocol.baseline_methods()
    return methods, episodes, out, sources


def header(args: argparse.Namespace, objects: list[str], sources: dict) -> str:
    """The table's first lines: what ran (the learned row's runs), and where it departs from the full protocol."""
    reduced = []
    if args.goals != protocol.task.N_RELOCATION_GOALS:
        reduced.append(f"{args.goals} goals per relocation setup instead of {protocol.task.N_RELOCATION_GOALS}")
    if list(args.targets) != list(protocol.ARTICULATION_TARGETS):
        reduced.append(f"targets {args.targets} rad instead of {list(protocol.ARTICULATION_TARGETS)}")
    if set(args.tasks) != set(protocol.TASKS):
        reduced.append(f"only {args.tasks}")
    lines = [f"ArtiGrasp protocol on the {protocol.EVAL_SPLIT} references of {', '.join(objects)} "
             f"(free base, {', '.join(args.tasks)}; "
             f"targets {'relative to the start angle' if args.relative_targets else 'absolute'})."]
    if sources:
        lines.append("ours: the mean actions of " + ", ".join(f"{flag} {s['path']} (iteration {s['iteration']}, "
                                                              f"{s['frames']} frames)" for flag, s in sources.items())
                     + ", in the env settings it was trained with.")
    if reduced:
        lines.append("REDUCED: " + "; ".join(reduced) + ".")
    lines.append("Suc.G / PE / AE from the relocation episodes, Suc.A / AAE / SD from the articulation episodes; "
                 "Suc.T per decoupled episode (not the thesis' composed sequences). Frames: control steps (10 ms).")
    return "\n\n".join(lines) + "\n"


def run_args(args: argparse.Namespace, prepared: tuple[dict, list, Path, dict]) -> None:
    """Run every method on the episodes ``prepare_args`` made; write and print the table."""
    methods, episodes, out, sources = prepared
    start = time.perf_counter()
    results = protocol.evaluate_artigrasp(methods, episodes, args.seed, args.workers)
    objects = list(dict.fromkeys(e.object for e in episodes))
    command = ("hoi eval artigrasp"
               + "".join(f" {flag} {source['path']}" for flag, source in sources.items())
               + (" --baselines" if args.baselines else "")
               + (f" --objects {' '.join(args.objects)}" if args.objects else "")
               + (f" --tasks {' '.join(args.tasks)}" if set(args.tasks) != set(protocol.TASKS) else "")
               + (f" --targets {' '.join(map(str, args.targets))}" if list(args.targets) != list(protocol.ARTICULATION_TARGETS) else "")
               + (" --relative-targets" if args.relative_targets else "")
               + (f" --goals {args.goals}" if args.goals != protocol.task.N_RELOCATION_GOALS else "")
               + (f" --seed {args.seed}" if args.seed else "") + f" --workers {args.workers} --out {args.out}")
    meta = {"command": command, "policies": sources, "env_kwargs": {n: dict(m.env_kwargs) for n, m in methods.items()},
            "objects": objects, "tasks": args.tasks, "targets": args.targets,
            "relative_targets": args.relative_targets, "goals": args.goals, "seed": args.seed, "workers": args.workers,
            "mujoco": mujoco.__version__, "wall_clock_s": round(time.perf_counter() - start, 1)}
    protocol.write_results(results, out, meta, header(args, objects, sources) + f"\nCommand: `{command}`\n")
    print(out.with_suffix(".md").read_text())
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")
