#!/usr/bin/env bash
# Set up (or update) the project's virtual environment in .venv: CPU PyTorch 2.13.0 first
# (so nothing pulls a multi-GB CUDA build), then rownav with its dev extras.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
. .venv/bin/activate
# pip here warns about every missing local index folder: keep its real errors only
pip_quiet() { python -m pip -q "$@" 2> >(grep -v "WARNING: Location" >&2); }
pip_quiet install --upgrade pip >/dev/null || true
python -c "import torch, sys; sys.exit(0 if torch.__version__.startswith('2.13.0') else 1)" 2>/dev/null \
  || pip_quiet install "torch==2.13.0"
pip_quiet install -e ".[dev]"
