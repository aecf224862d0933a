"""The ``hoi`` command line: ``hoi train dgrasp``, ``hoi eval dgrasp``, ``hoi plot``.

    hoi train dgrasp --run-dir runs/dgrasp [--resume] [--iterations 300] [--env.split train]
                     [--env.objects ycb/025_mug ycb/006_mustard_bottle] [--env.contact-reward false]
                     [--env.flat true] [--ppo.lr 3e-4] [--workers 2] ...
    hoi eval dgrasp [--policy runs/dgrasp/checkpoint.pt | bundled] [--splits train test]
                    [--baselines] [--motion --goals 100] [--out results/dgrasp_policy]
    hoi plot runs/dgrasp [--out runs/dgrasp/curves.png]

Every field of ``hoi_agents.config.TrainConfig`` is a flag (nested fields as ``--env.x`` and
``--ppo.x``, underscores written as dashes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
import typing
from pathlib import Path

from hoi_agents.config import EnvConfig, PPOConfig, TrainConfig, to_dict

_NESTED = {"env": EnvConfig, "ppo": PPOConfig}


def _bool(text: str) -> bool:
    value = text.strip().lower()
    if value in ("1", "true", "yes", "on"):
        return True
    if value in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def _add_fields(parser: argparse.ArgumentParser, cls: type, prefix: str = "") -> None:
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in _NESTED and not prefix:
            _add_fields(parser, _NESTED[f.name], f"{f.name}.")
            continue
        hint, flag = hints[f.name], "--" + prefix + f.name.replace("_", "-")
        dest = (prefix + f.name).replace(".", "__")
        if typing.get_origin(hint) is tuple:
            item = typing.get_args(hint)[0]
            parser.add_argument(flag, dest=dest, nargs="*", type=item, default=None, metavar=item.__name__.upper())
        else:
            kind = _bool if hint is bool else hint
            parser.add_argument(flag, dest=dest, type=kind, default=None, metavar=hint.__name__.upper())


def config_from_args(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """``base`` (default TrainConfig()) with every flag that was given applied."""
    cfg = base or TrainConfig()
    values = vars(args)
    for name in list(_NESTED):
        sub = getattr(cfg, name)
        changes = {f.name: values[f"{name}__{f.name}"] for f in dataclasses.fields(sub)
                   if values.get(f"{name}__{f.name}") is not None}
        setattr(cfg, name, dataclasses.replace(sub, **{k: tuple(v) if isinstance(v, list) else v for k, v in changes.items()}))
    top = {f.name: values[f.name] for f in dataclasses.fields(cfg) if f.name not in _NESTED and values.get(f.name) is not None}
    cfg = dataclasses.replace(cfg, **top)
    _validate(cfg)
    return cfg


def _validate(cfg: TrainConfig) -> None:
    checks = [(cfg.env.side in ("right", "left"), f"--env.side must be right or left, got {cfg.env.side!r}"),
              (cfg.env.features in ("dgrasp", "raw"), f"--env.features must be dgrasp or raw, got {cfg.env.features!r}"),
              (cfg.env.split in ("train", "test", "all"), f"--env.split must be train, test or all, got {cfg.env.split!r}"),
              (cfg.iterations > 0, "--iterations must be positive"),
              (cfg.steps_per_env > 0 and cfg.envs_per_worker > 0 and cfg.workers > 0,
               "--steps-per-env, --envs-per-worker and --workers must be positive"),
              (cfg.checkpoint_every > 0, "--checkpoint-every must be positive"),
              (cfg.ppo.minibatches > 0 and cfg.ppo.epochs > 0, "--ppo.epochs and --ppo.minibatches must be positive")]
    for ok, message in checks:
        if not ok:
            raise SystemExit(f"hoi: error: {message}")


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
    from hoi_agents.ppo import CHECKPOINT, PPOTrainer

    run_dir = Path(args.run_dir)
    cfg = config_from_args(args)
    trainer = PPOTrainer(cfg, run_dir, resume=args.resume)  # refuses a missing or an existing run
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps(to_dict(trainer.cfg), indent=2))
    start = time.perf_counter()
    try:
        trainer.train(progress=not args.quiet)
    except BaseException as exc:  # Ctrl-C: the checkpoint holds the last finished interval
        if not _is_interrupt(exc):
            raise
        saved = ("no checkpoint yet" if trainer.saved_iteration is None else
                 f"{run_dir / CHECKPOINT} holds iteration {trainer.saved_iteration}; continue with --resume")
        print(f"hoi: interrupted during iteration {trainer.iteration + 1}; {saved}", file=sys.stderr)
        raise SystemExit(130) from None
    finally:
        trainer.close()
    print(f"trained to iteration {trainer.iteration} ({trainer.frames} frames) in {time.perf_counter() - start:.0f} s; "
          f"checkpoint {run_dir / CHECKPOINT}")


def evaluate(args: argparse.Namespace) -> None:
    from hoi_agents.evaluate import evaluate_dgrasp

    out = evaluate_dgrasp(args.policy, splits=args.splits, baselines=args.baselines, motion=args.motion,
                          goals=args.goals, limit=args.limit, out=Path(args.out), seed=args.seed,
                          compare=args.compare)
    print(out.with_suffix(".md").read_text())
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")


def plot(args: argparse.Namespace) -> None:
    from hoi_agents.plot import plot_progress

    out = plot_progress(Path(args.run_dir), Path(args.out) if args.out else None)
    print(f"wrote {out}")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hoi", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train a policy").add_subparsers(dest="task", required=True)
    td = t.add_parser("dgrasp", help="PPO on HOI/DGrasp-v0 (or the Flat-RL motion env)")
    td.add_argument("--run-dir", required=True, help="output folder: checkpoint.pt, progress.csv, tb/, config.json")
    td.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    td.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_fields(td, TrainConfig)
    td.set_defaults(func=train)

    e = sub.add_parser("eval", help="evaluate a policy").add_subparsers(dest="task", required=True)
    ed = e.add_parser("dgrasp", help="the D-Grasp evaluation table (success, SimDist, interpenetration; MPE, geodesic)")
    ed.add_argument("--policy", default="bundled", help="checkpoint or policy file, or 'bundled'")
    ed.add_argument("--splits", nargs="+", default=["train", "test"], choices=["train", "test", "all"])
    ed.add_argument("--baselines", action="store_true", help="add the Label+PD and Label+IK rows")
    ed.add_argument("--compare", default=None, help="add the rows of an earlier results JSON (e.g. results/dgrasp_baselines.json)")
    ed.add_argument("--motion", action="store_true", help="add the motion table over random easy and hard goals")
    ed.add_argument("--goals", type=int, default=100, help="goals per motion set (SPEC: 100)")
    ed.add_argument("--limit", type=int, default=None, help="evaluate only the first N references of each split")
    ed.add_argument("--seed", type=int, default=0)
    ed.add_argument("--out", default="results/dgrasp_policy", help="output stem: <out>.json and <out>.md")
    ed.set_defaults(func=evaluate)

    pl = sub.add_parser("plot", help="learning-curve PNG from a run's progress.csv")
    pl.add_argument("run_dir")
    pl.add_argument("--out", default=None, help="PNG path (default <run_dir>/curves.png)")
    pl.set_defaults(func=plot)
    return p


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    try:
        args.func(args)
    except (FileNotFoundError, FileExistsError, ValueError) as exc:
        raise SystemExit(f"hoi: error: {exc}") from None


if __name__ == "__main__":
    main(sys.argv[1:])
