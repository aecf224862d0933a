#!/usr/bin/env bash
# Quick start, command 1: set up (progress shown; about 5 minutes the first time, a second after),
# then the demo on bundled defaults: the bundled policy and Label+PD grasp a YCB proxy test reference
# that a shipped method holds and carry it to a goal (metrics printed, out/demo.gif, out/*.png).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "demo: python -m hoi_agents.demo --out out $*"
MUJOCO_GL=${MUJOCO_GL:-egl} .venv/bin/python -m hoi_agents.demo --out out "$@"
