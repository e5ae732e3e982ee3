"""``gcs up``: the whole system on one machine, the way an operator would run it.

Starts the service (``gcs serve``), an emulated fleet (``sim-vehicle``) standing at the plant
with thermal cameras over a ground truth with seeded defects, submits an inspection mission over
one of the bundled real plants through the REST API (lane width and triggers from the camera),
uploads and starts it, prints the dashboard URL with its token, follows the mission until it
completes and the images are analysed (k of N, ETA), writes the inspection report to
``DATA_DIR/reports/mission-<id>/`` (JSON, GeoJSON, HTML, the work list) and prints its figures
and path. With ``--exit-when-complete`` it stops everything then (the tests and CI use that);
otherwise it keeps serving until Ctrl-C, so the dashboard (and the report's URL) stays up. The
data dir's disk use is printed at the start and at the end.

Everything goes through the public interfaces: child processes for the service and the fleet,
HTTP for the mission. The children are stopped on every way out.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import httpx

from gcs.commands.options import add_flight_options, overlap_help
from gcs.errors import GCSError, LinkError, PlanningError
from gcs.geo import LocalFrame
from gcs.mission.scenario_io import plant_name, plant_scenario
from gcs.planning.settings import DEFAULT_PLANT_UAVS

READY = "GCS ready:"


def _free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


class _Children:
    """The service and the fleet; stopped (TERM, then KILL) on exit."""

    def __init__(self) -> None:
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, cmd: list[str], **kw: Any) -> subprocess.Popen:
        proc = subprocess.Popen(cmd, **kw)
        self.procs.append((name, proc))
        return proc

    def check(self) -> None:
        for name, proc in self.procs:
            if proc.poll() is not None:
                raise LinkError(f"the {name} stopped (exit code {proc.returncode})")

    def stop(self) -> None:
        for _, proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for _, proc in reversed(self.procs):
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _wait_ready(proc: subprocess.Popen, timeout: float) -> str:
    """The service's ``GCS ready: URL`` line (its other output goes on to our stderr)."""
    found: list[str] = []
    event = threading.Event()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            if READY in line and not found:
                found.append(line.split(READY, 1)[1].strip())
                event.set()
            else:
                sys.stderr.write(line)
        event.set()

    threading.Thread(target=pump, daemon=True).start()
    if not event.wait(timeout) or not found:
        raise LinkError(f"the service did not report ready within {timeout:g} s")
    return found[0]


def _call(client: httpx.Client, method: str, path: str, **kw: Any) -> Any:
    try:
        r = client.request(method, path, **kw)
    except httpx.HTTPError as exc:
        raise LinkError(f"{method} {path}: {exc}") from exc
    if r.status_code >= 400:
        try:
            detail = r.json().get("detail", r.text)
        except ValueError:
            detail = r.text
        raise GCSError(f"{method} {path}: HTTP {r.status_code}: {detail}")
    return r.json() if r.content else None


def _wait(what: str, timeout: float, probe: Any, children: _Children) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        children.check()
        got = probe()
        if got:
            return got
        time.sleep(0.25)
    raise LinkError(f"{what} not within {timeout:g} s")


def _ready(client: httpx.Client, mid: int, children: _Children, timeout: float = 60.0) -> None:
    """Wait for the mission's pre-flight checklist to let it start, as an operator waits for it
    to go green: vehicles that have just booted fail their pre-arm checks for a few seconds
    ("waiting for position estimate"), and an upload can be quicker than that."""
    last: list[list[str]] = [[]]

    def startable() -> bool:
        checklist = _call(client, "GET", f"/api/missions/{mid}/preflight")
        last[0] = checklist.get("failing") or []
        return bool(checklist.get("startable"))

    try:
        _wait("the pre-flight checks", timeout, startable, children)
    except LinkError:
        raise LinkError(
            f"mission {mid}: pre-flight checks still fail after {timeout:g} s: "
            + "; ".join(last[0][:3])
        ) from None


