#!/usr/bin/env bash
# Creates .venv (Python >= 3.11) and installs the project with its test extra.
# Re-installs only when pyproject.toml or this script changed since the last install.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
py="${PYTHON:-}"
if [ -z "$py" ]; then
  for cand in python3.11 python3.12 python3.13 python3; do
    if command -v "$cand" >/dev/null 2>&1 &&
       "$cand" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
      py="$cand"; break
    fi
  done
fi
if [ -z "$py" ]; then
  echo "bootstrap: Python >= 3.11 not found (set PYTHON=/path/to/python3.11)" >&2
  exit 1
fi
if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv with $py" >&2
  "$py" -m venv .venv
fi
stamp=.venv/.installed-$(cat pyproject.toml scripts/bootstrap.sh | sha1sum | cut -c1-12)
if [ ! -f "$stamp" ]; then
  echo "bootstrap: installing the project and its test extra (first run takes a minute)" >&2
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q -e ".[test]"
  # MAVProxy is an independent MAVLink peer for the emulator's tests. Its declared
  # dependencies pull in GUI stacks (wxPython, opencv, ~850 MB) that headless use never
  # imports, so it is installed without them (pyserial, the one it needs, is ours too).
  .venv/bin/python -m pip install -q --no-deps "MAVProxy>=1.8.70"
  rm -f .venv/.installed-*
  touch "$stamp"
fi
