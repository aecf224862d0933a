"""Issue 13's per-object runs: train (or continue) a set of D-Grasp runs with the faithful recipe
(``--preset reference``: SPEC PPO, stratified batches of every train label x 2 envs), each to the
same frame budget, then their table beside Label+PD and the scripted controller
(``scripts/recipe_table.py``, 5 reset seeds per reference).

    python scripts/per_object_runs.py objects     # item 4: five YCB proxies -> results/dgrasp_per_object
    python scripts/per_object_runs.py ablations   # item 5: the thesis ablations on one object -> results/dgrasp_ablations
    python scripts/per_object_runs.py objects --frames 4350000 --workers 2 --runs runs/per_object --out OUT

Sets (:data:`SETS`): ``objects``: one run per object; ``ablations``: on ``--object`` (default the wood
block, where the faithful recipe learns within the budget), the recipe and each thesis ablation
(without contact reward, goal space, feature layer, wrist guidance) at the per-object budget (4.35 M
frames: at half of it the recipe itself held 0.01 / 0.00 of the wood block's references, leaving an
ablation nothing to lose). A run folder that holds a checkpoint is continued
(``--resume``, with the run's object and flags, so a folder holding another run is refused), so
rerunning picks up where a stopped one left off. Each trained run is saved (``policy.save_run``: its
policy file, config.json and progress.csv, a few hundred kB) in ``<out>_runs/<folder>``, which git keeps
and the table is made from (every run of the set saved there so far); a run saved there at the
budget is not trained again. ``--park`` stops nothing but copies each unfinished run's checkpoint,
progress.csv and config.json (about 1 MB) into ``<out>_parked/<folder>`` for git, so that a later
session on a fresh machine continues it: of a run folder and its parked copy, the one further along
is continued (and parked), and the parked copy goes once the run is saved at the budget. ``--only FOLDER ...`` trains those runs alone; ``--keep`` keeps the
table's rows on the reference sets that no saved run is on (per set: the objects whose run is gone;
the ablations share one set, so their table is always every saved ablation run's):

    python scripts/per_object_runs.py objects --only 005_tomato_soup_can --workers 2 --keep

At 4.35 M frames an object takes about 1.5 h with ``--workers 2`` on this 2-core machine (the sugar
box: 1.46 h beside an evaluation and a test run), about 4 h of one core. The committed tables' runs
are results/NOTES.md's.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
from pathlib import Path

from hoi_agents.cli import main as hoi
from hoi_agents.config import DGraspTask
from hoi_agents import checkpoint
from hoi_agents.policy import save_run
from hoi_agents.run_folder import CHECKPOINT, CONFIG, POLICY, PROGRESS

STEPS = 195  # the reference's steps per env per iteration
ENVS_PER_LABEL = 2
# Label+PD train / test (results/NOTES.md): two below 0.2 (wood block 0.17 / 0.17, cracker box 0.11 / 0.50), two
# between (mustard 0.42 / 0.50, sugar box 0.39 / 0.60), one easy on train (tomato soup can 0.73 / 0.40; not the
# mug, 0.94 / 1.00, whose test references leave nothing to beat)
OBJECTS = ("ycb/006_mustard_bottle", "ycb/036_wood_block", "ycb/003_cracker_box", "ycb/004_sugar_box",
           "ycb/005_tomato_soup_can")
ABLATIONS = {"SPEC PPO": (), "w/o contact reward": ("--env.contact-reward", "false"),
             "w/o goal space": ("--env.goal-space", "false"), "w/o feature layer": ("--env.features", "raw"),
             "w/o wrist guidance": ("--env.wrist-guidance", "false")}
SETS = {"objects": {"frames": 4_350_000, "out": "results/dgrasp_per_object"},
        "ablations": {"frames": 4_350_000, "out": "results/dgrasp_ablations"}}


def runs_of(which: str, obj: str) -> list[tuple[str, str, tuple[str, ...]]]:
    """(row name, object, extra ``hoi train`` flags) of each run of set ``which``."""
    if which == "objects":
        return [("SPEC PPO", name, ()) for name in OBJECTS]
    return [(name, obj, flags) for name, flags in ABLATIONS.items()]


def folder_name(name: str, obj: str) -> str:
    """A run's folder under ``--runs``: the object, and the row name where it is not the recipe's."""
    tail = obj.split("/")[-1]
    return tail if name == "SPEC PPO" else f"{tail}_{name.replace('w/o ', 'without_').replace(' ', '_')}"


def budget_iterations(frames: int, labels: int) -> int:
    """Iterations of a run on ``labels`` train labels (x 2 envs) that reach ``frames`` frames."""
    return math.ceil(frames / (ENVS_PER_LABEL * labels * STEPS))


def saved_iterations(saved: Path) -> int:
    """The iterations of the run saved in ``saved`` (``policy.save_run``), 0 when there is none."""
    return checkpoint.load(saved / POLICY)["iteration"] if (saved / POLICY).is_file() else 0


def train_argv(run: Path, obj: str, flags: tuple[str, ...], frames: int, workers: int, labels: int) -> list[str]:
    """``hoi`` arguments that train (or, with a checkpoint in ``run``, continue) one run to at least
    ``frames`` frames; ValueError if ``workers`` does not divide its envs (``labels`` x 2)."""
    envs = ENVS_PER_LABEL * labels
    if envs % workers:
        raise ValueError(f"--workers {workers} does not divide {obj}'s {envs} envs ({ENVS_PER_LABEL} per train label)")
    iterations = str(budget_iterations(frames, labels))
    if (run / CHECKPOINT).is_file():  # the object and flags again: hoi train refuses a run made with others
        return ["train", "dgrasp", "--run-dir", str(run), "--resume", "--iterations", iterations, "--env.objects", obj,
                *flags, "--quiet"]
    return ["train", "dgrasp", "--preset", "reference", "--env.objects", obj, *flags, "--workers", str(workers),
            "--envs-per-worker", str(envs // workers), "--iterations", iterations, "--eval-every", "25",
            "--eval-references", "6", "--eval-seeds", "2", "--checkpoint-every", "10", "--run-dir", str(run), "--quiet"]


def copy_run(src: Path, dst: Path) -> list[str]:
    """Make ``dst`` hold the files a run continues from (checkpoint, progress.csv, config.json) as
    ``src`` holds them (one ``src`` lacks is removed from ``dst``); returns the names copied."""
    names = [name for name in (CHECKPOINT, PROGRESS, CONFIG) if (src / name).is_file()]
    dst.mkdir(parents=True, exist_ok=True)
    for name in (CHECKPOINT, PROGRESS, CONFIG):
        if name in names:
            shutil.copy2(src / name, dst / name)
        else:
            (dst / name).unlink(missing_ok=True)
    return names


def iteration_of(folder: Path) -> int:
    """The iteration of the checkpoint in ``folder``, -1 when it holds none."""
    return checkpoint.load(folder / CHECKPOINT)["iteration"] if (folder / CHECKPOINT).is_file() else -1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("set", choices=sorted(SETS))
    parser.add_argument("--object", default="ycb/036_wood_block", help="the ablations' object")
    parser.add_argument("--frames", type=int, default=None, help="frame budget per run (default: the set's)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--runs", type=Path, default=Path("runs/per_object"),
                        help="the run folders go in <RUNS>/<set>/ (default runs/per_object)")
    parser.add_argument("--out", type=Path, default=None, help="the table's stem (default: the set's)")
    parser.add_argument("--only", nargs="+", default=None, metavar="FOLDER",
                        help="train only these runs (their folder names, e.g. 005_tomato_soup_can)")
    parser.add_argument("--keep", action="store_true",
                        help="keep the table's rows on the reference sets no saved run is on (recipe_table.py --keep)")
    parser.add_argument("--park", action="store_true",
                        help="train nothing: copy each unfinished run into <out>_parked/ for git (module docstring)")
    args = parser.parse_args()
    frames = SETS[args.set]["frames"] if args.frames is None else args.frames
    if frames < 1 or args.workers < 1:
        parser.error("--frames and --workers must be positive")
    runs = runs_of(args.set, args.object)
    unknown = sorted(set(args.only or ()) - {folder_name(name, obj) for name, obj, _ in runs})
    if unknown:
        parser.error(f"--only {unknown}: not runs of the set {args.set!r} "
                     f"({', '.join(folder_name(name, obj) for name, obj, _ in runs)})")
    out = args.out or Path(SETS[args.set]["out"])
    saved = Path(f"{out}_runs")  # what git keeps of each run (policy.save_run): the table is made from these
    parked = Path(f"{out}_parked")  # unfinished runs kept for a later session (--park)
    todo = []  # (run folder, its saved copy, arguments) of every run short of the budget, checked first
    for name, obj, flags in runs:
        run, kept = args.runs / args.set / folder_name(name, obj), saved / folder_name(name, obj)
        if args.only is not None and folder_name(name, obj) not in args.only:
            continue
        try:
            labels = len(DGraspTask(objects=(obj,)).references("train"))
            here, there = iteration_of(run), iteration_of(parked / run.name)
            if saved_iterations(kept) >= budget_iterations(frames, labels):
                print(f"{kept} holds the run at the budget: not trained again")
                if (parked / run.name).exists():
                    shutil.rmtree(parked / run.name)
                    print(f"{parked / run.name} removed: the run is saved at the budget")
            elif args.park:
                if here > there:
                    copy_run(run, parked / run.name)
                    print(f"{run} parked in {parked / run.name} at iteration {here}")
                else:
                    print(f"{run}: nothing to park (" + (f"{parked / run.name} is at iteration {there}, the run folder "
                          f"at {here})" if here >= 0 else "no checkpoint)"))
            else:
                if (parked / run.name).is_dir() and there < 0:
                    parser.error(f"{parked / run.name} holds no {CHECKPOINT}: restore it from git or remove the folder")
                if there > here:
                    copy_run(parked / run.name, run)
                    print(f"{run} continues from {parked / run.name} at iteration {there}")
                todo.append((run, kept, train_argv(run, obj, flags, frames, args.workers, labels)))
        except ValueError as exc:  # an unknown object, or workers that do not divide the envs
            parser.error(str(exc))
    if args.park:
        return
    for run, kept, argv in todo:
        hoi(argv)
        save_run(run, kept)
        shutil.rmtree(parked / run.name, ignore_errors=True)  # saved at the budget: the parked copy told of less
    table = [f"{name}={saved / folder_name(name, obj)}" for name, obj, _ in runs
             if (saved / folder_name(name, obj) / POLICY).is_file()]  # the runs saved so far
    subprocess.run([sys.executable, str(Path(__file__).with_name("recipe_table.py")), "--runs", *table, "--seeds", "5",
                    "--workers", "1", *(["--keep"] if args.keep else []), "--out", str(out)], check=True)


if __name__ == "__main__":
    main()
