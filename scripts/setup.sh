#!/usr/bin/env bash
# Set up (or update) the project's virtual environment in .venv.
#   scripts/setup.sh serve   what `rownav serve` needs: rownav and its runtime packages (no PyTorch)
#   scripts/setup.sh dev     (default) the tests and training too: CPU PyTorch 2.13.0 first (so
#                            nothing pulls a multi-GB CUDA build), then rownav with its dev extras,
#                            and stock ROS 2 nodes in venvs of their own (scripts/setup_ros.sh)
# A second run with an unchanged pyproject.toml installs nothing (and prints nothing); a dev
# set-up also serves.
set -euo pipefail
cd "$(dirname "$0")/.."
MODE=${1:-dev}
case "$MODE" in serve|dev) ;; *) echo "usage: scripts/setup.sh [serve|dev]" >&2; exit 2 ;; esac
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
. .venv/bin/activate
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
stamped() { [ -f ".venv/.rownav-installed-$1" ] && [ "$(cat ".venv/.rownav-installed-$1")" = "$want" ]; }
if stamped dev && python -c "import navigator, server, torch" 2>/dev/null; then
  bash scripts/setup_ros.sh
  exit 0
fi
if [ "$MODE" = serve ] && stamped serve && python -c "import navigator, server" 2>/dev/null; then
  exit 0
fi
# pip here warns about every missing local index folder, and setuptools about editable
# installs: show pip's messages only when it fails
pip_quiet() {
  local log
  log=$(mktemp)
  if ! python -m pip -q "$@" 2>"$log"; then
    grep -v "WARNING: Location" "$log" >&2
    rm -f "$log"
    return 1
  fi
  rm -f "$log"
}
pip_quiet install --upgrade pip >/dev/null || true
if [ "$MODE" = dev ]; then
  python -c "import torch, sys; sys.exit(0 if torch.__version__.startswith('2.13.0') else 1)" 2>/dev/null \
    || pip_quiet install "torch==2.13.0"
  pip_quiet install -e ".[dev]"
  bash scripts/setup_ros.sh
else
  pip_quiet install -e .
fi
echo "$want" > ".venv/.rownav-installed-$MODE"
