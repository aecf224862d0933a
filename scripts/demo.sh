#!/usr/bin/env bash
# Quick start, command 1: set up, then run the main job on bundled defaults: the bundled policy
# grasps a YCB proxy and the motion module carries it to a goal (metrics printed, out/demo.gif).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
MUJOCO_GL=${MUJOCO_GL:-egl} .venv/bin/python -m hoi_agents.demo --out out "$@"
