"""The ``hoi`` command line: ``hoi train dgrasp``, ``hoi eval dgrasp``, ``hoi plot``.

    hoi train dgrasp --run-dir runs/dgrasp [--resume] [--iterations 300] [--env.split train]
                     [--env.objects ycb/025_mug ycb/006_mustard_bottle] [--env.contact-reward false]
                     [--env.flat true] [--ppo.lr 3e-4] [--workers 2] ...
    hoi eval dgrasp [--policy runs/dgrasp/checkpoint.pt | bundled] [--splits train test]
                    [--baselines] [--motion --goals 100] [--out runs/dgrasp/dgrasp_eval]
    hoi plot runs/dgrasp [--out runs/dgrasp/curves.png]

Every field of ``hoi_agents.config.TrainConfig`` is a flag (nested fields as ``--env.x`` and
``--ppo.x``, underscores written as dashes). Bad input ends with one line ``hoi: error: ...`` and exit
code 1 before any work starts; training stops its worker processes on every way out.
"""

from __future__ import annotations

import hoi_agents.headless  # noqa: F401  (first: MUJOCO_GL before mujoco is imported)

import argparse
import contextlib
import copy
import dataclasses
import inspect
import io
import json
import sys
import time
import tokenize
import typing
from pathlib import Path

from hoi_agents.config import EnvConfig, PPOConfig, TrainConfig, differences, problems, to_dict

_NESTED = {"env": EnvConfig, "ppo": PPOConfig}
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
    """The ``# comment`` after each field of a dataclass in its source (with continuation lines),
    so ``hoi train --help`` says what config.py says."""
    comments: dict[str, str] = {}
    current = None
    tokens = tokenize.generate_tokens(io.StringIO(inspect.getsource(cls)).readline)
    for tok in tokens:
        if tok.type == tokenize.NAME and current is None and tok.line[:tok.start[1]].strip() == "":
            current = tok.string if ":" in tok.line else None
        elif tok.type == tokenize.COMMENT:
            name = current or (list(comments)[-1] if comments and tok.line.strip().startswith("#") else None)
            if name is not None:
                comments[name] = (comments.get(name, "") + " " + tok.string.lstrip("# ")).strip()
        elif tok.type == tokenize.NEWLINE:
            current = None
    return comments


