"""The ``hoi`` command line: ``hoi train <task>``, ``hoi eval <task>``, ``hoi plot``, ``hoi rollout artigrasp``.

    hoi train dgrasp --run-dir runs/dgrasp [--algo ppo] [--resume] [--iterations 300] [--env.split train]
                     [--env.objects ycb/025_mug ycb/006_mustard_bottle] [--env.contact-reward false]
                     [--env.flat true] [--ppo.lr 3e-4] [--workers 2] ...
    hoi train dgrasp --algo td3 --run-dir runs/td3 [--preset residual] [--td3.noise ou] [--td3.bc-weight 2.5] ...
    hoi eval dgrasp [--policy runs/dgrasp/checkpoint.pt | bundled] [--splits train test]
                    [--baselines] [--motion --goals 100] [--out runs/dgrasp/dgrasp_eval]
    hoi train handover --run-dir runs/handover [--algo td3bc] [--preset cpu | spec | small] [--resume]
                       [--iterations 1000] [--env.subset test --env.scenes 2 29 30] [--td3.bc-weight 1]
                       [--stage1.explore-ratio 0.5] [--net.points 256] [--eval-every 20] ...
    hoi train handover --stage 2 --init runs/handover --run-dir runs/handover2 [--stage2.grasp runs/grasp] ...
    hoi train handover --algo grasp-predictor --run-dir runs/grasp [--env.scenes 8 18 28] [--data.poses-per-scene 40]
    hoi eval handover [--policy expert | expert-no-hand | runs/handover/checkpoint.pt] [--grasp expert | runs/grasp]
                      [--setting sequential simultaneous] [--split s0] [--subset test] [--scenes 2 29 30]
                      [--out out/handover_expert_s0_test]
    hoi eval artigrasp [--policy runs/ag_both | --policy-right runs/ag_right --policy-left runs/ag_left]
                       [--baselines] [--objects arctic/phone ...] [--goals 10] [--out out/artigrasp_eval]
    hoi plot runs/dgrasp [--out runs/dgrasp/curves.png]
    hoi rollout artigrasp [--object arctic/mixer ...] [--references right2:right1 ...] [--angles 1.0]
                          [--controller D-Grasp-adapted | --policy runs/ag_both] [--size 320 240] [--out out/rollout]

The tasks and algorithms are those of ``hoi_agents.registry``. Every field of the algorithm's run
config (PPO: ``hoi_agents.config.TrainConfig``; TD3: ``hoi_agents.config.TD3RunConfig``; TD3 + BC:
``hoi_agents.handover_config.TD3BCConfig``; the grasp predictor: ``GraspPredictorConfig``)
and of the task's env config is a flag (nested fields as ``--env.x``, ``--ppo.x``, underscores
written as dashes); ``--preset`` (where the algorithm has presets) sets a new run's defaults first. Bad input ends with one line
``hoi: error: ...`` and exit code 1 before any work starts; training stops its worker processes on
every way out.
"""

from __future__ import annotations

import hoi_agents.headless  # noqa: F401  (first: MUJOCO_GL before mujoco is imported)

import argparse
import contextlib
import dataclasses
import inspect
import io
import json
import sys
import textwrap
import time
import tokenize
import types
import typing
from pathlib import Path

from hoi_agents import registry, rollout_artigrasp
from hoi_agents.config import differences, to_dict

AGENT_DEPS = {"torch", "torchrl", "tensordict", "tensorboard", "matplotlib", "ray"}  # the "agents" extra


class CLIError(Exception):
    """An expected failure (bad input, a missing file): ``main`` prints it as one line."""


@contextlib.contextmanager
def expected(*types: type[BaseException]):
    """Turn ``types`` raised inside the block into ``CLIError`` (one line, no traceback)."""
    try:
        yield
    except types as exc:
        raise CLIError(str(exc)) from exc


def _bool(text: str) -> bool:
    value = text.strip().lower()
    if value in ("1", "true", "yes", "on"):
        return True
    if value in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def flag(name: str) -> str:
    """The flag of a dotted config field: ``ppo.max_grad_norm`` → ``--ppo.max-grad-norm``."""
    return "--" + name.replace("_", "-")


def field_comments(cls: type) -> dict[str, str]:
    """The ``# comment`` after each field of a dataclass in its source (with the comment lines right
    below it), its bases' too, so ``hoi train --help`` says what the config says."""
    comments: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        names, field, row = set(vars(klass).get("__annotations__", {})), None, -1
        for tok in tokenize.generate_tokens(io.StringIO(textwrap.dedent(inspect.getsource(klass))).readline):
            if tok.type != tokenize.COMMENT:
                continue
            code, text = tok.line[:tok.start[1]].strip(), tok.string.lstrip("# ").strip()
            if code:  # a comment after code: a field's if the code declares one
                field = code.split(":", 1)[0].strip() if ":" in code else None
                if field in names:
                    comments[field], row = text, tok.start[0]
            elif field in names and tok.start[0] == row + 1:  # continues the field's comment
                comments[field], row = f"{comments[field]} {text}", tok.start[0]
    return comments


