#!/usr/bin/env bash
# The main job: set up (first run: a .venv with rownav and what serving needs), then the supervisor,
# the dashboard and the simulated robot. Options go to `rownav serve` (see --help).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh serve
. .venv/bin/activate
exec rownav serve "$@"