def _overlap(text: str | None) -> dict[str, float] | None:
    """``--overlap SIDE,FRONT`` (or one number for both) as the API's overlap object."""
    if text is None:
        return None
    side, _, front = text.partition(",")
    try:
        return {"side": float(side), "front": float(front or side)}
    except ValueError:
        raise PlanningError(
            f"--overlap {text!r}: expected SIDE,FRONT fractions", "--overlap"
        ) from None


def _fleet_home(plant: str, uavs: int, lane_width: float) -> tuple[float, float]:
    """Where the first UAV stands in the plant's scenario (the fleet lines up east of it)."""
    sc = plant_scenario(plant, n_uavs=uavs, lane_width=lane_width)
    assert sc.origin is not None
    lon, lat = LocalFrame(sc.origin).to_wgs84(*sc.uavs[0].start)
    return float(lat), float(lon)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt  # SIGTERM stops the children too, the way Ctrl-C does


def _up(args: argparse.Namespace) -> int:
    signal.signal(signal.SIGTERM, _interrupt)
    if args.uavs < 1 or args.uavs > 20:
        raise PlanningError("--uavs must be 1..20", "--uavs")
    port = args.port
    if not _port_free(port):
        port = _free_port(socket.SOCK_STREAM)
        print(f"port {args.port} is in use; the service takes {port}", file=sys.stderr)
    mav_port = _free_port(socket.SOCK_DGRAM)
    token = args.token or os.environ.get("GCS_TOKEN") or secrets.token_urlsafe(24)
    lat, lon = _fleet_home(args.plant, args.uavs, args.lane_width)
    data_dir = Path(args.data_dir)
    print(f"gcs up: {_disk(data_dir)}", flush=True)
    camera = None if args.camera.lower() == "none" else args.camera
    fleet_camera: list[str] = []
    options: dict[str, Any] = {
        "pattern": args.pattern, "assigner": "exact", "altitude": args.altitude,
        "layer_step": args.layer_step, "speed": args.speed,
    }  # fmt: skip
    if camera:
        data_dir.mkdir(parents=True, exist_ok=True)
        fleet_camera = [
            "--camera", camera, "--plant", plant_name(args.plant), "--defects", str(args.defects),
            "--truth", str(data_dir / "truth.geojson"),
        ]  # fmt: skip
        options.update(camera=camera, overlap=_overlap(args.overlap))
    else:
        options["lane_width"] = args.lane_width
    options = {k: v for k, v in options.items() if v is not None}  # the rest: the defaults
    children = _Children()
    try:
        serve = children.start(
            "service",
            [sys.executable, "-m", "gcs", "serve", "--host", "127.0.0.1", "--port", str(port),
             "--link", f"udpin:127.0.0.1:{mav_port}", "--data-dir", str(data_dir),
             "--token", token],
            stdout=subprocess.PIPE, text=True, bufsize=1,
        )  # fmt: skip
        url = _wait_ready(serve, 90.0)
        base = f"http://127.0.0.1:{port}"
        children.start(
            "fleet",
            [sys.executable, "-m", "sim_vehicle", "--count", str(args.uavs),
             "--home", f"{lat:.7f},{lon:.7f},0", "--spacing", "2",
             "--connect", f"udpout:127.0.0.1:{mav_port}", "--speedup", f"{args.speedup:g}",
             "--wind", args.wind, "--seed", "1", *fleet_camera],
            stdout=subprocess.DEVNULL,
        )  # fmt: skip
        headers = {"Authorization": f"Bearer {token}"}
        with httpx.Client(base_url=base, headers=headers, timeout=120.0) as client:
            _wait(
                f"{args.uavs} vehicles on the link", 60.0,
                lambda: len(_call(client, "GET", "/api/vehicles")) >= args.uavs, children,
            )  # fmt: skip
            body = {
                "name": f"demo: {args.plant}",
                "plant": args.plant,
                "uavs": args.uavs,
                "options": options,
            }
            mission = _call(client, "POST", "/api/missions", json=body)
            mid = mission["id"]
            plan = mission["plan"]
            print(
                f"mission {mid} planned: {len(plan['order'])} regions, C = {plan['cost']:.0f} m, "
                f"CV = {plan['cv']:.2f} %, lower bound {plan['lower_bound']:.0f} m"
            )
            if plan.get("camera"):
                c = plan["camera"]
                print(
                    f"camera {c['name']} at {c['altitude']:g} m: lanes {c['lane_width']:.1f} m, "
                    f"an image every {c['trigger_distance']:.1f} m, GSD {100 * c['gsd_m']:.1f} cm"
                )
            print(f"flight altitudes above home: {_altitudes(mission)}")
            _call(client, "POST", f"/api/missions/{mid}/upload", json={})

            def uploaded() -> bool:
                status = _call(client, "GET", f"/api/missions/{mid}")["status"]
                if status == "failed":
                    ups = _call(client, "GET", f"/api/missions/{mid}/uploads")
                    raise LinkError(f"upload failed: {ups}")
                return status == "uploaded"

            _wait("the upload", 120.0, uploaded, children)
            print(f"mission {mid} uploaded to {args.uavs} vehicles")
            _ready(client, mid, children)
            _call(client, "POST", f"/api/missions/{mid}/start")
            print(f"mission {mid} started\nDashboard: {url}", flush=True)
            status = _follow(client, mid, args.timeout, children)
            if status != "completed":
                raise LinkError(f"mission {mid} ended {status}")
            print(f"mission {mid} completed", flush=True)
            if camera:
                _inspection(client, mid, data_dir / "truth.geojson", children)
                written = _write_report(client, mid, data_dir / "reports" / f"mission-{mid}")
                print(f"Report written: {written}", flush=True)
                if not args.exit_when_complete:
                    print(f"Report: {base}/api/missions/{mid}/report.html", flush=True)
        if not args.exit_when_complete:
            print(f"Dashboard: {url}  (Ctrl-C to stop)", flush=True)
            while True:
                children.check()
                time.sleep(1.0)
    finally:
        children.stop()
        print(f"gcs up: {_disk(data_dir)}", flush=True)
    return 0