def _show(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return " ".join(map(str, value)) if value else "none"
    return repr(value) if value == "" else str(value)


def _parse(hint) -> tuple[typing.Callable[[str], object], str]:
    """The argparse type and metavar of a field annotated ``hint`` (``X | None``: also 'none')."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in args:
        (kind,) = [a for a in args if a is not type(None)]
        parse_kind, metavar = _parse(kind)

        def parse(text: str):
            return None if text.strip().lower() == "none" else parse_kind(text)
        parse.__name__ = getattr(parse_kind, "__name__", kind.__name__)  # argparse's "invalid int value"
        return parse, f"{metavar}|none"
    return (_bool if hint is bool else hint), hint.__name__.upper()


def _add_fields(parser: argparse.ArgumentParser, cfg, prefix: str = "") -> None:
    """A flag for every leaf field of the dataclass ``cfg`` (a nested one's as ``--field.name``),
    with the field's comment and ``cfg``'s value as its default."""
    hints, comments = typing.get_type_hints(type(cfg)), field_comments(type(cfg))
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            _add_fields(parser, value, f"{prefix}{f.name}.")
            continue
        hint = hints[f.name]
        common = dict(dest=(prefix + f.name).replace(".", "__"), default=argparse.SUPPRESS,
                      help=f"{comments.get(f.name, f.name.replace('_', ' '))} (default: {_show(value)})")
        if typing.get_origin(hint) is tuple:
            item = typing.get_args(hint)[0]
            parser.add_argument(flag(prefix + f.name), nargs="*", type=item, metavar=item.__name__.upper(), **common)
        else:
            kind, metavar = _parse(hint)
            parser.add_argument(flag(prefix + f.name), type=kind, metavar=metavar, **common)


def _apply(cfg, values: dict, prefix: str = ""):
    """``cfg`` with the flags in ``values`` (argparse's dests) applied, nested dataclasses too."""
    changes = {}
    for f in dataclasses.fields(cfg):
        value, dest = getattr(cfg, f.name), (prefix + f.name).replace(".", "__")
        if dataclasses.is_dataclass(value):
            changes[f.name] = _apply(value, values, f"{prefix}{f.name}.")
        elif dest in values:
            changes[f.name] = tuple(values[dest]) if isinstance(values[dest], list) else values[dest]
    return dataclasses.replace(cfg, **changes)


def config_from_args(args: argparse.Namespace, base=None):
    """``base`` (default: the run config of the command's task and algorithm) with every flag that
    was given applied; exits with ``hoi: error: --flag ...`` for a value outside its domain."""
    if base is None:
        base = registry.run_config(registry.TASKS[args.task], registry.ALGORITHMS[args.algo],
                                   getattr(args, "preset", None))
    cfg = _apply(base, vars(args))
    try:
        cfg.validate(spell=flag)
    except (TypeError, ValueError) as exc:
        raise SystemExit(f"hoi: error: {exc}") from None
    return cfg


def _writable_dir(path: Path, what: str) -> None:
    """Create ``path`` if needed and prove a file can be written in it (CLIError if not)."""
    from hoi_gym.io import check_writable_dir

    try:
        check_writable_dir(path)
    except OSError as exc:
        raise CLIError(f"{what} {exc.strerror}") from None


# ----------------------------------------------------------------------------- commands

def _is_interrupt(exc: BaseException | None) -> bool:
    """Ctrl-C, also when a library turned it into another error while unwinding (tensordict raises
    a RuntimeError if the KeyboardInterrupt lands inside the PPO loss)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__context__
    return False


def _kept_before_training(run_dir: Path) -> str:
    """What an interrupt while a trainer was being made leaves in ``run_dir``, and how to go on."""
    from hoi_agents import demonstrations
    from hoi_agents.run_folder import CHECKPOINT

    if (run_dir / CHECKPOINT).exists():
        return f"{run_dir / CHECKPOINT} is as it was; continue with --resume"
    if (run_dir / demonstrations.FILE).exists():
        return (f"no checkpoint yet; the same command reuses the demonstrations saved in {run_dir / demonstrations.FILE} "
                "(made with the same references and settings)")
    return "no checkpoint yet; the same command starts the run over"


def train(args: argparse.Namespace) -> None:
    import gymnasium

    from hoi_agents import checkpoint
    from hoi_agents.run_folder import CONFIG

    task, algorithm = registry.TASKS[args.task], registry.ALGORITHMS[args.algo]
    trainer_class = algorithm.trainer_class()
    run_dir = Path(args.run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise CLIError(f"--run-dir {run_dir} is a file, not a folder")
    if args.resume:  # the run's own settings; flags that would change them are refused
        if getattr(args, "preset", None) is not None:
            raise CLIError("--preset sets a new run's defaults; --resume continues with the run's own: drop --preset")
        with expected(ValueError):
            saved = trainer_class.saved_config(run_dir)
        cfg = config_from_args(args, base=saved)
        changed = differences(saved, cfg, ignore=trainer_class.RESUMABLE)
        if changed:
            raise CLIError(f"--resume continues {run_dir} with its own settings; these flags would change them: "
                           + ", ".join(f"{flag(n)} {_show(b)} (the run's: {_show(a)})" for n, a, b in changed)
                           + "; drop them, or start a new run in another --run-dir")
    else:
        cfg = config_from_args(args, base=registry.run_config(task, algorithm, getattr(args, "preset", None)))
    try:
        with expected(ValueError, gymnasium.error.Error):  # bad env settings, unknown gym id, ...
            trainer = trainer_class(cfg, run_dir, resume=args.resume)  # refuses a missing or an existing run
    except BaseException as exc:  # Ctrl-C in a warm start (minutes of demonstrations and fitting)
        if not _is_interrupt(exc):
            raise
        print(f"hoi: interrupted before training started; {_kept_before_training(run_dir)}", file=sys.stderr)
        raise SystemExit(130) from None
    with trainer:  # every way out of this block stops the collector's workers
        if trainer.iteration >= cfg.iterations and args.resume:
            print(f"{trainer.checkpoint_path} already holds iteration {trainer.iteration} (--iterations "
                  f"{cfg.iterations}): nothing to train; pass a larger --iterations to continue")
            return
        _writable_dir(run_dir, "--run-dir")
        checkpoint.write_text_atomic(json.dumps(to_dict(trainer.cfg), indent=2), run_dir / CONFIG)
        if trainer.iteration >= cfg.iterations:  # a new run of --iterations 0: its warm start, saved
            print(f"{trainer.checkpoint_path} holds the warm start alone (iteration 0); "
                  "continue it with --resume --iterations N")
            return
        start = time.perf_counter()
        try:
            trainer.train(progress=not args.quiet)
        except BaseException as exc:  # Ctrl-C or a failed write: the checkpoint holds the last finished interval
            saved_msg = ("no checkpoint yet" if trainer.saved_iteration is None else
                         f"{trainer.checkpoint_path} holds iteration {trainer.saved_iteration}; continue with --resume")
            if _is_interrupt(exc):
                print(f"hoi: interrupted during iteration {trainer.iteration + 1}; {saved_msg}", file=sys.stderr)
                raise SystemExit(130) from None
            if isinstance(exc, OSError):  # disk full, folder removed, ...
                raise CLIError(f"{exc}; {saved_msg}") from None
            raise
    print(f"trained to iteration {trainer.iteration} ({trainer.frames} frames) in {time.perf_counter() - start:.0f} s; "
          f"checkpoint {trainer.checkpoint_path}")


def evaluate(args: argparse.Namespace) -> None:
    evaluation = registry.TASKS[args.task].evaluation
    with expected(ValueError):  # every input is checked before the first episode
        prepared = evaluation.prepare(args)
    evaluation.run(args, prepared)


def plot(args: argparse.Namespace) -> None:
    from hoi_agents.plot import plot_progress

    with expected(ValueError):  # a malformed progress.csv
        out = plot_progress(Path(args.run_dir), Path(args.out) if args.out else None)
    print(f"wrote {out}")


def rollout(args: argparse.Namespace) -> None:
    with expected(ValueError):  # every input is checked before the first step
        prepared = rollout_artigrasp.prepare_args(args)
    rollout_artigrasp.run_args(args, prepared)


def parser(algorithm: str = registry.DEFAULT_ALGORITHM) -> argparse.ArgumentParser:
    """``hoi``'s parser: ``train`` and ``eval`` subcommands for the registered tasks (the train
    flags those of ``algorithm``, which decides them; a task it does not train gets its own
    default's), and ``plot``."""
    p = argparse.ArgumentParser(prog="hoi", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train a policy").add_subparsers(dest="task", required=True)
    for task in (t for t in registry.TASKS.values() if t.config is not None):
        algo = registry.ALGORITHMS[algorithm if task.trains_with(algorithm) else task.default_algorithm()]
        cfg = registry.run_config(task, algo)
        tp = t.add_parser(task.name, help=f"{task.summary}: {', '.join(task.gym_ids)}",
                          description=f"{algo.summary} on {task.summary} ({', '.join(task.gym_ids)}). Each config "
                                      f"flag defaults to {type(cfg).__name__} (--env.*: {task.config.__name__}); "
                                      "with --resume, to the run's own config.")
        algos = [a for a in registry.ALGORITHMS.values() if task.trains_with(a.name)]
        tp.add_argument("--algo", default=algo.name, choices=[a.name for a in algos],
                        help="training algorithm, whose flags follow: "
                             + ", ".join(f"{a.name} ({a.summary})" for a in algos)
                             + f" (default: {task.default_algorithm()})")
        if algo.presets:
            tp.add_argument("--preset", default=None, choices=list(algo.presets),
                            help="a new run's defaults, before the flags given: " + ", ".join(algo.presets)
                                 + " (default: none, the config's own defaults)")
        tp.add_argument("--run-dir", required=True, help="output folder: checkpoint.pt, progress.csv, tb/, config.json")
        tp.add_argument("--resume", action="store_true",
                        help="continue the run in --run-dir from its checkpoint, with its own settings (only "
                             "its length and intervals, --iterations, --checkpoint-every, ..., may change)")
        tp.add_argument("--quiet", action="store_true", help="no progress bar")
        _add_fields(tp, cfg)
        tp.set_defaults(func=train)

    e = sub.add_parser("eval", help="evaluate a policy").add_subparsers(dest="task", required=True)
    for task in registry.TASKS.values():
        if task.evaluation is not None:
            ep = e.add_parser(task.name, help=task.evaluation.summary)
            task.evaluation.arguments(ep)
            ep.set_defaults(func=evaluate)

    pl = sub.add_parser("plot", help="learning-curve PNG from a run's progress.csv")
    pl.add_argument("run_dir", help="a run folder of hoi train")
    pl.add_argument("--out", default=None, help="PNG path (default <run_dir>/curves.png)")
    pl.set_defaults(func=plot)

    ro = sub.add_parser("rollout", help="run a scripted sequence, write its video and 4D track").add_subparsers(
        dest="task", required=True)
    ra = ro.add_parser("artigrasp", help="ArtiGrasp sequences: grasp, relocate, release, approach, articulate",
                       description=rollout_artigrasp.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    rollout_artigrasp.add_arguments(ra)
    ra.set_defaults(func=rollout)
    return p


def _chosen_algorithm(argv: list[str]) -> str:
    """The algorithm a command line asks for (the train flags depend on it), after checking its
    task and algorithm against the registry (CLIError listing the registered ones)."""
    command = argv[0] if argv else None
    if command in ("train", "eval") and len(argv) > 1 and not argv[1].startswith("-"):
        names = [t.name for t in registry.TASKS.values()
                 if (t.config if command == "train" else t.evaluation) is not None]
        if argv[1] not in names:
            raise CLIError(f"unknown task {argv[1]!r} for hoi {command}; registered: {', '.join(names)}")
    if command != "train":
        return registry.DEFAULT_ALGORITHM
    task = registry.TASKS.get(argv[1]) if len(argv) > 1 else None
    pre = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    pre.add_argument("--algo", default=None)
    name = pre.parse_known_args(argv)[0].algo
    if name is None:
        return task.default_algorithm() if task is not None else registry.DEFAULT_ALGORITHM
    if name not in registry.ALGORITHMS:
        raise CLIError(f"unknown algorithm {name!r} (--algo); registered: {', '.join(registry.ALGORITHMS)}")
    if task is not None and not task.trains_with(name):
        raise CLIError(f"--algo {name} does not train {task.name}; its algorithms: {', '.join(task.algorithms)}")
    return name


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser(_chosen_algorithm(argv)).parse_args(argv)
    except CLIError as exc:
        raise SystemExit(f"hoi: error: {exc}") from None
    try:
        args.func(args)
    except CLIError as exc:
        raise SystemExit(f"hoi: error: {exc}") from None
    except OSError as exc:  # missing, unwritable or full: the message names the path
        raise SystemExit(f"hoi: error: {exc}") from None
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in AGENT_DEPS:
            raise
        raise SystemExit(f"hoi: error: hoi {args.command} needs {exc.name}, which is not installed; install the "
                         f'agents extra: pip install "hoi-gym[agents]"') from None
    except KeyboardInterrupt:
        raise SystemExit(130) from None


if __name__ == "__main__":
    main(sys.argv[1:])
