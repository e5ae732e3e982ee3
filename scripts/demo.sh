#!/usr/bin/env bash
# Sets up .venv if needed and runs the demo: a 3-UAV mission over a real PV plant.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
exec .venv/bin/gcs demo "$@"
