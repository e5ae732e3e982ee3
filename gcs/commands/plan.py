"""``gcs plan`` (scenario -> plan in JSON, GeoJSON, QGC .plan or WPL) and ``gcs demo``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gcs.commands.options import overlap_help
from gcs.errors import PlanningError
from gcs.planning.camera import PRESETS
from gcs.planning.settings import DEFAULTS
from gcs.planning.types import ASSIGNERS, ORDERS, PATTERNS, SPIRAL_FINISHES

OUTPUT_FORMATS = ("json", "geojson", "plan", "waypoints", "kml")


def add_plan_options(p: argparse.ArgumentParser) -> None:
    """The planning options shared by every command that plans."""
    p.add_argument("--pattern", choices=PATTERNS, help="coverage pattern (default: spiral)")
    p.add_argument("--assigner", choices=ASSIGNERS, help="route split (default: binpat)")
    p.add_argument(
        "--spiral-finish",
        choices=SPIRAL_FINISHES,
        help="centre of the spiral: none (paper), close, core (default)",
    )
    p.add_argument("--order", choices=ORDERS, help="visit order (default: christofides)")
    p.add_argument("--lane-width", type=float, help="lane width in metres (overrides the file)")
    p.add_argument("--wp-spacing", type=float, help="route densification in metres")
    p.add_argument(
        "--camera",
        metavar="PRESET",
        help="plan from a camera instead of a lane width: lanes from its footprint at the "
        f"altitude with the overlap (presets: {', '.join(PRESETS)})",
    )
    p.add_argument(
        "--overlap",
        metavar="SIDE,FRONT",
        help=overlap_help(),
    )


VEHICLE_FLAGS = ("speed", "endurance_min", "reserve", "max_items", "swap_min", "accel")


def add_vehicle_options(p: argparse.ArgumentParser) -> None:
    """The vehicle profile's flags (one battery, the autopilot's memory): with any of them the
    plan is cut into sorties within the limits (defaults: gcs.planning.vehicle)."""
    p.add_argument(
        "--endurance-min", type=float, metavar="M", help="usable flight minutes at cruise"
    )
    p.add_argument(
        "--reserve", type=float, metavar="R", help="fraction kept at landing (default 0.2)"
    )
    p.add_argument(
        "--max-items", type=int, metavar="N", help="mission items the autopilot holds (700)"
    )
    p.add_argument(
        "--swap-min", type=float, metavar="M", help="battery swap at the launch point (3 min)"
    )
    p.add_argument(
        "--accel",
        type=float,
        metavar="A",
        help="horizontal acceleration at turns, m/s² (2.5, ArduPilot's WPNAV_ACCEL): the "
        "time lost at each turn counts in the sorties' durations",
    )


def plan_overrides(args: argparse.Namespace) -> dict:
    """The scenario overrides of the planning flags given (None: not given, the file's or the
    default applies)."""
    keys = ("pattern", "assigner", "spiral_finish", "order", "lane_width", "wp_spacing")
    keys += ("camera", "overlap", "altitude")
    out = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    vehicle = {
        k: getattr(args, k)
        for k in VEHICLE_FLAGS
        if k != "speed" and getattr(args, k, None) is not None
    }
    if vehicle:
        out["vehicle"] = vehicle
    return out


def register(sub) -> None:
    """Add ``gcs plan`` and ``gcs demo`` to the CLI."""
    p = sub.add_parser(
        "plan",
        help="plan a coverage mission for a scenario",
        description="Plan a multi-UAV coverage mission. SCENARIO is a scenario "
        "JSON (local metres), a GeoJSON FeatureCollection or a KML file.",
    )
    p.add_argument("scenario", help="scenario file (.json, .geojson, .kml, .kmz) or - for stdin")
    add_plan_options(p)
    add_vehicle_options(p)
    p.add_argument(
        "--format",
        choices=OUTPUT_FORMATS,
        default="json",
        help="json: the plan; geojson: paths in WGS84; plan: QGroundControl .plan "
        "per UAV; waypoints: QGC WPL 110 per UAV; kml: paths and regions",
    )
    p.add_argument(
        "--out",
        help="output file (json, geojson) or file prefix / directory "
        "(plan, waypoints: one file per UAV); default stdout",
    )
    p.add_argument("--plot", help="also draw the plan to this PNG")
    p.add_argument(
        "--altitude",
        type=float,
        help="flight altitude of the first UAV (m above home; each next "
        f"+{DEFAULTS.layer_step:g} m; default: the scenario's altitude, else "
        f"{DEFAULTS.altitude:g}); with --camera also the footprint's",
    )
    p.set_defaults(func=run_plan)

    d = sub.add_parser(
        "demo",
        help="plan a demo mission over a real PV plant",
        description="Plan a 3-UAV mission over one of the bundled real plants "
        "(OpenStreetMap, ODbL) and write the plan, its plot and exports.",
    )
    d.add_argument("--plant", default="Binsted", help="plant name or 1-based index")
    d.add_argument("--uavs", type=int, default=3)
    d.add_argument("--out", default="demo_out", help="output directory")
    add_plan_options(d)
    d.set_defaults(func=run_demo)


def _load(args):
    from gcs.mission.scenario_io import load_scenario

    overrides = plan_overrides(args)
    if args.scenario == "-":
        return load_scenario(sys.stdin.buffer.read(), overrides=overrides)
    return load_scenario(Path(args.scenario), overrides=overrides)


def _write_outputs(scenario, plan, fmt: str, out: str | None, altitude: float) -> list[Path]:
    from gcs.mission import export

    if fmt == "json":
        return _emit(json.dumps(plan.to_dict(), indent=2), out)
    if fmt != "geojson" and plan.origin is None:
        raise PlanningError(
            f"--format {fmt} needs WGS84 coordinates: give the scenario an origin "
            "{lat, lon} (or use GeoJSON/KML input)",
            field="origin",
        )
    extra = {"altitude": altitude}
    if fmt in export.PER_UAV and plan.camera is not None:  # the triggers the upload carries
        from gcs.payload.triggers import trigger_hook

        extra["camera"] = trigger_hook(plan)
    if out is not None:
        target = Path(out)
        if out.endswith("/"):
            target.mkdir(parents=True, exist_ok=True)
        return export.write_export(plan, fmt, target, scenario, **extra)
    content = export.export(plan, fmt, scenario, **extra)
    if isinstance(content, dict):
        if fmt == "waypoints":
            raise PlanningError("--format waypoints writes one file per UAV: give --out PREFIX")
        content = json.dumps({k: json.loads(v) for k, v in content.items()}, indent=2)
    return _emit(content, None)


def _emit(text: str, out: str | None) -> list[Path]:
    if out is None:
        sys.stdout.write(text + "\n")
        return []
    Path(out).write_text(text + "\n")
    return [Path(out)]


def run_plan(args) -> int:
    """``gcs plan``: load the scenario (flags beat the file), plan, write the format asked for (and
    the plot); exit 0."""
    from gcs.planning.planner import plan as make_plan

    scenario = _load(args)
    plan = make_plan(scenario)
    altitude = args.altitude
    if altitude is None:
        altitude = scenario.camera["altitude"] if scenario.camera else DEFAULTS.altitude
    written = _write_outputs(scenario, plan, args.format, args.out, altitude)
    if args.plot:
        from gcs.plot import plot_plan

        plot_plan(scenario, plan, args.plot)
        written.append(Path(args.plot))
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def run_demo(args) -> int:
    """``gcs demo``: plan a bundled plant and write plan.json, plan.geojson, one QGC .plan per UAV
    and plan.png into ``--out``; print the figures."""
    from gcs.mission.scenario_io import plant_scenario
    from gcs.planning.planner import plan as make_plan
    from gcs.plot import plot_plan

    camera_keys = ("lane_width", "camera", "overlap", "altitude")
    opts = {k: v for k, v in plan_overrides(args).items() if k not in camera_keys}
    scenario = plant_scenario(
        args.plant,
        n_uavs=args.uavs,
        lane_width=args.lane_width,
        options=opts,
        camera=args.camera,
        overlap=args.overlap,
    )
    altitude = scenario.camera["altitude"] if scenario.camera else DEFAULTS.altitude
    plan = make_plan(scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _write_outputs(scenario, plan, "json", str(out / "plan.json"), altitude)
    _write_outputs(scenario, plan, "geojson", str(out / "plan.geojson"), altitude)
    _write_outputs(scenario, plan, "plan", str(out) + "/", altitude)
    plot_plan(scenario, plan, out / "plan.png")
    print(
        f"demo: {len(scenario.regions)} regions, {len(plan.uavs)} UAVs, pattern {plan.pattern}, "
        f"assigner {plan.assigner}"
    )
    if scenario.camera:
        c = scenario.camera
        print(
            f"  camera     {c['name']} at {c['altitude']:g} m: lanes {c['lane_width']:.2f} m, "
            f"trigger every {c['trigger_distance']:.2f} m, GSD {c['gsd_m'] * 100:.2f} cm/px"
        )
    print(f"  order      {' -> '.join(plan.order)}")
    for u in plan.uavs:
        print(f"  {u.id:<8} cost {u.cost:8.1f} m  ({len(u.waypoints)} waypoints)")
    print(
        f"  C = {plan.cost:.1f} m, CV = {plan.cv:.2f} %, lower bound {plan.lower_bound:.1f} m, "
        f"min coverage {min(plan.coverage.values()) * 100:.2f} %, {plan.elapsed_ms:.0f} ms"
    )
    print(f"  wrote {out}/plan.json, plan.geojson, plan.png and one QGC .plan per UAV")
    return 0
