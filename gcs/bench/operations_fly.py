"""``gcs bench operations --fly`` (flying part, issue 11): a plant flown end to end in sorties
through ``gcs serve`` and ``sim-vehicle --swap-after``, fault-free and with one fault each.

Per scenario a fresh ``gcs serve`` (its own data dir, loopback ports) and a fleet of emulated
vehicles standing at the plan's starts; the mission is created over HTTP (camera lanes, the
vehicle profile), uploaded, started and followed to its end. Scenarios, on the same plant and
seed: ``fault-free``; ``battery`` (uav1's pack drops to 14 % half-way through its first sortie:
the low-battery failsafe brings it home, the rest is flown after the swap); ``crash`` (vehicle
2 stops its motors at 40 % of its planned work); ``link`` (vehicle 3 falls silent at 40 %:
after the service's grace period its work is re-split to the others).

Figures per scenario: outcome (the mission's end status and error), coverage of every region
by the flown paths (the emulator's true trajectories, ``--log``, while in AUTO at the survey
height, swept by a square of the lane width), makespan (sim seconds from the first arming to
the last disarming), its ratio to the fault-free run's, the re-plan time and makespans before
and after from the ``mission_replanned`` event, sorties flown and the wall time; and the energy
check: flown / planned time of the sorties (where the flights are the planned sorties), the
plan's kinematic / planned time (its legs flown with the emulator's stops at the turns, no
flying needed) and the least charge a vehicle landed with (the log's ``battery``). Printed,
and written to ``out/operations_fly.json``; no asserts.
"""

from __future__ import annotations

import csv
import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

TOKEN = "bench-operations-token-0001"
SCENARIOS = ("fault-free", "battery", "crash", "link")
SWAP_AFTER_S = 10.0  # sim s after landing at home: the emulator's automatic swap
END = ("completed", "failed", "aborted")
FLOWN_TOL_M = 0.05  # m: a flown path's samples closer than this to a straight run are dropped


