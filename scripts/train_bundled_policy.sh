#!/usr/bin/env bash
# Train (or continue) the bundled right-hand grasping policy and save the run in results/; it is
# exported into the package only on request (EXPORT=1), once it beats Label+PD.
#   [EXPORT=1] bash scripts/train_bundled_policy.sh [ITERATIONS]   # resumes runs/bundled_right if it exists
# The run is checkpointed every 10 iterations in runs/bundled_right (not in git); rerunning continues
# where it stopped. The export step copies its progress.csv and config to results/bundled_policy_run.
set -euo pipefail
cd "$(dirname "$0")/.."
ITERATIONS=${1:-3000}
RUN=runs/bundled_right
# reward scale 0.01: the reference's absolute value clip (0.2) lets a critic starting at 0 move only
# 0.2 per update towards returns of about -250; scaled, it converges in a few iterations
# a fresh run (a resumed one keeps its own config): half the episodes start at the label, and the
# action space is widened to [-20, 20] (residuals up to 2 cm on the wrist, 0.3 rad on a finger)
FLAGS=(--iterations "$ITERATIONS" --envs-per-worker 12 --ppo.reward-scale 0.01 --checkpoint-every 10 --quiet
       --env.label-start-prob 0.5 --env.action-bound 20)
if [ -f "$RUN/checkpoint.pt" ]; then
  .venv/bin/hoi train dgrasp --run-dir "$RUN" --resume "${FLAGS[@]}"
else
  .venv/bin/hoi train dgrasp --run-dir "$RUN" "${FLAGS[@]}"
fi
.venv/bin/python scripts/export_bundled_policy.py "$RUN" $([ "${EXPORT:-0}" = 1 ] || echo --save-run-only)
