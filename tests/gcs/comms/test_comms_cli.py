"""``gcs upload`` / ``gcs monitor`` end to end against the emulator (sim-vehicle, a separate
process sending to our udpin port), both personas."""

from __future__ import annotations

import json

import pytest

from gcs.cli import main
from tests.gcs.helpers import free_udp_port

PLAN = {
    "uavs": [
        {"id": "uav1", "waypoints": [[0, 0], [30, 0], [30, 20]]},
        {"id": "uav2", "waypoints": [[5, 5], [5, 40]]},
    ],
    "origin": {"lat": 40.4168, "lon": -3.7038, "alt": 650.0},
}


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_gcs_upload_verify_against_emulated_fleet(tmp_path, capsys, emulator, autopilot):
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(PLAN))
    port = free_udp_port()
    emulator(port, 2, autopilot, sysid_start=7)
    code = main(["upload", str(plan), "--link", f"udpin:127.0.0.1:{port}", "--verify",
                 "--map", "uav1=8", "--timeout", "20"])  # fmt: skip
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert code == 0, rows
    assert [(r["uav"], r["system"]) for r in rows] == [("uav1", 8), ("uav2", 7)]
    for r in rows:
        assert r["verified"] is True and r["error"] is None and r["flavour"] == autopilot
    # ArduPilot missions carry a home item; PX4 ones do not
    extra = 1 if autopilot == "ardupilot" else 0
    assert [r["items"] for r in rows] == [6 + extra, 5 + extra]


def test_gcs_upload_unknown_sysid_is_a_clear_error(tmp_path, capsys, emulator):
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(PLAN))
    port = free_udp_port()
    emulator(port, 1, "ardupilot")
    code = main(["upload", str(plan), "--link", f"udpin:127.0.0.1:{port}", "--map", "uav1=99"])
    err = capsys.readouterr().err
    assert code == 1 and "--map uav1=99: no such system id" in err


def test_gcs_upload_no_vehicle_and_bad_plan(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(PLAN))
    port = free_udp_port()
    code = main(["upload", str(plan), "--link", f"udpin:127.0.0.1:{port}", "--timeout", "0.5"])
    assert code == 1 and "found 0 of 1 vehicle" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["upload", str(bad), "--link", f"udpin:127.0.0.1:{port}"]) == 2
    assert "not valid JSON" in capsys.readouterr().err


def test_gcs_monitor_json_rows(capsys, emulator):
    port = free_udp_port()
    emulator(port, 2, "px4")
    code = main(["monitor", "--link", f"udpin:127.0.0.1:{port}", "--json", "--interval", "1.5",
                 "--duration", "3.2", "--timeout", "20"])  # fmt: skip
    assert code == 0
    rows = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert {r["system"] for r in rows} <= {1, 2} and rows
    row = rows[0]
    assert row["flavour"] == "px4" and row["heartbeat_age_s"] is not None
    assert row["lat"] == pytest.approx(40.4168, abs=1e-3)
