"""The D-Grasp recipe table (issue 13): trained runs side by side on the same references, with the
non-learned baselines, through the evaluation protocol.

    python scripts/recipe_table.py --runs NAME=RUN_DIR [NAME=RUN_DIR ...] [--untrained NAME ...] \
        [--seeds K] --out results/dgrasp_recipes

Each run's checkpoint is evaluated (the policy's mean action, ``hoi_gym.evaluation.evaluate``) on
every train and test reference of its task; Label+PD and the scripted approach+close controller run
on the references of the first run (all runs must share them: the same side, objects and reference
file). ``--untrained NAME``: also the row of that run's policy as initialised (iteration 0, the
run's seed: what the recipe gives before it learns). ``--seeds K``: every reference K times, repeat r of
reference i seeded r · (number of references) + i (``evaluate`` on the list repeated), so the rows resolve differences K times finer (a grasp's
outcome is close to a coin flip over reset noise: results/NOTES.md). Per row: success, SimDist, interpenetration, contact ratio (``markdown_table``), plus the run's
frames and training hours (collection + update wall-clock from its progress.csv) in the JSON's meta
and the Markdown's footer. Writes <out>.json and <out>.md.
"""

from __future__ import annotations

import argparse
import csv
import shlex
import tempfile
import time
from pathlib import Path

from hoi_agents import checkpoint, registry
from hoi_agents.policy import TrainedPolicy, load_policy
from hoi_agents.run_folder import CHECKPOINT
from hoi_gym.evaluation import ApproachClosePolicy, evaluate, summarize, write_results, zero_policy

SPLITS = ("train", "test")


def training_cost(run_dir: Path) -> dict:
    """Frames and hours of collection + updates (progress.csv) of a run."""
    with (run_dir / "progress.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    hours = sum(float(r["collect_s"]) + float(r["update_s"]) for r in rows) / 3600
    return {"iterations": int(rows[-1]["iteration"]), "frames": int(rows[-1]["frames"]), "hours": round(hours, 2)}


def untrained_policy(run_dir: Path) -> TrainedPolicy:
    """The policy of ``run_dir``'s config at iteration 0 (the same seed, so the run's initial weights),
    built by the run's own trainer (its checkpoint's algorithm)."""
    trainer_class = registry.ALGORITHMS[checkpoint.load(run_dir / CHECKPOINT).get("algorithm", "ppo")].trainer_class()
    with tempfile.TemporaryDirectory() as tmp:
        with trainer_class(trainer_class.saved_config(run_dir), tmp) as trainer:
            return TrainedPolicy(trainer.state_dict())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="NAME=RUN_DIR: a row name and its run folder")
    parser.add_argument("--untrained", nargs="*", default=[], help="NAMEs of runs to add an untrained row for")
    parser.add_argument("--out", type=Path, default=Path("results/dgrasp_recipes"))
    parser.add_argument("--workers", type=int, default=2, help="processes (the results do not depend on it)")
    parser.add_argument("--seeds", type=int, default=1, help="episodes per reference, each from other reset noise")
    args = parser.parse_args()
    if args.seeds < 1:
        raise SystemExit(f"error: --seeds must be positive, got {args.seeds}")
    runs = {}
    for spec in args.runs:
        name, sep, folder = spec.partition("=")
        if not sep or not (Path(folder) / CHECKPOINT).is_file():
            raise SystemExit(f"error: --runs {spec!r}: expected NAME=RUN_DIR with a {CHECKPOINT} in it")
        runs[name] = Path(folder)
    unknown = sorted(set(args.untrained) - set(runs))
    if unknown:
        raise SystemExit(f"error: --untrained {unknown}: not among the --runs names {sorted(runs)}")
    start = time.perf_counter()
    policies = {name: load_policy(folder / CHECKPOINT) for name, folder in runs.items()}
    policies.update({f"{name}, untrained": untrained_policy(runs[name]) for name in args.untrained})
    first = next(iter(policies.values()))
    refs = {split: first.config.env.references(split) for split in SPLITS}
    for name, policy in policies.items():
        theirs = {split: [r.qpos.tobytes() for r in policy.config.env.references(split)] for split in SPLITS}
        if theirs != {split: [r.qpos.tobytes() for r in refs[split]] for split in SPLITS}:
            raise SystemExit(f"error: run {name!r} was trained on other references than {next(iter(runs))!r}")
    rows, costs = {}, {}
    for name, policy in policies.items():
        rows[name] = {split: summarize(evaluate(policy, refs[split] * args.seeds, desc=f"{name} {split}",
                                                      workers=args.workers, **policy.env_kwargs)) for split in SPLITS}
        costs[name] = training_cost(runs[name]) if name in runs else {"iterations": 0, "frames": 0, "hours": 0.0}
        print(name, costs[name], {s: rows[name][s]["success"] for s in SPLITS})
    rows["Label+PD"] = {split: summarize(evaluate(zero_policy, refs[split] * args.seeds, from_label=True,
                                                        desc=f"Label+PD {split}", workers=args.workers))
                        for split in SPLITS}
    rows["Scripted approach+close"] = {split: summarize(evaluate(ApproachClosePolicy(), refs[split] * args.seeds,
                                                                       desc=f"scripted {split}", workers=args.workers))
                                       for split in SPLITS}
    env = first.config.env
    meta = {"runs": {name: str(folder) for name, folder in runs.items()}, "training": costs, "side": env.side,
            "objects": list(env.objects), "reference_file": env.reference_file,
            "references": {split: len(refs[split]) for split in SPLITS}, "seeds": args.seeds,
            "wall_clock_s": round(time.perf_counter() - start, 1),
            "command": shlex.join(["python", "scripts/recipe_table.py", "--runs", *args.runs,
                                   *(["--untrained", *args.untrained] if args.untrained else []),
                                   *(["--seeds", str(args.seeds)] if args.seeds > 1 else []), "--out", str(args.out)])}
    write_results(rows, args.out, meta)
    footer = "\n".join(f"- {name}: {c['frames']:,} frames, {c['iterations']} iterations, {c['hours']} h"
                       for name, c in costs.items())
    md = args.out.with_suffix(".md")
    md.write_text(md.read_text().rstrip("\n") + f"\n\nTraining:\n\n{footer}\n")
    print(md.read_text())


if __name__ == "__main__":
    main()
