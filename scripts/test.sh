#!/usr/bin/env bash
# Sets up .venv if needed (and Debian's chromium for the dashboard tests), then lint, format
# check and the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
bash scripts/chromium.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
# the 30 slowest tests at the end: where the suite's time goes (kept under ~10 min on 2 cores)
exec .venv/bin/python -m pytest --durations=30 "$@"
