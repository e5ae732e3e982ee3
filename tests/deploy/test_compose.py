"""docker-compose.yml and the Dockerfile, checked without a Docker engine: the compose file
parses, every command line parses with our own CLIs' parsers, ports and links line up, and
what the Dockerfile copies exists."""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from gcs.cli import build_parser as gcs_parser
from gcs.comms.urls import parse_link_url
from sim_vehicle.cli import build_parser as sim_parser
from sim_vehicle.transport import parse_url

ROOT = Path(__file__).resolve().parents[2]
_VAR = re.compile(r"\$\{(\w+)(?::?-([^}]*))?\}")


def _expand(text: str, env: dict[str, str]) -> str:
    """Compose's ${VAR:-default} interpolation."""
    return _VAR.sub(lambda m: env.get(m.group(1)) or (m.group(2) or ""), text)


def _compose(env: dict[str, str] | None = None) -> dict:
    text = (ROOT / "docker-compose.yml").read_text()
    return yaml.safe_load(_expand(text, env or {}))


def _option(argv: list[str], name: str) -> str:
    return argv[argv.index(name) + 1]


def test_compose_parses_with_a_service_and_a_fleet_sharing_one_image():
    doc = _compose()
    assert set(doc["services"]) == {"gcs", "fleet"}
    gcs, fleet = doc["services"]["gcs"], doc["services"]["fleet"]
    assert gcs["build"] == "." and fleet["image"] == gcs["image"]
    assert "gcs" in fleet["depends_on"]
    volume = gcs["volumes"][0].split(":")
    assert volume[0] in doc["volumes"]
    assert _option(gcs["command"], "--data-dir") == volume[1]


def test_commands_parse_with_our_own_command_line_parsers():
    doc = _compose()
    gcs_cmd = doc["services"]["gcs"]["command"]
    assert gcs_cmd[0] == "gcs"
    args = gcs_parser().parse_args([str(a) for a in gcs_cmd[1:]])
    assert args.command == "serve"
    fleet_cmd = [str(a) for a in doc["services"]["fleet"]["command"]]
    assert fleet_cmd[0] == "sim-vehicle"
    sim = sim_parser().parse_args(fleet_cmd[1:])
    assert sim.count == 3


def test_fleet_count_and_speedup_are_configurable():
    doc = _compose({"FLEET_COUNT": "7", "FLEET_SPEEDUP": "4"})
    fleet_cmd = [str(a) for a in doc["services"]["fleet"]["command"]]
    sim = sim_parser().parse_args(fleet_cmd[1:])
    assert sim.count == 7 and sim.speedup == 4.0


def test_ports_line_up():
    doc = _compose()
    gcs, fleet = doc["services"]["gcs"], doc["services"]["fleet"]
    cmd = [str(a) for a in gcs["command"]]
    http_port = int(_option(cmd, "--port"))
    host, _published, container = gcs["ports"][0].rsplit(":", 2)
    assert host == "127.0.0.1", "publish on loopback only"
    assert int(container) == http_port
    link = parse_link_url(_option(cmd, "--link"))
    target = parse_url(_option([str(a) for a in fleet["command"]], "--connect"))
    assert target.scheme == "udpout" and target.host == "gcs"
    assert link.port == target.port


def test_dockerfile_copies_what_exists_and_runs_what_compose_runs():
    text = (ROOT / "Dockerfile").read_text()
    for line in text.splitlines():
        if line.startswith("COPY "):
            for src in line.split()[1:-1]:
                assert (ROOT / src).exists(), f"Dockerfile copies missing {src}"
    expose = re.search(r"^EXPOSE (.+)$", text, re.M).group(1).split()
    assert "8000" in expose and "14550/udp" in expose
    env = dict(re.findall(r"(GCS_\w+)=(\S+)", text))
    assert env["GCS_WEB_DIR"] == "/app/web" and env["GCS_DATA_DIR"] == "/data"
    assert (ROOT / "web" / "index.html").exists()


def test_image_default_command_is_the_compose_service_command():
    text = (ROOT / "Dockerfile").read_text()
    cmd = json.loads(re.search(r"^CMD (\[.+\])$", text, re.M).group(1))
    assert cmd == [str(a) for a in _compose()["services"]["gcs"]["command"]]
