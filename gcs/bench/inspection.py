"""``gcs bench inspection``: a whole thermal inspection of a real plant against the emulator.

The emulator (``python -m sim_vehicle``) flies ``uavs`` vehicles with a camera over the plant
with ``defects`` seeded defects and writes its ground truth. The GCS parts run in this process,
without HTTP: plan with the camera (lane width from its footprint, camera triggers in the
missions), upload, fly and follow (:func:`gcs.flight.follow.fly`), collect every capture
(:class:`gcs.comms.camera.CameraService`, re-requests included), download and process the
images (:class:`~gcs.payload.collector.Collector`, :class:`~gcs.payload.pipeline.Pipeline`)
into a SQLite store, merge the findings and score them against the truth
(:func:`gcs.payload.findings.evaluate`).

Figures (goals in brackets): region coverage by the image footprints (>= 99 %), defect recall
and precision (>= 0.95), median localisation error (<= 0.5 m), images per hectare, processing
time per image (<= 20 ms at 640 x 512) and the mission's wall time. Written to ``out``:
``inspection.json``, ``inspection.csv`` (one row per figure), ``findings.csv``, the truth,
the store and the report.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import json
import math
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from gcs.errors import LinkError, PlanningError
from gcs.planning.settings import DEFAULTS, FlightSettings
from gcs.planning.types import Plan

GOALS = {
    "coverage_pct": (">=", 99.0), "recall": (">=", 0.95), "precision": (">=", 0.95),
    "median_error_m": ("<=", 0.5), "processing_ms_median": ("<=", 20.0),
}  # fmt: skip


@dataclass
class InspectionConfig:
    """One bench run. ``regions``: ids of the plant's regions to fly (None: all)."""

    plant: str = "West Kingsmill"
    uavs: int = 3
    defects: int = 12
    speedup: float = 20.0
    camera: str = "boson640"
    altitude: float = DEFAULTS.altitude  # m above home, the first UAV's layer
    overlap: tuple[float, float] = DEFAULTS.overlap  # side, front
    layer_step: float = DEFAULTS.layer_step  # m between the UAVs' altitude layers
    speed: float = DEFAULTS.speed  # m/s
    seed: int = 1
    regions: list[str] | None = None
    out: Path = Path("bench_out/inspection")
    timeout: float = 1800.0  # s of wall time for the flight
    gps_noise: bool = False
    gps_bias: float | None = None  # --gps-bias M of the emulator (1 sigma, m)
    clutter: bool = False  # --clutter of the emulator
    layout: bool = True  # give the GCS the as-built layout (the truth without its defects)
    progress: bool = True
    extra_emulator_args: list[str] = field(default_factory=list)


def _plant_file(cfg: InspectionConfig, name: str) -> Path:
    """The plant's regions (only ``cfg.regions`` when given) as a GeoJSON file for the
    emulator, from the GCS's bundled plants."""
    from gcs.mission.scenario_io import _plants

    feats = _plants()[name]
    keep = [
        f for f in feats if cfg.regions is None or str(f["properties"]["region"]) in cfg.regions
    ]
    if not keep:
        raise PlanningError(f"plant {name!r} has no region {cfg.regions}", "--regions")
    path = cfg.out / "plant.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": keep}))
    return path


def plan_inspection(cfg: InspectionConfig) -> tuple[Any, Plan, dict[str, Any]]:
    """(scenario, plan, region id -> WGS84 ring) for the configuration."""
    from gcs.mission.scenario_io import plant_scenario
    from gcs.planning.planner import plan as make_plan

    sc = plant_scenario(
        cfg.plant, n_uavs=cfg.uavs, camera=cfg.camera, altitude=cfg.altitude,
        overlap=list(cfg.overlap),
    )  # fmt: skip
    if cfg.regions is not None:
        sc = replace(sc, regions=[r for r in sc.regions if str(r.id) in cfg.regions])
        if not sc.regions:
            raise PlanningError(f"no region {cfg.regions} in the plant", "--regions")
    plan = make_plan(sc)
    from gcs.geo import LocalFrame

    frame = LocalFrame(sc.origin)
    rings = {
        str(r.id): [tuple(map(float, p)) for p in frame.points_to_wgs84(r.polygon)]
        for r in sc.regions
    }
    return sc, plan, rings


