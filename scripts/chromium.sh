#!/usr/bin/env bash
# The dashboard tests drive Debian's chromium through Playwright (Playwright's own browser
# download does not work on these machines). Installs it when it is missing.
set -euo pipefail
browser="${GCS_CHROMIUM:-/usr/bin/chromium}"
if [ -x "$browser" ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "chromium: $browser not found and no apt-get here; install Chromium and set GCS_CHROMIUM" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" != 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "chromium: $browser not found; run 'apt-get install chromium' as root" >&2
    exit 1
  fi
  sudo="sudo"
fi
echo "chromium: installing Debian's chromium for the dashboard tests" >&2
$sudo apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium >/dev/null
