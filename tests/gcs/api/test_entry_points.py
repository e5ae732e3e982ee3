"""The same plant planned from any entry point with no options gives the same plan and the
same mission items: the REST API (a real HTTP server), the dashboard's defaults endpoint,
``gcs demo`` (a real subprocess) and the flag defaults of every flying command, against the
library's own load -> plan -> items."""

from __future__ import annotations

import json
import subprocess
import sys

from gcs.cli import build_parser
from gcs.commands.options import flight_settings
from gcs.mission.items import plan_missions
from gcs.mission.request import load_request
from gcs.planning.planner import plan as make_plan
from gcs.planning.settings import DEFAULT_LANE_WIDTH, DEFAULTS, FlightSettings
from gcs.planning.types import Plan

PLANT = "Binsted"


def item_rows(plan: Plan, settings: FlightSettings) -> list[tuple]:
    """Every mission item of every UAV, as comparable tuples."""
    return [
        (m.uav_id, it.command, it.frame, it.param1, it.param2, it.param3, it.x, it.y, it.z)
        for m in plan_missions(plan, "ardupilot", settings)
        for it in m.items
    ]


def routes(plan: Plan) -> dict[str, list[tuple[float, float]]]:
    return {u.id: [tuple(p) for p in u.waypoints] for u in plan.uavs}


def test_every_entry_point_plans_and_flies_a_plant_alike(service, tmp_path):
    sc, settings = load_request(plant=PLANT)
    assert settings == DEFAULTS and sc.lane_width == DEFAULT_LANE_WIDTH
    ref = make_plan(sc)
    ref_items = item_rows(ref, settings)
    assert ref_items  # the plant has something to fly

    svc = service()
    with svc.client() as c:
        r = c.post("/api/missions", json={"plant": PLANT})
        assert r.status_code == 201, r.text
        m = r.json()
        defaults = c.get("/api/defaults").json()
    api_plan, api_settings = Plan.from_dict(m["plan"]), FlightSettings.from_dict(m["options"])
    assert api_settings == DEFAULTS
    assert routes(api_plan) == routes(ref)
    assert item_rows(api_plan, api_settings) == ref_items
    assert m["name"] == "Binsted Farm"  # the plant's name, not "plant Binsted"

    # what the dashboard fills its form with
    assert FlightSettings.from_dict(defaults["flight"]) == DEFAULTS
    assert defaults["lane_width"] == DEFAULT_LANE_WIDTH
    assert defaults["planning"] == sc.options.to_dict()

    out = tmp_path / "demo"
    done = subprocess.run(
        [sys.executable, "-m", "gcs", "demo", "--plant", PLANT, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    demo_plan = Plan.from_dict(json.loads((out / "plan.json").read_text()))
    assert routes(demo_plan) == routes(ref)
    assert item_rows(demo_plan, DEFAULTS) == ref_items


def test_flying_commands_default_to_the_same_flight_settings(tmp_path):
    parser = build_parser()
    plan = str(tmp_path / "p.json")
    for argv in (
        ["upload", plan, "--link", "udpin:127.0.0.1:14550"],
        ["fly", plan, "--link", "udpin:127.0.0.1:14550"],
        ["up"],
        ["bench", "inspection"],
    ):
        args = parser.parse_args(argv)
        assert flight_settings(args) == DEFAULTS, argv
        if getattr(args, "overlap", None) is not None:
            raise AssertionError(f"{argv[0]} has an overlap default of its own")


def test_options_vehicle_gives_sorties_through_http(service):
    svc = service()
    body = {"plant": PLANT, "options": {"vehicle": {"endurance_min": 8, "max_items": 150}}}
    with svc.client() as c:
        r = c.post("/api/missions", json=body)
        assert r.status_code == 201, r.text
        plan = r.json()["plan"]
        bad = c.post("/api/missions", json={"plant": PLANT, "options": {"vehicle": {"x": 1}}})
        neg = {"plant": PLANT, "options": {"vehicle": {"endurance_min": 8, "accel": -1}}}
        bad_accel = c.post("/api/missions", json=neg)
    assert max(len(u["sorties"]) for u in plan["uavs"]) > 1
    assert all(s["items"] <= 150 for u in plan["uavs"] for s in u["sorties"])
    assert plan["makespan_s"] >= plan["makespan_lower_bound_s"] > 0
    assert bad.status_code == 422
    assert bad_accel.status_code == 422 and "accel" in bad_accel.text
