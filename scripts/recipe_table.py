"""The D-Grasp recipe table (issue 13): trained runs side by side on the same references, with the
non-learned baselines, through the evaluation protocol.

    python scripts/recipe_table.py --runs NAME=RUN_DIR [NAME=RUN_DIR ...] [--untrained NAME ...] \
        [--seeds K] --out results/dgrasp_recipes

Each run's checkpoint is evaluated (the policy's mean action, ``hoi_gym.evaluation.evaluate``) on
every train and test reference of its task; Label+PD and the scripted approach+close controller run
once per reference set among the runs (runs on the same side, objects and reference file share
them). Runs on different reference sets make a per-object table (issue 13, item 4), every row named
"<object>: <method>", e.g. ``--runs "SPEC PPO=runs/mustard" "SPEC PPO=runs/wood"`` (a name repeats only
across reference sets).

A RUN_DIR is a training run's folder (its checkpoint.pt) or a run saved by ``policy.save_run`` (its
policy.pt, config.json and progress.csv: what git keeps of a per-object run).

``--keep``: keep the rows of the existing <out>.json on reference sets that none of ``--runs`` is on
(their training costs, sets and commands too), so a table grows over sessions without rerunning
runs whose checkpoints are gone; refused unless <out>.json was made with the same ``--seeds``.

``--untrained NAME``: also the row of that run's policy as initialised (iteration 0, the run's seed:
what the recipe gives before it learns). ``--seeds K``: every reference K times, repeat r of
reference i seeded r · (number of references) + i (``evaluate`` on the list repeated), so the rows
resolve differences K times finer (a grasp's outcome is close to a coin flip over reset noise:
results/NOTES.md). Per row and split: success, SimDist, interpenetration, contact ratio; the runs'
frames and training hours (a warm start's and the collection + update wall-clock of progress.csv,
``run_folder.training_cost``) in the JSON's meta and
the Markdown's footer; the meta's ``runs`` pairs each row with its folder, ``commands`` lists the
commands that made the table (more than one with ``--keep``). Writes <out>.json and <out>.md.
"""

from __future__ import annotations

import argparse
import json
import shlex
import tempfile
import time
from pathlib import Path

from hoi_agents import checkpoint, registry
from hoi_agents.policy import TrainedPolicy
from hoi_agents.run_folder import CHECKPOINT, POLICY, policy_file, training_cost
from hoi_gym.evaluation import (CONTACT_COLUMN, GRASP_COLUMNS, ApproachClosePolicy, evaluate, summarize,
                                write_results, zero_policy)

SPLITS = ("train", "test")


def untrained_policy(state: dict) -> TrainedPolicy:
    """The policy of a run's config at iteration 0 (``state``: its checkpoint or saved policy; the same
    seed, so the run's initial weights), built by the run's own trainer (its algorithm)."""
    trainer_class = registry.ALGORITHMS[state.get("algorithm", "ppo")].trainer_class()
    with tempfile.TemporaryDirectory() as tmp:
        with trainer_class(trainer_class.config_of(state), tmp) as trainer:
            return TrainedPolicy(trainer.state_dict())


def read_table(out: Path, seeds: int) -> dict:
    """``out``.json for ``--keep``: SystemExit if it is missing or unreadable, of the older layout
    (a top-level ``command``, no ``reference_sets``), or made with other ``seeds``."""
    path = out.with_suffix(".json")
    if not path.is_file():
        raise SystemExit(f"error: --keep: no table {path} to keep rows of")
    try:
        table = json.loads(path.read_text())
        meta = table["meta"]
        if not {"reference_sets", "training", "runs", "commands"} <= set(meta) or "results" not in table:
            raise ValueError("not a table of this script's layout (meta: reference_sets, training, runs, commands)")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SystemExit(f"error: --keep: cannot read the table {path}: {exc}") from None
    if meta.get("seeds") != seeds:
        raise SystemExit(f"error: --keep: {path} was made with --seeds {meta.get('seeds')}, not {seeds}: "
                         "its rows would not compare")
    return table


def kept_table(table: dict, labels: set[str]) -> dict:
    """What ``--keep`` keeps of ``table`` (:func:`read_table`): the rows, costs, runs and sets of its
    reference sets not in ``labels`` (each row named "<set>: <method>"), and its commands."""
    meta = table["meta"]
    only = next(iter(meta["reference_sets"])) if len(meta["reference_sets"]) == 1 else None
    sets = {k: v for k, v in meta["reference_sets"].items() if k not in labels}

    def kept(rows: dict) -> dict:
        named = {f"{only}: {r}" if only else r: v for r, v in rows.items()}  # a one-set table's rows: unprefixed
        return {r: v for r, v in named.items() if r.partition(": ")[0] in sets}

    return {"rows": kept(table["results"]), "training": kept(meta["training"]), "sets": sets,
            "runs": [list(pair) for pair in kept(dict(meta["runs"])).items()], "commands": meta["commands"]}


def reference_label(env) -> str:
    """A reference set's name in the table: its objects (without the collection) or its file."""
    if env.reference_file:
        return Path(env.reference_file).stem
    return ", ".join(o.split("/")[-1] for o in env.objects) or f"all {env.collection} objects"


