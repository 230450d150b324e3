#!/usr/bin/env bash
# Every benchmark, JSON results in docs/bench/ (run on an otherwise idle machine; about an hour).
set -euo pipefail
cd "$(dirname "$0")/.."
. .venv/bin/activate
mkdir -p docs/bench
python scripts/bench_perception.py --json docs/bench/perception.json
python scripts/bench_tsm_profiles.py --json docs/bench/tsm_profiles.json --figures docs/img
python scripts/bench_sim.py --json docs/bench/sim.json
python scripts/bench_resolution.py | tee docs/bench/resolution.txt
python scripts/bench_serve.py --json docs/bench/serve.json
python scripts/bench_trial.py --json docs/bench/trial.json --plots docs/img
