#!/usr/bin/env bash
# Train (or continue) the bundled right-hand grasping policy and save the run's record in results/; it
# is exported into the package only on request (EXPORT=1).
#   [EXPORT=1] bash scripts/train_bundled_policy.sh [ITERATIONS]   # resumes runs/bundled_right if it exists
# A new run is the warm start of --ppo.demos scripted over every right-hand train reference: the scripted
# approach+close controller's held episodes (4 reset seeds per reference), its mean action fitted to them
# (300 epochs); about 30 min on the 2-core machine (17 of demonstrations, 10 of fitting),
# saved as iteration 0. ITERATIONS (default 0: the warm
# start alone, today's bundled policy) PPO iterations with the decaying BC term train on from it; they
# have not improved on the warm start yet (results/NOTES.md). Checkpoints stay in runs/bundled_right
# (not in git); rerunning continues where it stopped. The export step copies its progress.csv (if any)
# and config to results/bundled_policy_run.
set -euo pipefail
cd "$(dirname "$0")/.."
ITERATIONS=${1:-0}
RUN=runs/bundled_right
FLAGS=(--iterations "$ITERATIONS" --checkpoint-every 10 --quiet)
if [ -f "$RUN/checkpoint.pt" ]; then
  .venv/bin/hoi train dgrasp --run-dir "$RUN" --resume "${FLAGS[@]}"
else
  .venv/bin/hoi train dgrasp --run-dir "$RUN" --ppo.demos scripted --workers 1 --envs-per-worker 24 --eval-every 0 \
    "${FLAGS[@]}"
fi
.venv/bin/python scripts/export_bundled_policy.py "$RUN" $([ "${EXPORT:-0}" = 1 ] || echo --save-run-only)
