#!/usr/bin/env bash
# Create .venv (Python 3.11) and install hoi-gym with its agents and test extras, pinned.
# torch==2.13.0 resolves to the CPU build that pip finds on this machine's local index.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e ".[agents,test]"
