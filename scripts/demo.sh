#!/usr/bin/env bash
# Quick start, command 1: set up, then run the main job on bundled defaults (writes out/).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
MUJOCO_GL=${MUJOCO_GL:-egl} .venv/bin/python -m hoi_gym.demo --out out "$@"
