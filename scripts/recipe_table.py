"""The D-Grasp recipe table (issue 13): trained runs side by side on the same references, with the
non-learned baselines, through the evaluation protocol.

    python scripts/recipe_table.py --runs NAME=RUN_DIR [NAME=RUN_DIR ...] --out results/dgrasp_recipes

Each run's checkpoint is evaluated (the policy's mean action, ``hoi_gym.evaluation.evaluate``) on
every train and test reference of its task; Label+PD and the scripted approach+close controller run
on the references of the first run (all runs must share them: the same side, objects and reference
file). Per row: success, SimDist, interpenetration, contact ratio (``markdown_table``), plus the run's
frames and training hours (collection + update wall-clock from its progress.csv) in the JSON's meta
and the Markdown's footer. Writes <out>.json and <out>.md.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

from hoi_agents.policy import load_policy
from hoi_agents.run_folder import CHECKPOINT
from hoi_gym.evaluation import ApproachClosePolicy, evaluate, summarize, write_results, zero_policy

SPLITS = ("train", "test")


def training_cost(run_dir: Path) -> dict:
    """Frames and hours of collection + updates (progress.csv) of a run."""
    with (run_dir / "progress.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    hours = sum(float(r["collect_s"]) + float(r["update_s"]) for r in rows) / 3600
    return {"iterations": int(rows[-1]["iteration"]), "frames": int(rows[-1]["frames"]), "hours": round(hours, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="NAME=RUN_DIR: a row name and its run folder")
    parser.add_argument("--out", type=Path, default=Path("results/dgrasp_recipes"))
    parser.add_argument("--workers", type=int, default=2, help="processes (the results do not depend on it)")
    args = parser.parse_args()
    runs = {}
    for spec in args.runs:
        name, sep, folder = spec.partition("=")
        if not sep or not (Path(folder) / CHECKPOINT).is_file():
            raise SystemExit(f"error: --runs {spec!r}: expected NAME=RUN_DIR with a {CHECKPOINT} in it")
        runs[name] = Path(folder)
    start = time.perf_counter()
    policies = {name: load_policy(folder / CHECKPOINT) for name, folder in runs.items()}
    first = next(iter(policies.values()))
    refs = {split: first.config.env.references(split) for split in SPLITS}
    for name, policy in policies.items():
        theirs = {split: [r.qpos.tobytes() for r in policy.config.env.references(split)] for split in SPLITS}
        if theirs != {split: [r.qpos.tobytes() for r in refs[split]] for split in SPLITS}:
            raise SystemExit(f"error: run {name!r} was trained on other references than {next(iter(runs))!r}")
    rows, costs = {}, {}
    for name, policy in policies.items():
        rows[name] = {split: summarize(evaluate(policy, refs[split], desc=f"{name} {split}", workers=args.workers,
                                                **policy.env_kwargs)) for split in SPLITS}
        costs[name] = training_cost(runs[name])
        print(name, costs[name], {s: rows[name][s]["success"] for s in SPLITS})
    rows["Label+PD"] = {split: summarize(evaluate(zero_policy, refs[split], from_label=True, desc=f"Label+PD {split}",
                                                  workers=args.workers)) for split in SPLITS}
    rows["Scripted approach+close"] = {split: summarize(evaluate(ApproachClosePolicy(), refs[split],
                                                                 desc=f"scripted {split}", workers=args.workers))
                                       for split in SPLITS}
    env = first.config.env
    meta = {"runs": {name: str(folder) for name, folder in runs.items()}, "training": costs, "side": env.side,
            "objects": list(env.objects), "reference_file": env.reference_file,
            "references": {split: len(refs[split]) for split in SPLITS},
            "wall_clock_s": round(time.perf_counter() - start, 1),
            "command": "python scripts/recipe_table.py --runs " + " ".join(args.runs)}
    write_results(rows, args.out, meta)
    footer = "\n".join(f"- {name}: {c['frames']:,} frames, {c['iterations']} iterations, {c['hours']} h"
                       for name, c in costs.items())
    md = args.out.with_suffix(".md")
    md.write_text(md.read_text() + f"\nTraining:\n\n{footer}\n")
    print(md.read_text())


if __name__ == "__main__":
    main()