def _free(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _serve(data: Path, link_port: int, grace_s: float) -> tuple[subprocess.Popen, str]:
    port = _free(socket.SOCK_STREAM)
    env = {k: v for k, v in os.environ.items() if not k.startswith("GCS_")}
    env["GCS_LINK_GRACE_S"], env["GCS_TOKEN"] = str(grace_s), TOKEN
    cmd = [
        sys.executable, "-m", "gcs", "serve", "--host", "127.0.0.1", "--port", str(port),
        "--link", f"udpin:127.0.0.1:{link_port}", "--data-dir", str(data),
    ]  # fmt: skip
    log = (data.parent / "serve.log").open("w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    base = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 60
    while time.monotonic() < end and proc.poll() is None:
        try:
            if httpx.get(base + "/api/health", timeout=2).status_code == 200:
                return proc, base
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    _stop(proc)
    raise RuntimeError(f"gcs serve did not start (see {data.parent / 'serve.log'})")


def _fault_times(plan: dict, swap_s: float) -> dict[str, float]:
    """Sim seconds after first arming: half of uav1's first sortie; 40 % of the planned work
    of uav2 and uav3 (their sorties' durations and the swaps between them)."""
    uavs = {u["id"]: u for u in plan["uavs"]}

    def work(u: dict) -> float:
        d = [s["duration_s"] for s in u.get("sorties") or []]
        return sum(d) + swap_s * max(len(d) - 1, 0)

    first = (uavs["uav1"].get("sorties") or [{}])[0].get("duration_s", 600.0)
    return {"battery": 0.5 * first, "crash": 0.4 * work(uavs["uav2"]),
            "link": 0.4 * work(uavs["uav3"])}  # fmt: skip


def _fault_args(scenario: str, times: dict[str, float]) -> list[str]:
    if scenario == "battery":
        return ["--fault", f"1:battery:14@{times['battery']:.0f}"]
    if scenario == "crash":
        return ["--fault", f"2:crash@{times['crash']:.0f}"]
    if scenario == "link":
        return ["--fault", f"3:link_loss@{times['link']:.0f}"]
    return []


def _trajectories(log_dir: Path, min_z: float) -> tuple[list[Any], float | None]:
    """(flown survey paths in the fleet frame, makespan in sim s) from the emulator's logs."""
    import numpy as np

    paths, armed_t = [], []
    for f in sorted(log_dir.glob("vehicle_*.csv")):
        cur: list[tuple[float, float]] = []
        with f.open() as fh:
            for row in csv.DictReader(fh):
                if row["armed"] == "1":
                    armed_t.append(float(row["t"]))
                if row["armed"] == "1" and row["mode"] == "AUTO" and float(row["z"]) >= min_z:
                    cur.append((float(row["x"]), float(row["y"])))
                elif len(cur) > 1:
                    paths.append(np.array(cur))
                    cur = []
                else:
                    cur = []
        if len(cur) > 1:
            paths.append(np.array(cur))
    makespan = max(armed_t) - min(armed_t) if armed_t else None
    return paths, makespan


def _flights(log_dir: Path) -> dict[int, list[dict[str, float]]]:
    """Per vehicle (system id) its flights in the emulator's logs, arming to disarming: sim
    start, duration (s) and the pack's true charge left at the disarming (0..1, None in logs
    without the ``battery`` column)."""
    out: dict[int, list[dict[str, float]]] = {}
    for f in sorted(log_dir.glob("vehicle_*.csv")):
        sysid = int(f.stem.split("_")[1])
        flights, start, last = [], None, None
        with f.open() as fh:
            for row in csv.DictReader(fh):
                if row["armed"] == "1":
                    start = float(row["t"]) if start is None else start
                    last = row
                elif start is not None and last is not None:
                    left = row.get("battery") or last.get("battery")
                    flights.append({"start_s": start, "s": float(last["t"]) - start,
                                    "left": float(left) if left else None})  # fmt: skip
                    start = None
        out[sysid] = flights
    return out


def _energy_figures(plan: dict, flights: dict[int, list[dict]]) -> dict[str, Any]:
    """Flown against planned: per UAV (uav k flies on system k) the flights' durations over
    their sorties' ``duration_s`` where each sortie was flown in one flight, and the least
    charge any vehicle landed with."""
    ratios, lefts = [], []
    for k, u in enumerate(plan["uavs"], start=1):
        planned = [s["duration_s"] for s in u.get("sorties") or []]
        flown = flights.get(k, [])
        lefts += [f["left"] for f in flown if f["left"] is not None]
        if len(flown) == len(planned):
            ratios += [f["s"] / p for f, p in zip(flown, planned, strict=True) if p > 0]
    return {
        "flown_over_planned_max": round(max(ratios), 3) if ratios else None,
        "flown_over_planned_mean": round(sum(ratios) / len(ratios), 3) if ratios else None,
        "min_left_at_landing": round(min(lefts), 3) if lefts else None,
    }


def kinematic_over_planned(plan: dict, a: float = 2.5) -> float | None:
    """The largest ratio, over the plan's sorties, of the sortie's time with its legs flown as
    the emulator flies them (:func:`sim_vehicle.guidance.route_time`: stops at the turns, at
    WPNAV_ACCEL ``a`` m/s²) to its planned ``duration_s`` (length / speed plus climb and
    landing). Climb and landing are the plan's in both."""
    from sim_vehicle.guidance import route_time

    v = float((plan.get("vehicle") or {}).get("speed") or 5.0)
    out = []
    for u in plan["uavs"]:
        for s in u.get("sorties") or []:
            dist = s["transit_out"] + s["length"] + s["transit_back"]
            if s["duration_s"] <= 0 or not s["waypoints"]:
                continue
            kin = s["duration_s"] - dist / v + route_time([u["start"], *s["waypoints"],
                                                           u["start"]], v, a)  # fmt: skip
            out.append(kin / s["duration_s"])
    return round(max(out), 3) if out else None


def flown_polyline(path: Any, tol: float = FLOWN_TOL_M) -> Any:
    """The flown ``path`` (10 Hz samples, (m, 2)) as the polyline the vehicle flew: samples
    within ``tol`` m of a straight run dropped (Douglas-Peucker). Why: where the vehicle stops
    at a corner and turns, its samples bunch up with centimetre jitter, and the square
    footprint of ``gcs.planning.coverage`` treats that run of tiny turns as a round join: each
    region corner then loses (1 - pi/4) (lane / 2)^2 (7.6 m² at 11.9 m lanes) that the same
    corner flown as one vertex covers. ``tol`` is below the tracking error (~0.1 m), so no
    metre of the real track is straightened away."""
    import numpy as np
    import shapely

    if len(path) < 3:
        return path
    return np.asarray(shapely.simplify(shapely.linestrings(path), tol).coords)


def _coverage(plan: dict, scenario_doc: dict, paths: list[Any]) -> dict[str, float]:
    """Covered fraction of each region by the flown ``paths`` (fleet frame: origin at the
    first vehicle's home, the plan's uav1 start), each read as :func:`flown_polyline`."""
    import numpy as np
    from shapely.geometry import Polygon

    from gcs.planning.coverage import coverage_fractions

    sx, sy = plan["uavs"][0]["start"]
    shifted = [flown_polyline(p) + np.array([float(sx), float(sy)]) for p in paths]
    regions = {str(r["id"]): Polygon(r["polygon"]) for r in scenario_doc["regions"]}
    return coverage_fractions(regions, shifted, float(plan["lane_width"]))


def fly_one(
    scenario: str, plant: str, uavs: int, vehicle: dict, speedup: float, out: Path,
    grace_s: float, timeout_s: float, times: dict | None = None,
) -> dict[str, Any]:  # fmt: skip
    """One scenario end to end; its figures (``times``: the fault times, from the fault-free
    run's plan, so that every scenario has the same)."""
    from gcs.api.schemas import VehicleBody
    from gcs.mission.items import plan_frame
    from gcs.planning.types import Plan

    # only the API's names (VehicleBody): a planner profile field the API does not take would
    # be answered 422 "Extra inputs are not permitted"; such a field keeps its default
    vehicle = {k: v for k, v in vehicle.items() if k in VehicleBody.model_fields}
    d = out / scenario
    (d / "traj").mkdir(parents=True, exist_ok=True)
    link = _free(socket.SOCK_DGRAM)
    serve, base = _serve(d / "data", link, grace_s)
    emu = None
    t0 = time.monotonic()
    try:
        c = httpx.Client(base_url=base, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=120)
        body = {"plant": plant, "uavs": uavs, "options": {
            "camera": "boson640", "altitude": 30, "overlap": {"side": 0.3, "front": 0.6},
            "vehicle": vehicle}}  # fmt: skip
        r = c.post("/api/missions", json=body)
        r.raise_for_status()
        m = r.json()
        mid, plan = m["id"], m["plan"]
        times = times or _fault_times(plan, 60.0 * vehicle.get("swap_min", 3.0))
        frame = plan_frame(Plan.from_dict(plan))
        lon, lat = frame.to_wgs84(*map(float, plan["uavs"][0]["start"]))
        emu_cmd = [
            sys.executable, "-m", "sim_vehicle", "--count", str(uavs), "--spacing", "2",
            "--home", f"{lat:.8f},{lon:.8f},0", "--connect", f"udpout:127.0.0.1:{link}",
            "--speedup", str(speedup), "--swap-after", str(SWAP_AFTER_S),
            "--log", str(d / "traj"), "--param", "FS_GCS_ENABLE=1",  # silent GCS: RTL
            *_fault_args(scenario, times),
        ]  # fmt: skip
        emu = subprocess.Popen(emu_cmd, stdout=(d / "emulator.log").open("w"),
                               stderr=subprocess.STDOUT)  # fmt: skip
        _wait(lambda: len(c.get("/api/vehicles").json()) >= uavs, 60, "the vehicles")
        _wait(lambda: all(v.get("lat") for v in c.get("/api/vehicles").json()), 60, "positions")
        c.post(f"/api/missions/{mid}/upload").raise_for_status()
        _wait(lambda: c.get(f"/api/missions/{mid}").json()["status"] != "uploading", 300, "up")
        st = c.get(f"/api/missions/{mid}").json()
        if st["status"] != "uploaded":
            raise RuntimeError(f"upload: {st['status']}: {st['error']}")
        r = c.post(f"/api/missions/{mid}/start")
        if r.status_code != 202:
            raise RuntimeError(f"start: {r.status_code} {r.text}")
        m = _wait(lambda: (m := c.get(f"/api/missions/{mid}").json())["status"] in END and m,
                  timeout_s, "the end")  # fmt: skip
        wall = time.monotonic() - t0
        events = c.get("/api/events", params={"mission_id": mid, "limit": 5000}).json()
        scenario_doc = c.get(f"/api/missions/{mid}").json()["scenario"]
    finally:
        if emu is not None:
            _stop(emu)
        _stop(serve)
    paths, makespan = _trajectories(d / "traj", min_z=20.0)
    cov = _coverage(plan, scenario_doc, paths)
    energy = _energy_figures(plan, _flights(d / "traj"))
    energy["kinematic_over_planned_max"] = kinematic_over_planned(plan)
    replans = [e["detail"] for e in events if e["kind"] == "mission_replanned"]
    kinds = [e["kind"] for e in events]
    if replans or "uav_returned_early" in kinds:  # the flights are no longer the planned sorties
        energy["flown_over_planned_max"] = energy["flown_over_planned_mean"] = None
    return {
        "scenario": scenario, "status": m["status"], "error": m["error"],
        "coverage_min": min(cov.values()) if cov else 0.0,
        "coverage": {k: round(v, 4) for k, v in cov.items()},
        "planned_coverage_min": min((plan.get("coverage") or {"": math.nan}).values()),
        "makespan_s": makespan, "planned_makespan_s": plan.get("makespan_s"),
        "sorties": {a["uav"]: a["sorties"] for a in m["assignments"]},
        "sorties_flown": kinds.count("uav_sortie_completed"),
        "early_returns": kinds.count("uav_returned_early"),
        "replan": replans[0] if replans else None, "wall_s": round(wall, 1), "times": times,
        **energy,
    }  # fmt: skip


def _wait(probe: Any, timeout: float, what: str) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if got := probe():
            return got
        time.sleep(0.5)
    raise RuntimeError(f"{what}: not within {timeout:g} s")


def _num(v: float | None, fmt: str) -> str:
    return "–" if v is None else format(v, fmt)


def text(rows: list[dict[str, Any]]) -> str:
    """The table: scenario, outcome, coverage, makespan, vs fault-free, re-plan."""
    base = next((r.get("makespan_s") for r in rows if r["scenario"] == "fault-free"), None)
    lines = ["scenario   | outcome   | coverage min % | makespan s | vs fault-free | sorties "
             "flown | early returns | re-plan ms | makespan before -> after s (re-split) | "
             "wall s | flown / planned s (max) | kinematic / planned (max) | "
             "least pack left %"]  # fmt: skip
    for r in rows:
        ms = r.get("makespan_s")
        ratio = f"{ms / base:.3f}" if ms and base else "–"
        rp = r.get("replan") or {}
        split = (f"{rp.get('makespan_before_s', 0):.0f} -> {rp.get('makespan_after_s', 0):.0f}"
                 if rp else "–")  # fmt: skip
        lines.append(
            f"{r['scenario']:<10} | {r.get('status', 'error'):<9} | "
            f"{100 * r.get('coverage_min', 0):14.2f} | {ms or math.nan:10.0f} | {ratio:>13} | "
            f"{r.get('sorties_flown', 0):13d} | {r.get('early_returns', 0):13d} | "
            f"{rp.get('replan_ms', math.nan):10.1f} | "
            f"{split:>37} | {r.get('wall_s', math.nan):6.0f} | "
            f"{_num(r.get('flown_over_planned_max'), '.3f'):>24} | "
            f"{_num(r.get('kinematic_over_planned_max'), '.3f'):>25} | "
            f"{_num(r.get('min_left_at_landing'), '.1%'):>17}"
        )
        if r.get("error"):
            lines.append(f"    {r['scenario']}: {r['error']}")
    return "\n".join(lines)


def run(plant: str, uavs: int, vehicle: dict, speedup: float, out: Path,
        scenarios: tuple[str, ...] = SCENARIOS, grace_s: float = 5.0,
        timeout_s: float = 1800.0) -> dict[str, Any]:  # fmt: skip
    """Every scenario in turn; {"rows", "text"}, written to ``out/operations_fly.json``."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    times = None
    for sc in scenarios:
        try:
            row = fly_one(sc, plant, uavs, vehicle, speedup, out, grace_s, timeout_s, times)
            times = times or row["times"]
        except Exception as exc:  # a scenario that could not run is a row that says why
            row = {"scenario": sc, "status": "error", "error": f"{type(exc).__name__}: {exc}"}
        rows.append(row)
        print(text(rows[-1:]).splitlines()[1], file=sys.stderr, flush=True)
    (out / "operations_fly.json").write_text(json.dumps(rows, indent=1, default=str))
    return {"rows": rows, "text": text(rows)}