def _emulator(cfg: InspectionConfig, port: int, plant: Path, home: tuple[float, float]) -> Any:
    cmd = [
        sys.executable, "-m", "sim_vehicle", "--count", str(cfg.uavs), "--autopilot", "ardupilot",
        "--home", f"{home[0]:.8f},{home[1]:.8f},0", "--spacing", "2",
        "--connect", f"udpout:127.0.0.1:{port}", "--speedup", str(cfg.speedup),
        "--camera", cfg.camera, "--plant", str(plant), "--defects", str(cfg.defects),
        "--seed", str(cfg.seed), "--truth", str(cfg.out / "truth.geojson"),
        *(["--gps-noise"] if cfg.gps_noise else []),
        *(["--gps-bias", str(cfg.gps_bias)] if cfg.gps_bias is not None else []),
        *(["--clutter"] if cfg.clutter else []), *cfg.extra_emulator_args,
    ]  # fmt: skip
    log = (cfg.out / "emulator.log").open("w")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def _stop(proc: Any) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


async def _fly_and_collect(cfg: InspectionConfig, sc: Any, plan: Plan, rings: dict) -> dict:
    from gcs.commands.comms import _find_fleet
    from gcs.comms import Network
    from gcs.comms.camera import CameraService
    from gcs.flight.follow import Flight, fly
    from gcs.mission.items import plan_frame, plan_missions
    from gcs.monitor import Monitor
    from gcs.payload.collector import Collector, ItemTracker, Regions, footprint_centre
    from gcs.payload.pipeline import Pipeline, finish_mission
    from gcs.payload.triggers import trigger_hook
    from gcs.planning.camera import camera_from, camera_from_information
    from gcs.store import Store

    store = Store.open(cfg.out / "data")
    name = f"bench inspection {_plant_name(cfg.plant)}"
    mission = store.create_mission(name, sc.to_dict(), asdict_config(cfg))["id"]
    store.save_plan(mission, plan.to_dict(), None)
    infos: dict[int, Any] = {}
    trackers: dict[int, ItemTracker] = {}
    default_camera = camera_from(cfg.camera)

    def camera_of(system: int) -> Any:
        info = infos.get(system)
        if info is None:
            return default_camera
        return camera_from_information(
            {"resolution_h": info.resolution[0], "resolution_v": info.resolution[1],
             "sensor_size_h": info.sensor_mm[0], "sensor_size_v": info.sensor_mm[1],
             "focal_length": info.focal_mm}, name=info.model or None,
        )  # fmt: skip

    frame = plan_frame(plan)
    pipeline = Pipeline(store, mission, camera_of, frame=frame)
    net = Network()
    link = await net.add_link("udpin:127.0.0.1:0")

    def track(_link: Any, msg: Any) -> None:
        if msg.get_type() in ("GLOBAL_POSITION_INT", "MISSION_CURRENT"):
            trackers.setdefault(msg.get_srcSystem(), ItemTracker()).listen(msg)

    net.message_listeners.append(track)
    collector = Collector(store, mission, cfg.out / "data", trackers=trackers,
                          regions=Regions(rings), centre=footprint_centre(camera_of),
                          on_downloaded=pipeline.process)  # fmt: skip
    cameras = CameraService(
        net, on_capture=collector.add, on_info=lambda i: infos.update({i.system: i})
    )
    monitor = Monitor(net)
    home = _home(plan)
    proc = _emulator(cfg, link.local_address[1], _plant_file(cfg, _plant_name(cfg.plant)), home)
    bars: list[Any] = []
    try:
        uav_ids = [u.id for u in plan.uavs if u.waypoints]
        chosen = await _find_fleet(net, uav_ids, {}, 60.0)
        if cfg.layout:  # the emulator wrote its truth before its vehicles came up
            from gcs.bench.conditions import as_built
            from gcs.payload.layout_store import save_layout

            truth_doc = json.loads((cfg.out / "truth.geojson").read_text())
            await asyncio.to_thread(save_layout, store, mission, as_built(truth_doc))
        collector.uavs.update({v.system: u for u, v in chosen.items()})
        for v in chosen.values():
            with contextlib.suppress(TimeoutError):
                await cameras.wait_info(v.system, timeout=10.0)
        options = FlightSettings(altitude=cfg.altitude, layer_step=cfg.layer_step, speed=cfg.speed)
        flavours = {u: v.flavour for u, v in chosen.items()}
        hook = trigger_hook(plan, flavours=flavours)
        missions = plan_missions(plan, flavours, options, hook)
        flights = [Flight(m.uav_id, chosen[m.uav_id], m) for m in missions]
        show = _progress(cfg, flights, collector, bars)
        t_fly = time.monotonic()
        started = datetime.now(UTC)
        store.update_mission(mission, status="flying", started_at=started)
        complete = await fly(monitor, flights, frame, cfg.timeout, on_progress=show)
        flight_s = time.monotonic() - t_fly
        status = "completed" if complete else "failed"
        store.update_mission(mission, status=status, ended_at=datetime.now(UTC))
        await asyncio.gather(*[_tail(cameras, v.system) for v in chosen.values()])
        await collector.drain()
        result = await finish_mission(store, mission, rings, pipeline)
        clients = {v.system: cameras.client(v.system) for v in chosen.values()}
        return {
            "store": store, "mission": mission, "complete": complete, "flight_s": flight_s,
            "flights": [f.summary() for f in flights], "result": result,
            "recovered": sum(c.recovered for c in clients.values()),
            "lost": sum(len(c.lost) for c in clients.values()),
            "collector_errors": collector.errors[:20], "pipeline_errors": pipeline.errors[:20],
            "downloads": len(collector.download_s), "download_attempts": collector.attempts,
        }  # fmt: skip
    finally:
        for bar in bars:
            bar.close()
        _stop(proc)
        cameras.close()
        await collector.close()
        await monitor.close()
        await net.close()


