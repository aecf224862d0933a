#!/usr/bin/env bash
# Quick start, command 2: set up, then run the test suite on both cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
MUJOCO_GL=${MUJOCO_GL:-egl} .venv/bin/python -m pytest -n 2 "$@"
