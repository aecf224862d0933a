#!/usr/bin/env bash
# Issue 13, item 4: one D-Grasp policy per YCB proxy with the faithful recipe (--preset reference: SPEC
# PPO, stratified batches of every train label x 2 envs), each to the same frame budget, then their table
# beside Label+PD and the scripted controller (scripts/recipe_table.py, 5 reset seeds per reference).
#   [FRAMES=4350000] [WORKERS=1] [RUNS=runs/per_object] [OBJECTS="..."] [OUT=results/dgrasp_per_object] \
#     bash scripts/train_per_object.sh
# A run that exists is continued (--resume), so rerunning picks up where a stopped one left off; each
# object at 4.35 M frames takes about 4 h of one core here (WORKERS=2: about 2 h, two processes).
# Writes $OUT.{md,json}. The committed table's runs are results/NOTES.md's.
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-4350000}
WORKERS=${WORKERS:-1}
RUNS=${RUNS:-runs/per_object}
OUT=${OUT:-results/dgrasp_per_object}
OBJECTS=${OBJECTS:-"006_mustard_bottle 036_wood_block 003_cracker_box 004_sugar_box 025_mug"}
STEPS=195  # the reference's steps per env per iteration
TABLE=()
for name in $OBJECTS; do
  labels=$(.venv/bin/python -c "from hoi_agents.config import DGraspTask
print(len(DGraspTask(objects=('ycb/$name',)).references('train')))")
  envs=$((2 * labels))
  if [ $((envs % WORKERS)) -ne 0 ]; then
    echo "WORKERS=$WORKERS does not divide ycb/$name's $envs envs (2 per train label)" >&2; exit 2
  fi
  iterations=$(((FRAMES + envs * STEPS - 1) / (envs * STEPS)))
  run="$RUNS/$name"
  if [ -f "$run/checkpoint.pt" ]; then
    .venv/bin/hoi train dgrasp --run-dir "$run" --resume --iterations "$iterations" --quiet
  else
    .venv/bin/hoi train dgrasp --preset reference --env.objects "ycb/$name" --workers "$WORKERS" \
      --envs-per-worker $((envs / WORKERS)) --iterations "$iterations" --eval-every 25 --eval-references 6 \
      --eval-seeds 2 --checkpoint-every 10 --run-dir "$run" --quiet
  fi
  TABLE+=("SPEC PPO=$run")
done
.venv/bin/python scripts/recipe_table.py --runs "${TABLE[@]}" --seeds 5 --workers 1 --out "$OUT"
