#!/usr/bin/env bash
# The main job: set up (first run: a .venv with CPU PyTorch and rownav), then the supervisor,
# the dashboard and the simulated robot. Options go to `rownav serve` (see --help).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
exec rownav serve "$@"
