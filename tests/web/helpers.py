"""Constants the dashboard tests and their fixtures share."""

from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TOKEN = "web-test-token-4f1c"
HOME = (50.83256, -0.60751, 0.0)  # the scenario files' origin; vehicles 5 m apart east
DATA = Path(__file__).parent / "data"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
FLEET = 3