def _show(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return " ".join(map(str, value)) if value else "none"
    return repr(value) if value == "" else str(value)


def _add_fields(parser: argparse.ArgumentParser, cls: type, prefix: str = "") -> None:
    hints, comments, defaults = typing.get_type_hints(cls), field_comments(cls), cls()
    for f in dataclasses.fields(cls):
        if f.name in _NESTED and not prefix:
            _add_fields(parser, _NESTED[f.name], f"{f.name}.")
            continue
        hint = hints[f.name]
        dest = (prefix + f.name).replace(".", "__")
        help_ = f"{comments.get(f.name, f.name.replace('_', ' '))} (default: {_show(getattr(defaults, f.name))})"
        if typing.get_origin(hint) is tuple:
            item = typing.get_args(hint)[0]
            parser.add_argument(flag(prefix + f.name), dest=dest, nargs="*", type=item, default=None,
                                metavar=item.__name__.upper(), help=help_)
        else:
            kind = _bool if hint is bool else hint
            parser.add_argument(flag(prefix + f.name), dest=dest, type=kind, default=None,
                                metavar=hint.__name__.upper(), help=help_)


def config_from_args(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """A copy of ``base`` (default TrainConfig()) with every flag that was given applied; exits
    with ``hoi: error: --flag ...`` for a value outside its domain."""
    cfg = copy.deepcopy(base) if base is not None else TrainConfig()
    values = vars(args)
    for name in list(_NESTED):
        sub = getattr(cfg, name)
        changes = {f.name: values[f"{name}__{f.name}"] for f in dataclasses.fields(sub)
                   if values.get(f"{name}__{f.name}") is not None}
        setattr(cfg, name, dataclasses.replace(sub, **{k: tuple(v) if isinstance(v, list) else v for k, v in changes.items()}))
    top = {f.name: values[f.name] for f in dataclasses.fields(cfg) if f.name not in _NESTED and values.get(f.name) is not None}
    cfg = dataclasses.replace(cfg, **top)
    bad = problems(cfg)
    if bad:
        raise SystemExit("hoi: error: " + "; ".join(f"{flag(name)} {message}" for name, message in bad))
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


def train(args: argparse.Namespace) -> None:
    import gymnasium

    from hoi_agents import checkpoint
    from hoi_agents.config import from_dict
    from hoi_agents.ppo import CHECKPOINT, PPOTrainer

    run_dir = Path(args.run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise CLIError(f"--run-dir {run_dir} is a file, not a folder")
    if args.resume:  # the run's own settings; flags that would change them are refused
        with expected(ValueError):
            saved = from_dict(TrainConfig, checkpoint.load(run_dir / CHECKPOINT)["config"])
        cfg = config_from_args(args, base=saved)
        changed = differences(saved, cfg, ignore=PPOTrainer.RESUMABLE)
        if changed:
            raise CLIError(f"--resume continues {run_dir} with its own settings; these flags would change them: "
                           + ", ".join(f"{flag(n)} {_show(b)} (the run's: {_show(a)})" for n, a, b in changed)
                           + "; drop them, or start a new run in another --run-dir")
    else:
        cfg = config_from_args(args)
    with expected(ValueError, gymnasium.error.Error):  # bad env settings, unknown gym id, ...
        trainer = PPOTrainer(cfg, run_dir, resume=args.resume)  # refuses a missing or an existing run
    with trainer:  # every way out of this block stops the collector's workers
        if trainer.iteration >= cfg.iterations:
            print(f"{run_dir / CHECKPOINT} already holds iteration {trainer.iteration} (--iterations "
                  f"{cfg.iterations}): nothing to train; pass a larger --iterations to continue")
            return
        _writable_dir(run_dir, "--run-dir")
        checkpoint.write_text_atomic(json.dumps(to_dict(trainer.cfg), indent=2), run_dir / "config.json")
        start = time.perf_counter()
        try:
            trainer.train(progress=not args.quiet)
        except BaseException as exc:  # Ctrl-C or a failed write: the checkpoint holds the last finished interval
            saved_msg = ("no checkpoint yet" if trainer.saved_iteration is None else
                         f"{run_dir / CHECKPOINT} holds iteration {trainer.saved_iteration}; continue with --resume")
            if _is_interrupt(exc):
                print(f"hoi: interrupted during iteration {trainer.iteration + 1}; {saved_msg}", file=sys.stderr)
                raise SystemExit(130) from None
            if isinstance(exc, OSError):  # disk full, folder removed, ...
                raise CLIError(f"{exc}; {saved_msg}") from None
            raise
    print(f"trained to iteration {trainer.iteration} ({trainer.frames} frames) in {time.perf_counter() - start:.0f} s; "
          f"checkpoint {run_dir / CHECKPOINT}")


def evaluate(args: argparse.Namespace) -> None:
    from hoi_agents import evaluate as ev

    compare = Path(args.compare) if args.compare else None
    with expected(ValueError):  # every input is checked before the first episode
        policy, compare_rows, out = ev.prepare(args.policy, args.splits, compare, Path(args.out) if args.out else None,
                                               args.limit, args.goals)
    ev.run(policy, args.policy, args.splits, args.baselines, args.motion, args.goals, args.limit, out, args.seed,
           compare, compare_rows)
    print(out.with_suffix(".md").read_text())
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")


def plot(args: argparse.Namespace) -> None:
    from hoi_agents.plot import plot_progress

    with expected(ValueError):  # a malformed progress.csv
        out = plot_progress(Path(args.run_dir), Path(args.out) if args.out else None)
    print(f"wrote {out}")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hoi", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train a policy").add_subparsers(dest="task", required=True)
    td = t.add_parser("dgrasp", help="PPO on HOI/DGrasp-v0 (or the Flat-RL motion env)",
                      description="PPO on HOI/DGrasp-v0 (or the Flat-RL motion env). Each config flag defaults to "
                                  "hoi_agents.config.TrainConfig; with --resume, to the run's own config.")
    td.add_argument("--run-dir", required=True, help="output folder: checkpoint.pt, progress.csv, tb/, config.json")
    td.add_argument("--resume", action="store_true",
                    help="continue the run in --run-dir from its checkpoint, with its own settings (only "
                         "--iterations and --checkpoint-every may change)")
    td.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_fields(td, TrainConfig)
    td.set_defaults(func=train)

    e = sub.add_parser("eval", help="evaluate a policy").add_subparsers(dest="task", required=True)
    ed = e.add_parser("dgrasp", help="the D-Grasp evaluation table (success, SimDist, interpenetration; MPE, geodesic)")
    ed.add_argument("--policy", default="bundled", help="checkpoint or policy file, or 'bundled' (default)")
    ed.add_argument("--splits", nargs="+", default=["train", "test"], choices=["train", "test", "all"],
                    help="reference splits of the policy's training collection (default: train test)")
    ed.add_argument("--baselines", action="store_true", help="add the Label+PD and Label+IK rows")
    ed.add_argument("--compare", default=None, help="add the rows of an earlier results JSON (e.g. results/dgrasp_baselines.json)")
    ed.add_argument("--motion", action="store_true", help="add the motion table over random easy and hard goals")
    ed.add_argument("--goals", type=int, default=100, help="goals per motion set (default: 100, as SPEC)")
    ed.add_argument("--limit", type=int, default=None, help="evaluate only the first N references of each split (default: all)")
    ed.add_argument("--seed", type=int, default=0, help="seed of the episodes and goals (default: 0)")
    ed.add_argument("--out", default=None,
                    help="output stem: <out>.json and <out>.md (default: <run>/dgrasp_eval for a run's checkpoint.pt, "
                         "else out/dgrasp_eval_<policy name>)")
    ed.set_defaults(func=evaluate)

    pl = sub.add_parser("plot", help="learning-curve PNG from a run's progress.csv")
    pl.add_argument("run_dir", help="a run folder of hoi train")
    pl.add_argument("--out", default=None, help="PNG path (default <run_dir>/curves.png)")
    pl.set_defaults(func=plot)
    return p


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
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
