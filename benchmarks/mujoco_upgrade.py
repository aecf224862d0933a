"""Training frames/s of this tree against an older tree, side by side in one run (issue 13, item 1:
the move from mujoco 3.11 to 4.1 and the physics changes that came with it).

Each round runs ``benchmarks/training_throughput.py`` in the old tree (with its own Python, e.g. a
venv with mujoco 3.11.0) and then in this one, so both see the same machine load; prints each run's
figures and, per worker count, the ratio new / old of the mean over the rounds (``name: value``).

    git worktree add ../hoi-old a418da3            # the last commit on mujoco 3.11
    python -m venv ../hoi-old/.venv && ../hoi-old/.venv/bin/pip install -e '../hoi-old[agents]'
    python benchmarks/mujoco_upgrade.py --old-tree ../hoi-old --old-python ../hoi-old/.venv/bin/python
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
FIGURES = ("workers_1_train_frames_per_s", "workers_1_env_only_frames_per_s",
           "workers_2_train_frames_per_s", "workers_2_env_only_frames_per_s")


def run(tree: Path, python: str, iterations: int, envs: int) -> dict[str, float]:
    """``training_throughput.py``'s figures in ``tree`` with ``python`` (RuntimeError with its stderr on failure)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([python, "benchmarks/training_throughput.py", "--iterations", str(iterations),
                           "--envs", str(envs)], cwd=tree, env=env, capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"{tree}: training_throughput.py failed:\n{done.stderr[-2000:]}")
    return {m[1]: float(m[2]) for m in re.finditer(r"^(\w+): ([-\d.]+)$", done.stdout, re.M)}


def version(tree: Path, python: str) -> str:
    return subprocess.run([python, "-c", "import mujoco; print(mujoco.__version__)"], cwd=tree, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(tree)}).stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old-tree", type=Path, required=True, help="a checkout of the older commit")
    parser.add_argument("--old-python", required=True, help="the Python that runs it (its own venv)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=5, help="timed iterations per worker count")
    parser.add_argument("--envs", type=int, default=8, help="envs per worker")
    args = parser.parse_args()
    old = args.old_tree.resolve()
    if not (old / "benchmarks" / "training_throughput.py").is_file():
        parser.error(f"--old-tree {old}: no benchmarks/training_throughput.py there")
    trees = {"old": (old, args.old_python), "new": (HERE, sys.executable)}
    for name, (tree, python) in trees.items():
        print(f"{name}_tree: {tree} (mujoco {version(tree, python)})")
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    for r in range(args.rounds):
        for name, (tree, python) in trees.items():
            figures = run(tree, python, args.iterations, args.envs)
            runs[name].append(figures)
            for key in FIGURES:
                print(f"round_{r}_{name}_{key}: {figures[key]:.0f}")
    for key in FIGURES:
        mean = {name: sum(f[key] for f in rows) / len(rows) for name, rows in runs.items()}
        print(f"ratio_new_over_old_{key}: {mean['new'] / mean['old']:.2f}")


if __name__ == "__main__":
    main()