async def _tail(cameras: Any, system: int) -> None:
    with contextlib.suppress(TimeoutError):
        await cameras.collect_all(system, timeout=30.0)


def _progress(cfg: InspectionConfig, flights: list, collector: Any, bars: list) -> Any:
    if not cfg.progress:
        return None
    from tqdm import tqdm

    for k, f in enumerate(flights):
        desc = f"{f.uav} (sys {f.vehicle.system})"
        fmt = "{desc} {bar} {n:.0f}% {postfix}"
        bars.append(tqdm(total=100, position=k, desc=desc, file=sys.stderr, bar_format=fmt))

    def show(fs: list) -> None:
        for bar, f in zip(bars, fs, strict=False):
            bar.n = round(100 * f.fraction)
            bar.set_postfix_str(f"{f.status}, {len(collector._seen)} images", refresh=False)
            bar.refresh()

    return show


def _plant_name(key: str) -> str:
    from gcs.mission.scenario_io import _plants

    names = list(_plants())
    norm = "".join(c for c in key.lower() if c.isalnum())
    hits = [n for n in names if norm in "".join(c for c in n.lower() if c.isalnum())]
    if key.isdigit() and 1 <= int(key) <= len(names):
        hits = [names[int(key) - 1]]
    if len(hits) != 1:
        raise PlanningError(f"{key!r} names no single plant", "--plant")
    return hits[0]


def _home(plan: Plan) -> tuple[float, float]:
    """(lat, lon) of the first UAV's start: the emulator lines the others up 2 m east."""
    from gcs.mission.items import plan_frame

    start = plan.uavs[0].start
    lon, lat = plan_frame(plan).to_wgs84(float(start[0]), float(start[1]))
    return float(lat), float(lon)


def asdict_config(cfg: InspectionConfig) -> dict[str, Any]:
    d = asdict(cfg)
    d["out"] = str(cfg.out)
    d["overlap"] = list(cfg.overlap)
    return d


