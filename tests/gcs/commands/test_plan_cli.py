"""``gcs plan`` / ``gcs demo`` through the real console entry point (subprocess); the cases of
bad input through ``gcs.cli.main`` in this process (what ``python -m gcs`` runs and exits
with), one interpreter start less each."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink import mavwp

from gcs.cli import main
from gcs.mission.scenario_io import load_scenario

SCENARIO = {
    "lane_width": 5.0,
    "uavs": [{"id": "uav1", "start": [0.0, -10.0]}, {"id": "uav2", "start": [1.5, -10.0]}],
    "regions": [
        {"id": "A", "polygon": [[10, 10], [60, 10], [60, 50], [10, 50]]},
        {"id": "B", "polygon": [[80, 10], [130, 10], [120, 50], [90, 45]]},
    ],
    "origin": {"lat": 50.8342, "lon": -0.6052, "alt": 0.0},
}


def gcs(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gcs", *args],
        input=stdin,
        text=True,
        capture_output=True,
        timeout=120,
    )


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(SCENARIO))
    return path


def test_plan_prints_the_plan_json(scenario_file):
    res = gcs("plan", str(scenario_file), "--assigner", "exact", "--pattern", "boustrophedon")
    assert res.returncode == 0, res.stderr
    plan = json.loads(res.stdout)
    assert plan["pattern"] == "boustrophedon" and plan["assigner"] == "exact"
    assert [u["id"] for u in plan["uavs"]] == ["uav1", "uav2"]
    assert plan["cost"] == pytest.approx(max(u["cost"] for u in plan["uavs"]))
    assert min(plan["coverage"].values()) >= 0.995


def test_every_output_format_parses_back(scenario_file, tmp_path):
    geo = tmp_path / "plan.geojson"
    assert gcs("plan", str(scenario_file), "--format", "geojson", "--out", str(geo)).returncode == 0
    back = load_scenario(geo)  # the exported GeoJSON is a scenario again
    assert sorted(r.id for r in back.regions) == ["A", "B"]
    assert len(back.uavs) == 2

    res = gcs("plan", str(scenario_file), "--format", "waypoints", "--out", str(tmp_path / "m"))
    assert res.returncode == 0, res.stderr
    files = sorted(tmp_path.glob("m-*.waypoints"))
    assert [f.name for f in files] == ["m-uav1.waypoints", "m-uav2.waypoints"]
    loader = mavwp.MAVWPLoader()
    loader.load(str(files[0]))  # pymavlink's own WPL parser
    plan = json.loads(gcs("plan", str(scenario_file)).stdout)
    n_wp = len(plan["uavs"][0]["waypoints"])
    assert loader.count() >= n_wp + 1  # home + takeoff + waypoints + RTL

    res = gcs("plan", str(scenario_file), "--format", "plan")
    qgc = json.loads(res.stdout)
    assert set(qgc) == {"uav1.plan", "uav2.plan"}
    assert qgc["uav1.plan"]["fileType"] == "Plan"

    png = tmp_path / "plan.png"
    res = gcs("plan", str(scenario_file), "--plot", str(png), "--out", str(tmp_path / "p.json"))
    assert res.returncode == 0, res.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "p.json").read_text())["order"]


def test_stdin_and_overrides(scenario_file):
    res = gcs("plan", "-", "--lane-width", "10", stdin=scenario_file.read_text())
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["lane_width"] == 10.0


BAD = [
    ({"regions": [{"id": "A", "polygon": [[0, 0], [10, 10], [10, 0], [0, 10]]}]}, "self-inter"),
    ({"regions": [{"id": "A", "polygon": [[0, 0], [1, 1], [2, 2]]}]}, "area"),
    ({"lane_width": -1}, "lane"),
    ({"lane_width": 0.001}, "lane"),
    ({"uavs": []}, "UAV"),
    ({"options": {"pattern": "zigzag"}}, "pattern"),
    (
        {
            "regions": [
                {"id": "A", "polygon": [[0, 0], [10, 0], [10, 10]]},
                {"id": "A", "polygon": [[20, 0], [30, 0], [30, 10]]},
            ]
        },
        "duplicate",
    ),
    (
        {
            "regions": [
                {"id": "A", "polygon": [[0, 0], [10, 0], [10, 10]]},
                {"id": "B", "polygon": [[5, 0], [15, 0], [15, 10]]},
            ]
        },
        "overlap",
    ),
    ({"origin": {"lat": 95.0, "lon": 0.0}}, "lat"),
]


@pytest.mark.parametrize(("patch", "word"), BAD)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, patch, word):
    bad = dict(SCENARIO, **patch)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    assert main(["plan", str(path)]) == 2  # `python -m gcs` exits with main()'s value
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.err and out.out == ""
    assert word.lower() in lines[0].lower()


def test_unreadable_and_unknown_options(tmp_path):
    res = gcs("plan", str(tmp_path / "missing.json"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    (tmp_path / "x.json").write_text("{not json")
    res = gcs("plan", str(tmp_path / "x.json"))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    res = gcs("plan", str(tmp_path / "x.json"), "--pattern", "nope")
    assert res.returncode == 2  # argparse's own usage error


def test_demo_writes_plan_plot_and_missions(tmp_path):
    res = gcs("demo", "--out", str(tmp_path / "demo"))
    assert res.returncode == 0, res.stderr
    out = tmp_path / "demo"
    plan = json.loads((out / "plan.json").read_text())
    assert len(plan["uavs"]) == 3 and min(plan["coverage"].values()) >= 0.995
    assert (out / "plan.png").stat().st_size > 10_000
    assert len(list(out.glob("*.plan"))) == 3
    assert "C = " in res.stdout


def test_plan_with_camera_altitude_overlap(tmp_path):
    d = {k: v for k, v in SCENARIO.items() if k != "lane_width"}
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(d))
    res = gcs(
        "plan", str(path), "--camera", "VuePro640", "--altitude", "40", "--overlap", "0.7,0.8"
    )
    assert res.returncode == 0, res.stderr
    plan = json.loads(res.stdout)
    assert plan["lane_width"] == pytest.approx(40 * 10.88 / 13 * 0.3)  # 10.04 m
    cam = plan["camera"]
    assert cam["altitude"] == 40.0 and cam["trigger_distance"] == pytest.approx(5.3563, abs=1e-4)
    assert cam["gsd_m"] == pytest.approx(0.0523, abs=5e-5)

    res = gcs("plan", str(scenario_file_with_lane(tmp_path)), "--camera", "vuepro640",
              "--altitude", "40")  # fmt: skip
    assert res.returncode == 2 and "disagrees with the camera" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res = gcs("plan", str(path), "--camera", "gopro")
    assert res.returncode == 2 and "unknown camera 'gopro'" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def scenario_file_with_lane(tmp_path: Path) -> Path:
    path = tmp_path / "lane.json"
    path.write_text(json.dumps(SCENARIO))  # lane_width 5 m
    return path


def test_vehicle_flags_cut_sorties_and_accel_times_the_turns(scenario_file):
    """--endurance-min cuts sorties; --accel (m/s²) is the time lost at each turn: a gentler
    vehicle's sorties take longer on the same path; a bad value is one line and exit 2."""
    durations = {}
    for accel in ("1.0", "5.0"):
        res = gcs("plan", str(scenario_file), "--endurance-min", "3", "--accel", accel)
        assert res.returncode == 0, res.stderr
        plan = json.loads(res.stdout)
        sorties = [s for u in plan["uavs"] for s in u["sorties"]]
        assert sorties and all(s["duration_s"] > 0 for s in sorties)
        durations[accel] = sum(s["duration_s"] for s in sorties)
    assert durations["1.0"] > durations["5.0"]
    res = gcs("plan", str(scenario_file), "--accel", "-1")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "accel" in lines[0]
