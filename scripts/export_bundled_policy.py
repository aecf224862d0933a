"""Export a training run as the bundled policy: hoi_agents/policies/dgrasp_right_ycb.{pt,json} and,
after PPO iterations, dgrasp_right_ycb_curves.png.

    python scripts/export_bundled_policy.py runs/bundled_right [--save-run-only]

The .pt holds the config, normalizer and actor; the .json the training config and figures (frames,
iterations, hours of the warm start and of collection + learning: ``run_folder.training_cost``); the
.png the learning curves (a warm start alone has none). The run's record (progress.csv, config.json)
is copied to results/bundled_policy_run; its checkpoint stays in the run directory, out of git
(``scripts/train_bundled_policy.sh`` continues a run from there). ``--save-run-only`` does only the
copy, leaving the shipped policy as it is.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import torch
import torchrl

from hoi_agents import checkpoint
from hoi_agents.plot import plot_progress, read_progress
from hoi_agents.policy import BUNDLED, export_policy
from hoi_agents.run_folder import CHECKPOINT, PROGRESS, training_cost

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "hoi_agents" / "policies"
SAVED_RUN = ROOT / "results" / "bundled_policy_run"


def save_run(run: Path) -> None:
    """Copy the run's progress.csv and config.json to ``SAVED_RUN`` (checkpoints stay out of git); a warm
    start alone (iteration 0) has no progress.csv, and an older run's is removed there. A run of
    iterations without one is an error (SystemExit), before anything is copied or removed."""
    warm_start_only = checkpoint.load(run / CHECKPOINT)["iteration"] == 0
    for name in (PROGRESS, "config.json"):
        if not (run / name).is_file() and not (name == PROGRESS and warm_start_only):
            raise SystemExit(f"{run / name} is missing: nothing saved")
    SAVED_RUN.mkdir(parents=True, exist_ok=True)
    for name in (PROGRESS, "config.json"):
        if not (run / name).is_file():
            (SAVED_RUN / name).unlink(missing_ok=True)
        elif (run / name).resolve() != (SAVED_RUN / name).resolve():
            shutil.copy2(run / name, SAVED_RUN / name)
    print(f"run saved in {SAVED_RUN}")


def export(run: Path) -> None:
    """Write the package's bundled policy files from the run's checkpoint."""
    state = checkpoint.load(run / CHECKPOINT)
    n, curves = state["iteration"], (POLICIES / BUNDLED).with_name(BUNDLED.replace(".pt", "_curves.png"))
    cost = training_cost(run, state)
    tail = []
    if n > 0:
        cols = read_progress(run / PROGRESS)
        tail = [r for r, i in zip(cols["episode_return"], cols["iteration"]) if n - 20 < i <= n]
    meta = {"iterations": n, "frames": state["frames"], "wall_clock_h": cost["hours"], "warm_start_h": cost["warm_start_h"],
            "final_episode_return_mean20": sum(tail) / len(tail) if tail else None, "torch": str(torch.__version__),
            "torchrl": str(torchrl.__version__), "command": "bash scripts/train_bundled_policy.sh",
            "machine": "2 CPU cores, no GPU"}
    out = export_policy(run / CHECKPOINT, POLICIES / BUNDLED, meta)
    (POLICIES / BUNDLED).with_suffix(".json").write_text(json.dumps({"meta": meta, "config": state["config"]}, indent=2))
    if n > 0:
        plot_progress(run, curves)
    else:  # no PPO iteration, no curves: an older run's would mislead
        curves.unlink(missing_ok=True)
    print(f"exported {out} ({out.stat().st_size / 1024:.0f} kB): {meta}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, nargs="?", default=Path("runs/bundled_right"))
    parser.add_argument("--save-run-only", action="store_true", help="copy the run; leave the shipped policy")
    args = parser.parse_args()
    if not args.save_run_only:
        export(args.run)
    save_run(args.run)