def figures(cfg: InspectionConfig, sc: Any, run: dict, truth: dict, wall_s: float) -> dict:
    from gcs.payload.findings import evaluate

    store, mission = run["store"], run["mission"]
    rows = store.list_captures(mission)
    findings = store.list_findings(mission)
    score = evaluate(findings, truth, tolerance_m=1.0)
    from gcs.bench.conditions import module_score

    modules = module_score(findings, truth, tolerance_m=1.0)
    summ = run["result"]["summary"]
    reg = summ.get("registration") or {}
    cov = run["result"]["coverage"]
    quiet = retime(rows)
    area_ha = sum(r.shape.area for r in sc.regions) / 1e4
    proc = run["result"]["summary"]["processing"]
    return {
        "plant": _plant_name(cfg.plant), "regions": len(sc.regions),
        "area_ha": round(area_ha, 3), "uavs": cfg.uavs, "camera": cfg.camera,
        "altitude_m": cfg.altitude, "overlap": list(cfg.overlap), "speedup": cfg.speedup,
        "complete": run["complete"], "images": len(rows),
        "downloaded": sum(r["state"] == "downloaded" for r in rows),
        "analysed": sum(bool(r.get("analysis")) for r in rows),
        "recovered_by_request": run["recovered"], "lost": run["lost"],
        "coverage_pct": round(100 * cov["fraction"], 3),
        "coverage_by_region_pct": {
            k: round(100 * v["fraction"], 2) for k, v in cov["regions"].items()
        },
        "gaps": sum(len(v["gaps"]) for v in cov["regions"].values()),
        "defects": score["truth"], "findings": score["findings"], "matched": score["matched"],
        "recall": round(score["recall"], 4), "precision": round(score["precision"], 4),
        "median_error_m": score["error_m"]["median"], "p95_error_m": score["error_m"]["p95"],
        "kind_accuracy": score["kind_accuracy"], "confusion": score["confusion"],
        "images_per_ha": round(len(rows) / area_ha, 1) if area_ha else None,
        "processing_ms_in_flight": proc["median_ms"], "processing_ms_p95": proc["p95_ms"],
        "processing_steps_ms": {k: v for k, v in proc.items() if k.endswith("_median_ms")},
        "processing_ms_median": quiet["median_ms"], "processing_cpu_ms": quiet["cpu_median_ms"],
        "module_id_correct": modules["correct_share"], "module_checked": modules["checked"],
        "layout": summ.get("layout"), "rejected": summ.get("rejected"),
        "rejected_clutter": (summ.get("rejected") or {}).get("off_module", 0)
        + (summ.get("rejected") or {}).get("inconsistent", 0),
        "registration": reg, "registration_ms": reg.get("cpu_ms_per_image"),
        # the GCS's analysis work per image, CPU time of the analysing thread only (not the
        # emulator, downloads, store or event loop): the image's own analysis (analyse_image:
        # read, footprint, panel mask, detection, georeferencing; median of a sample, run again
        # after the flight) + the mission's analysis after it (registration, merge, screening)
        # per image. Wall times of a loaded host: processing_ms_in_flight, registration
        "time_per_image_ms": None if quiet["cpu_median_ms"] is None else round(
            quiet["cpu_median_ms"] + (reg.get("mission_cpu_ms_per_image")
                                      or reg.get("cpu_ms_per_image") or 0.0), 2),
        "mission_cpu_ms": reg.get("mission_cpu_ms_per_image"),
        "gps_bias_m": cfg.gps_bias, "clutter": cfg.clutter,
        "flight_s": round(run["flight_s"], 1), "wall_s": round(wall_s, 1),
        "flights": run["flights"], "errors": run["collector_errors"] + run["pipeline_errors"],
    }  # fmt: skip