def _altitudes(mission: dict[str, Any]) -> str:
    """Each flying UAV's altitude (the layers: one step higher per UAV), e.g. ``uav1 30 m,
    uav2 35 m, uav3 40 m``."""
    from gcs.planning.settings import FlightSettings

    settings = FlightSettings.from_dict(mission.get("options"))
    uavs = mission["plan"]["uavs"]
    return ", ".join(
        f"{u['id']} {settings.altitude_of(u['id'], k):g} m"
        for k, u in enumerate(uavs)
        if u.get("waypoints")
    )


def _disk(data_dir: Path) -> str:
    from gcs.payload.retention import describe, usage

    try:
        return describe(usage(data_dir))
    except OSError as exc:
        return f"data dir {data_dir}: disk use unknown ({exc.strerror or exc})"


def _write_report(client: httpx.Client, mid: int, out: Path) -> Path:
    """The report's files, as the service serves them, into ``out``; the HTML page's path."""
    out.mkdir(parents=True, exist_ok=True)
    for name in ("report", "report.geojson", "report.html", "worklist.csv"):
        try:
            r = client.get(f"/api/missions/{mid}/{name}")
        except httpx.HTTPError as exc:
            raise LinkError(f"GET {name}: {exc}") from exc
        if r.status_code != 200:
            raise GCSError(f"GET /api/missions/{mid}/{name}: HTTP {r.status_code}: {r.text[:200]}")
        (out / ("report.json" if name == "report" else name)).write_bytes(r.content)
    return (out / "report.html").resolve()


