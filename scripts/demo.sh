#!/usr/bin/env bash
# Sets up .venv if needed, then runs it all on this machine: the ground-station service, an
# emulated fleet of 3 and a demo mission over a real PV plant (planned, uploaded, started),
# and prints the dashboard URL with its token. Ctrl-C stops everything. Options go to `gcs up`
# (e.g. --exit-when-complete, --plant "Owl's Hatch", --uavs 5, --speedup 50).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
exec .venv/bin/gcs up "$@"