def split_rows(policy, refs: dict, seeds: int, workers: int, name: str, **kwargs) -> dict:
    """``policy``'s summary on every reference of each split, each ``seeds`` times."""
    return {split: summarize(evaluate(policy, refs[split] * seeds, desc=f"{name} {split}", workers=workers, **kwargs))
            for split in SPLITS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="NAME=RUN_DIR: a row name and its run folder")
    parser.add_argument("--untrained", nargs="*", default=[], help="NAMEs of runs to add an untrained row for")
    parser.add_argument("--out", type=Path, default=Path("results/dgrasp_recipes"))
    parser.add_argument("--workers", type=int, default=2, help="processes (the results do not depend on it)")
    parser.add_argument("--seeds", type=int, default=1, help="episodes per reference, each from other reset noise")
    parser.add_argument("--keep", action="store_true", help="keep <out>.json's rows on the other reference sets")
    args = parser.parse_args()
    if args.seeds < 1:
        raise SystemExit(f"error: --seeds must be positive, got {args.seeds}")
    runs = []  # (row name, run folder)
    for spec in args.runs:
        name, sep, folder = spec.partition("=")
        if not sep or policy_file(Path(folder)) is None:
            raise SystemExit(f"error: --runs {spec!r}: expected NAME=RUN_DIR with a {CHECKPOINT} (or a saved run's "
                             f"{POLICY}) in it")
        runs.append((name, Path(folder)))
    unknown = sorted(set(args.untrained) - {name for name, _ in runs})
    if unknown:
        raise SystemExit(f"error: --untrained {unknown}: not among the --runs names {sorted(n for n, _ in runs)}")
    old = read_table(args.out, args.seeds) if args.keep else None  # checked before any work
    start = time.perf_counter()
    groups = {}  # reference set (the qpos bytes of every split) -> its label, references and rows' policies + runs
    for name, folder in runs:
        state = checkpoint.load(policy_file(folder))  # read once: the policy, its cost, its untrained row
        policy = TrainedPolicy(state)
        refs = {split: policy.config.env.references(split) for split in SPLITS}
        key = tuple(tuple(r.qpos.tobytes() for r in refs[split]) for split in SPLITS)
        if key not in groups and reference_label(policy.config.env) in [g[0] for g in groups.values()]:
            raise SystemExit(f"error: --runs {name}={folder}: trained on other references than an earlier run "
                             f"whose references are also named {reference_label(policy.config.env)!r} (side, "
                             "label noise or a file of the same name): make one table per set")
        label, _, members = groups.setdefault(key, (reference_label(policy.config.env), refs, {}))
        if name in members:
            raise SystemExit(f"error: --runs: two runs named {name!r} on the references of {label}")
        members[name] = (policy, folder, state)
        if name in args.untrained:
            members[f"{name}, untrained"] = (untrained_policy(state), None, None)
    kept = kept_table(old, {g[0] for g in groups.values()}) if old else \
        {"rows": {}, "training": {}, "sets": {}, "runs": [], "commands": []}
    multi = len(groups) + len(kept["sets"]) > 1
    prefix = (lambda label, name: f"{label}: {name}") if multi else (lambda label, name: name)
    rows, costs, sets, run_rows = dict(kept["rows"]), dict(kept["training"]), dict(kept["sets"]), list(kept["runs"])
    for label, refs, members in groups.values():
        for name, (policy, folder, state) in members.items():
            row = prefix(label, name)
            rows[row] = split_rows(policy, refs, args.seeds, args.workers, name, **policy.env_kwargs)
            costs[row] = training_cost(folder, state) if folder else \
                {"iterations": 0, "frames": 0, "hours": 0.0}
            if folder:
                run_rows.append([row, str(folder)])
            print(row, costs[row], {s: rows[row][s]["success"] for s in SPLITS})
        rows[prefix(label, "Label+PD")] = split_rows(zero_policy, refs, args.seeds, args.workers, "Label+PD",
                                                     from_label=True)
        rows[prefix(label, "Scripted approach+close")] = split_rows(ApproachClosePolicy(), refs, args.seeds,
                                                                    args.workers, "scripted")
        env = next(iter(members.values()))[0].config.env
        sets[label] = {"side": env.side, "objects": list(env.objects), "reference_file": env.reference_file,
                       "references": {split: len(refs[split]) for split in SPLITS}}
    command = shlex.join(["python", "scripts/recipe_table.py", "--runs", *args.runs,
                          *(["--untrained", *args.untrained] if args.untrained else []),
                          *(["--seeds", str(args.seeds)] if args.seeds > 1 else []), *(["--keep"] if args.keep else []),
                          "--out", str(args.out)])
    meta = {"runs": run_rows, "training": costs, "reference_sets": sets, "seeds": args.seeds,
            "wall_clock_s": round(time.perf_counter() - start, 1), "commands": [*kept["commands"], command]}
    write_results(rows, args.out, meta, columns=GRASP_COLUMNS + (CONTACT_COLUMN,))
    footer = "\n".join(f"- {name}: {c['frames']:,} frames, {c['iterations']} iterations, {c['hours']} h"
                       for name, c in costs.items())
    md = args.out.with_suffix(".md")
    md.write_text(md.read_text().rstrip("\n") + f"\n\nTraining (wall-clock of collection + updates; the workers of each run in its config):\n\n{footer}\n")
    print(md.read_text())


if __name__ == "__main__":
    main()