def _inspection(client: httpx.Client, mid: int, truth: Path, children: _Children) -> None:
    """Wait for the images to be analysed, then print the report's figures (and, since the
    emulator wrote its ground truth, how many of the seeded defects were found)."""

    shown = [-1.0, ""]

    def processed() -> str | None:
        p = _call(client, "GET", f"/api/missions/{mid}/payload/progress")
        if p["phase"] == "done":
            return "payload_processed"
        if p["phase"] == "failed":
            return "payload_failed"
        phase = p["phase"] if p["phase"] != "report" else f"report step {p['report']['k']}"
        if p["fraction"] - shown[0] >= 0.1 or phase != shown[1]:
            shown[:] = [p["fraction"], phase]
            eta = f", about {p['eta_s']:.0f} s left" if p.get("eta_s") is not None else ""
            print(f"mission {mid}: {phase}: {p['analysed']} of {p['images']} images "
                  f"analysed{eta}", flush=True)  # fmt: skip
        return None

    if _wait("the image analysis", 600.0, processed, children) == "payload_failed":
        raise GCSError(f"mission {mid}: the image analysis failed (see GET /api/events)")
    report = _call(client, "GET", f"/api/missions/{mid}/report")
    s = report["summary"]
    kinds = ", ".join(f"{n} {k}" for k, n in s["defects_by_kind"].items() if n)
    print(
        f"inspection: {s['images']} images ({s['images_per_ha']:.0f}/ha), "
        f"{100 * s['inspected_fraction']:.2f} % of the panels seen, "
        f"{s['defects']} defects ({kinds or 'none'})"
    )
    if truth.exists():
        from gcs.payload.findings import evaluate

        ev = evaluate(report["findings"], json.loads(truth.read_text()), tolerance_m=1.0)
        err = ev["error_m"]["median"] if ev["error_m"] else None
        print(
            f"against the emulator's truth: {ev['matched']} of {ev['truth']} seeded defects found "
            f"(recall {ev['recall']:.2f}, precision {ev['precision']:.2f}"
            + (f", median error {err:.2f} m)" if err is not None else ")")
        )


def _follow(client: httpx.Client, mid: int, timeout: float, children: _Children) -> str:
    end = time.monotonic() + timeout
    last = -1.0
    while time.monotonic() < end:
        children.check()
        m = _call(client, "GET", f"/api/missions/{mid}")
        if m["status"] not in ("flying", "paused", "uploaded"):
            return str(m["status"])
        progress = float(m.get("progress") or 0.0)
        if progress - last >= 0.1:
            print(f"mission {mid}: {m['status']} {100 * progress:.0f} %", flush=True)
            last = progress
        time.sleep(0.5)
    raise LinkError(f"mission {mid} not complete after {timeout:g} s")


def register(subparsers: Any) -> None:
    """Add ``gcs up`` to the CLI."""
    p = subparsers.add_parser(
        "up",
        help="run it all: service + emulated fleet + a demo mission; prints the dashboard URL",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--plant", default="West Kingsmill", help="bundled plant (name or index)")
    p.add_argument(
        "--uavs",
        type=int,
        default=DEFAULT_PLANT_UAVS,
        help=f"emulated vehicles (default {DEFAULT_PLANT_UAVS})",
    )
    p.add_argument("--pattern", choices=("spiral", "boustrophedon"), default="spiral")
    p.add_argument(
        "--camera", default="boson640", help="thermal camera preset, or none (default boson640)"
    )
    p.add_argument("--overlap", metavar="SIDE,FRONT", help=overlap_help())
    p.add_argument("--defects", type=int, default=8, help="seeded defects (default 8)")
    p.add_argument("--lane-width", type=float, help="m, without a camera (default: the plant's)")
    add_flight_options(p)
    p.add_argument("--speedup", type=float, default=10.0, help="emulator speed-up (default 10)")
    p.add_argument("--wind", default="light", help="emulator wind (default light)")
    p.add_argument("--port", type=int, default=8000, help="HTTP port (a free one if taken)")
    p.add_argument("--data-dir", default="gcs_data", help="the service's data dir")
    p.add_argument("--token", help="API token (default: $GCS_TOKEN or a new one)")
    p.add_argument("--timeout", type=float, default=900.0, help="s for the mission to complete")
    p.add_argument(
        "--exit-when-complete", action="store_true", help="stop everything once it completed"
    )
    p.set_defaults(func=_up)