def retime(rows: list[dict], sample: int = 40) -> dict[str, Any]:
    """Per-image processing time measured again after the flight, one image at a time (the
    in-flight figure shares the CPU with the emulator's rendering): median wall and CPU ms."""
    import statistics

    from gcs.payload.pipeline import analyse_image, cameras_of

    done = [r for r in rows if r["state"] == "downloaded" and r.get("analysis")]
    cams = cameras_of(done)
    step = max(1, len(done) // sample)
    times = [analyse_image(r["file_path"], r, cams.get(r["system"]))["analysis"]["timing_ms"]
             for r in done[::step][:sample]]  # fmt: skip
    if not times:
        return {"median_ms": None, "cpu_median_ms": None}
    return {
        "median_ms": round(statistics.median(t["total"] for t in times), 2),
        "cpu_median_ms": round(statistics.median(t["cpu"] for t in times), 2),
    }


def _check(value: Any, goal: tuple[str, float]) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    op, limit = goal
    return "ok" if (value >= limit if op == ">=" else value <= limit) else "MISSED"


def text(fig: dict) -> str:
    lines = [
        f"# Inspection of {fig['plant']} ({fig['regions']} regions, {fig['area_ha']} ha): "
        f"{fig['uavs']} UAVs, {fig['camera']} at {fig['altitude_m']} m, overlap "
        f"{fig['overlap'][0]:g}/{fig['overlap'][1]:g}, speed-up {fig['speedup']:g}",
        "",
        "| figure | value | goal | |",
        "|---|---|---|---|",
    ]
    rows = [
        ("region coverage by footprints, %", "coverage_pct"), ("defect recall", "recall"),
        ("defect precision", "precision"), ("median localisation error, m", "median_error_m"),
        ("processing per image (median, after the flight), ms", "processing_ms_median"),
    ]  # fmt: skip
    for label, key in rows:
        op, limit = GOALS[key]
        v = fig[key]
        shown = f"{v:.3f}" if isinstance(v, float) else str(v)
        lines.append(f"| {label} | {shown} | {op} {limit:g} | {_check(v, GOALS[key])} |")
    lines += [
        f"| processing per image: CPU / in flight (median), ms | {fig['processing_cpu_ms']} / "
        f"{fig['processing_ms_in_flight']} | | |",
        f"| images per hectare | {fig['images_per_ha']} | | |",
        f"| images (downloaded, analysed) | {fig['images']} ({fig['downloaded']}, "
        f"{fig['analysed']}) | | |",
        f"| defects / findings / matched | {fig['defects']} / {fig['findings']} / "
        f"{fig['matched']} | | |",
        f"| flight time / whole run, s (wall) | {fig['flight_s']} / {fig['wall_s']} | | |",
    ]
    if fig["errors"]:
        lines += ["", "Errors (first ones):", *[f"- {e}" for e in fig["errors"][:5]]]
    return "\n".join(lines) + "\n"


def _write(cfg: InspectionConfig, fig: dict, run: dict) -> None:
    (cfg.out / "inspection.json").write_text(json.dumps(fig, indent=1, default=str))
    with (cfg.out / "inspection.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["figure", "value", "goal"])
        for key, value in fig.items():
            if not isinstance(value, dict | list):
                goal = GOALS.get(key)
                w.writerow([key, value, f"{goal[0]} {goal[1]:g}" if goal else ""])
    findings = run["store"].list_findings(run["mission"])
    with (cfg.out / "findings.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "kind", "lat", "lon", "delta_t_k", "area_m2", "region", "captures"])
        for f in findings:
            w.writerow([f["id"], f["kind"], f["lat"], f["lon"], f["delta_t_k"], f["area_m2"],
                        f["region"], len(f["captures"] or [])])  # fmt: skip
    from gcs.payload.pipeline import write_report

    write_report(run["store"], run["mission"], cfg.out / "report")


def run(cfg: InspectionConfig) -> dict[str, Any]:
    """Run the bench; returns the figures (``text`` holds the table)."""
    if cfg.uavs < 1 or cfg.defects < 0 or not cfg.speedup > 0:
        raise PlanningError("need --uavs >= 1, --defects >= 0 and --speedup > 0")
    cfg.out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    sc, plan, rings = plan_inspection(cfg)
    (cfg.out / "plan.json").write_text(json.dumps(plan.to_dict()))
    result = asyncio.run(_fly_and_collect(cfg, sc, plan, rings))
    truth_path = cfg.out / "truth.geojson"
    if not truth_path.is_file():
        raise LinkError(f"the emulator wrote no truth to {truth_path} (see emulator.log)")
    truth = json.loads(truth_path.read_text())
    try:
        fig = figures(cfg, sc, result, truth, time.monotonic() - t0)
        _write(cfg, fig, result)
    finally:
        result["store"].close()
    fig["text"] = text(fig)
    return fig
