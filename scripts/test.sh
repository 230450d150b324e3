#!/usr/bin/env bash
# Set up, lint, and run the whole test suite. pytest's "no tests collected" (exit 5) fails.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh dev || exit 1
. .venv/bin/activate
ruff check navigator server training harness tests scripts || exit 1
python -m pytest -q "$@"
rc=$?
if [ $rc -eq 5 ]; then
  echo "pytest collected no tests: failing" >&2
  exit 1
fi
exit $rc
