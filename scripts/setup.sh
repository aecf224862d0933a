#!/usr/bin/env bash
# Create .venv (Python 3.11) and install hoi-gym with its agents and test extras, pinned.
# torch==2.13.0 resolves to the CPU build that pip finds on this machine's local index.
#
# Shows a line per step and pip's progress (one live line on a terminal, a line every 10 packages
# in a log); pip's full output goes to .venv/pip-install.log. Idempotent: once .venv holds an
# install of the current pyproject.toml (stamp .venv/.hoi-installed), it returns in about a second.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
STAMP=.venv/.hoi-installed
LOG=.venv/pip-install.log
want=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)

if [ -x .venv/bin/python ] && [ "$(cat "$STAMP" 2>/dev/null)" = "$want" ] \
   && .venv/bin/python -c "import hoi_gym, hoi_agents" 2>/dev/null; then
  echo "setup: .venv is up to date"
  exit 0
fi

if [ -t 1 ]; then TTY=1; else TTY=0; fi

# pip's output -> a few lines: "Collecting X" counts packages, "Progress a of b" (pip's raw
# download progress) shows the current download, "Installing collected packages" and the result.
progress() {
  local n=0 name="" line
  while IFS= read -r line; do
    printf '%s\n' "$line" >>"$LOG"
    case "$line" in
      Collecting\ *|Processing\ *)
        n=$((n + 1))
        name=${line#* }; name=${name%% *}; name=${name##*/}  # a requirement, or a wheel's path
        name=${name%%[=<>!~;\[]*}; case "$name" in *.whl|*.tar.gz) name=${name%%-[0-9]*} ;; esac
        if [ "$TTY" = 1 ]; then printf '\r\033[K  %3d packages resolved: %s' "$n" "$name"
        elif [ $((n % 10)) = 0 ]; then echo "  $n packages resolved ($name)"; fi ;;
      Progress\ *\ of\ *)
        if [ "$TTY" = 1 ]; then
          set -- $line
          if [ "${4:-0}" -gt 0 ] 2>/dev/null; then
            printf '\r\033[K  %3d packages resolved: %s, downloading %d / %d MB' "$n" "$name" \
              $(($2 / 1000000)) $(($4 / 1000000))
          fi
        fi ;;
      Installing\ collected\ packages:*)
        [ "$TTY" = 1 ] && printf '\r\033[K'
        local count
        count=$(printf '%s\n' "${line#*:}" | tr ',' '\n' | grep -c .)
        if [ "$count" -gt 1 ]; then echo "  $n packages resolved; installing $count (torch and ray take a minute or two)"
        else echo "  installing ${line#*: }"; fi ;;
      Successfully\ installed*)
        echo "  done" ;;
      ERROR:*|error:*)
        [ "$TTY" = 1 ] && printf '\r\033[K'
        echo "  $line" ;;
    esac
  done
  [ "$TTY" = 1 ] && printf '\r\033[K' || true
}

pip_install() {  # pip's raw progress needs pip >= 24.1: a new venv's pip is upgraded first without it
  local bar=(--progress-bar raw)
  [ "$1" = "--upgrade" ] && [ "$2" = "pip" ] && bar=()
  if ! .venv/bin/python -m pip install "${bar[@]}" "$@" 2>&1 | progress; then
    echo "setup: pip failed; the end of its output ($LOG):" >&2
    tail -n 30 "$LOG" >&2
    exit 1
  fi
}

if [ ! -x .venv/bin/python ]; then
  echo "setup: [1/3] creating .venv with $("$PYTHON" --version 2>&1)"
  "$PYTHON" -m venv .venv
else
  echo "setup: [1/3] .venv exists"
fi
: >"$LOG"
echo "setup: [2/3] upgrading pip"
pip_install --upgrade pip
echo "setup: [3/3] installing hoi-gym with its pinned dependencies (first run: about 5 minutes)"
pip_install -e ".[agents,test]"
# an upgrade from the single mujoco 3.x wheel leaves mujoco 4's core bindings broken: reinstall them
if ! .venv/bin/python -c "import mujoco" 2>/dev/null; then
  v=$(.venv/bin/python -c "from importlib.metadata import version; print(version('mujoco'))")
  echo "setup: repairing mujoco $v (upgraded over a 3.x install)"
  pip_install --force-reinstall --no-deps "mujoco==$v" "mujoco-core==$v" "mujoco-studio==$v"
fi
echo "$want" >"$STAMP"
echo "setup: .venv ready (pip's log: $LOG)"
