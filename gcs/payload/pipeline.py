"""Processing of a mission's images: per image footprint and detections, per mission inspected
fraction, findings and the report.

Per downloaded image (:meth:`Pipeline.process`, the collector's ``on_downloaded``): the image is
read, its ground footprint computed from the capture pose (:func:`gcs.payload.georef.footprint`),
its warm blobs found (:func:`gcs.payload.detect.detect`) and placed on the ground (pixel ->
WGS84); the row gets ``footprint`` (a closed lon/lat ring) and ``analysis`` (``detections``:
:class:`~gcs.payload.detect.Detection` dicts with the ground centroid in ``extra.lat/lon``,
``gsd_m``, ``timing_ms`` of each step, ``camera``: the model's fields). The CPU work runs in a
worker thread (``asyncio.to_thread``) so the event loop keeps serving MAVLink and HTTP.

Per mission (:meth:`Pipeline.finish`): the footprints give the inspected fraction and the gaps
of every region (:mod:`gcs.payload.inspected`), the detections are merged across images into
findings (:mod:`gcs.payload.findings`) stored with ``Store.replace_findings``, and the report
documents are built (:mod:`gcs.payload.report`).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gcs.errors import GCSError, NotFoundError
from gcs.geo import LocalFrame
from gcs.payload.detect import DetectParams, detect, panel_mask
from gcs.payload.fastmedian import median
from gcs.payload.findings import ClassifyParams, build_findings
from gcs.payload.georef import footprint, pixel_to_ground
from gcs.payload.heap import keep_freed_blocks
from gcs.payload.images import load_image
from gcs.payload.inspected import inspected, regions_from_geojson
from gcs.payload.register import save_mask
from gcs.planning.camera import Camera, camera_from
from gcs.planning.types import Scenario

DEFAULT_PARAMS = DetectParams()


def camera_of(row: dict[str, Any], meta: dict[str, Any], default: Camera | None) -> Camera:
    """The camera of an image: ``default`` (CAMERA_INFORMATION or the mission's preset), else
    the PNG's own ``capture.camera`` metadata (resolution, sensor_mm, focal_mm)."""
    if default is not None:
        return default
    cam = meta.get("camera") or {}
    try:
        (w, h), (sw, sh) = cam["resolution"], cam["sensor_mm"]
        return camera_from(
            {"name": "from image", "width_px": w, "height_px": h, "sensor_w_mm": sw,
             "sensor_h_mm": sh, "focal_mm": cam["focal_mm"]}
        )  # fmt: skip
    except (KeyError, TypeError, ValueError) as exc:
        raise GCSError(
            f"capture {row.get('system')}/{row.get('image_index')}: no camera model (no "
            "CAMERA_INFORMATION, no camera option, no camera metadata in the image)"
        ) from exc


def analyse_image(
    path: str | Path,
    row: dict[str, Any],
    camera: Camera | None = None,
    params: DetectParams = DEFAULT_PARAMS,
    frame: LocalFrame | None = None,
) -> dict[str, Any]:
    """Footprint and detections of one image (CPU, blocking). ``row`` is the capture row
    (``lat``, ``lon`` deg, ``relative_alt`` m above home, ``q``). Returns ``{"footprint":
    ring, "analysis": {...}}``; each detection carries its ground ``lat``/``lon``."""
    keep_freed_blocks()  # the next image reuses this one's pages (gcs.payload.heap)
    t0, c0 = time.perf_counter(), time.thread_time()
    image, meta = load_image(path)
    t1 = time.perf_counter()
    cam = camera_of(row, meta, camera)
    if image.shape != (cam.height_px, cam.width_px):
        raise GCSError(
            f"image {path} is {image.shape[1]}x{image.shape[0]} px but the camera "
            f"{cam.name!r} has {cam.width_px}x{cam.height_px}"
        )
    q, lat, lon, rel = row["q"], row["lat"], row["lon"], row["relative_alt"]
    ring = footprint(cam, q, lat, lon, rel, frame=frame)
    gsd = _gsd(cam, q, rel)
    t2 = time.perf_counter()
    mask = panel_mask(image, params)
    found = detect(image, gsd_m=gsd, params=params, mask=mask)
    # the panel mask beside the image, for the registration at the mission's end
    save_mask(path, mask)
    t3 = time.perf_counter()
    detections = []
    if found:
        us = np.array([d.u for d in found])
        vs = np.array([d.v for d in found])
        glat, glon = pixel_to_ground(cam, q, lat, lon, rel, us, vs, frame=frame)
        for d, a, b in zip(found, np.atleast_1d(glat), np.atleast_1d(glon), strict=True):
            d.extra.update(lat=float(a), lon=float(b))  # the centroid on the ground, degrees
            detections.append(d.to_dict())
    t4 = time.perf_counter()
    timing = {
        "load": (t1 - t0) * 1e3, "georef": (t2 - t1 + t4 - t3) * 1e3,
        "detect": (t3 - t2) * 1e3, "total": (t4 - t0) * 1e3,
        "cpu": (time.thread_time() - c0) * 1e3,  # this thread's CPU time: robust to a busy host
    }  # fmt: skip
    analysis = {
        "detections": detections,
        "gsd_m": gsd,
        "size_px": [cam.width_px, cam.height_px],
        "camera": cam.to_dict(),
        "background_k": float(median(image[::4, ::4].ravel())),
        "timing_ms": {k: round(v, 3) for k, v in timing.items()},
    }
    return {"footprint": [list(p) for p in ring], "analysis": analysis}


def _gsd(cam: Camera, q: Any, rel_alt: float) -> float:
    """Ground sample distance at the image centre, metres per pixel (slant range / f_px)."""
    from gcs.payload.georef import rotation_matrix

    axis = rotation_matrix(q) @ np.array([1.0, 0.0, 0.0])
    down = float(axis[2])
    if down <= 1e-6:
        return cam.gsd(max(rel_alt, 1e-3))
    return (rel_alt / down) / cam.focal_px if rel_alt > 0 else math.nan


class Pipeline:
    """Processes one mission's images as they are downloaded, then the mission as a whole.

    ``camera`` is the mission's camera model, or a callable ``camera(system) -> Camera | None``
    (from each vehicle's CAMERA_INFORMATION); None falls back to the image's metadata.
    ``on_processed(row)`` is called after each image's row is stored (push to clients)."""

    def __init__(
        self,
        store: Any,
        mission_id: int,
        camera: Camera | Callable[[int], Camera | None] | None = None,
        *,
        params: DetectParams = DEFAULT_PARAMS,
        frame: LocalFrame | None = None,
        on_processed: Callable[[dict[str, Any]], Any] | None = None,
    ):
        self.store, self.mission_id = store, mission_id
        self.camera, self.params, self.frame = camera, params, frame
        self.on_processed = on_processed
        self.timings_ms: list[dict[str, float]] = []  # per image, as analysed
        self.errors: list[str] = []

    def _camera(self, system: int) -> Camera | None:
        if self.camera is None or isinstance(self.camera, Camera):
            return self.camera
        return self.camera(system)

    async def process(self, row: dict[str, Any]) -> dict[str, Any] | None:
        """Analyse a downloaded capture row and store footprint and analysis; None (and the
        reason in ``errors`` and the row's ``error``) when the image cannot be analysed."""
        system, index = row["system"], row["image_index"]
        try:
            out = await asyncio.to_thread(
                analyse_image, row["file_path"], row, self._camera(system), self.params, self.frame
            )
        except GCSError as exc:
            message = f"capture {system}/{index}: {exc}"
            self.errors.append(message)
            await asyncio.to_thread(
                self.store.upsert_capture, self.mission_id, system, index, error=str(exc)
            )
            return None
        self.timings_ms.append(out["analysis"]["timing_ms"])
        stored = await asyncio.to_thread(
            self.store.upsert_capture, self.mission_id, system, index, **out
        )
        if self.on_processed is not None:
            self.on_processed(stored)
        return stored


def cameras_of(rows: list[dict[str, Any]], default: Camera | None = None) -> dict[int, Camera]:
    """system -> Camera, from the model each analysis recorded (else ``default``)."""
    out: dict[int, Camera] = {}
    for r in rows:
        cam = (r.get("analysis") or {}).get("camera")
        if r["system"] not in out and isinstance(cam, dict):
            with contextlib.suppress(GCSError, TypeError):
                out[r["system"]] = camera_from({k: v for k, v in cam.items()})
    for r in rows:
        if r["system"] not in out and default is not None:
            out[r["system"]] = default
    return out


def timing_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-image processing time (ms) of the analysed rows: median / p95 / max of the wall
    time, and the median of each step and of the CPU time."""
    timings = [
        r["analysis"]["timing_ms"] for r in rows if (r.get("analysis") or {}).get("timing_ms")
    ]
    if not timings:
        return {"images": 0, "median_ms": None, "p95_ms": None, "max_ms": None}
    arr = np.asarray([t["total"] for t in timings])
    steps = {
        f"{k}_median_ms": round(float(np.median([t[k] for t in timings if k in t])), 3)
        for k in ("load", "georef", "detect", "cpu")
        if any(k in t for t in timings)
    }
    return {
        "images": len(timings), "median_ms": round(float(np.median(arr)), 3),
        "p95_ms": round(float(np.percentile(arr, 95)), 3), "max_ms": round(float(arr.max()), 3),
        **steps,
    }  # fmt: skip


def mission_findings(
    rows: list[dict[str, Any]],
    regions: dict[str, Any],
    default: Camera | None = None,
    layout: Any = None,
) -> list[dict[str, Any]]:
    """Findings (finding dicts of the store) of a mission's analysed capture rows (CPU)."""
    return inspect_mission(rows, regions, default, layout)["findings"]


def inspect_mission(
    rows: list[dict[str, Any]],
    regions: dict[str, Any],
    default: Camera | None = None,
    layout: Any = None,
) -> dict[str, Any]:
    """The mission's findings placed by what the cameras saw (CPU, blocking).

    ``layout``: the plant's as-built layout (a :class:`~gcs.payload.layout.PlantLayout` or its
    GeoJSON), else it is inferred from the images (:func:`gcs.payload.infer.infer_layout`;
    None when they show no module grid). With a layout: every image is registered against it
    (:func:`gcs.payload.register.register_mission`), the detections are merged at the
    registered poses and each finding is screened (:func:`gcs.payload.modules.screen`: on a
    module, consistent across the views). Returns ``{"findings", "registrations": {capture
    id: Registration}, "screening": {...} | None, "layout": PlantLayout | None}``."""
    from gcs.payload.infer import infer_layout
    from gcs.payload.layout import parse_layout
    from gcs.payload.modules import ScreenParams, footprints_local, screen
    from gcs.payload.register import register_mission

    keep_freed_blocks()
    analysed = [r for r in rows if r.get("analysis") and r.get("lat") is not None]
    cams = cameras_of(analysed, default)
    usable = [r for r in analysed if r["system"] in cams]
    lay = parse_layout(layout) if layout is not None else None
    t0, c0 = time.perf_counter(), time.thread_time()
    as_built = lay is not None
    if lay is None and usable:
        lay = infer_layout(usable, cams, regions)
    # registration and clutter rejection need the as-built layout: a grid inferred from the
    # images carries their GPS error and gaps, and moved or dropped real defects (the demo
    # at 30 m with 0.3/0.6 overlap lost 2 of 8); inferred, it only numbers the modules
    regs = register_mission(usable, cams, lay) if as_built and usable else {}
    placed = [
        {**r, "lat": regs[r["id"]].lat, "lon": regs[r["id"]].lon} if r.get("id") in regs else r
        for r in usable
    ]
    reg_ms = (time.perf_counter() - t0) * 1e3
    reg_cpu_ms = (time.thread_time() - c0) * 1e3  # this thread's CPU: robust to a busy host
    # registered views agree to centimetres, not to the GPS's metre: link observations of one
    # defect within 0.6 m only (two glints a module apart stay two candidates)
    params = ClassifyParams(merge_min_m=0.6) if regs else ClassifyParams()
    found = build_findings(placed, cams, regions=regions or None, params=params)
    screening = None
    if lay is not None:
        # cameras closer than the merge distance are one viewpoint: a glint (which moves with
        # the camera) seen from both merged into one candidate "seen" twice; farther apart,
        # it moved out of the merge and the view that does not show it contradicts it
        sp = ScreenParams(viewpoint_m=params.merge_min_m)
        fps = footprints_local(placed, cams, lay)
        # the camera positions in one projection call (one a row: 0.07 ms each)
        seen = [r for r in placed if r.get("id") in fps]
        xs, ys = lay.frame.to_local(np.array([float(r["lon"]) for r in seen]),
                                    np.array([float(r["lat"]) for r in seen]))  # fmt: skip
        at = {r["id"]: (float(x), float(y)) for r, x, y in zip(seen, xs, ys, strict=True)}
        found, screening = screen(found, fps, lay, sp, reject=as_built, positions=at)
        screening["layout"] = lay.source
        if as_built:  # the module each view saw a kept finding on (gcs.payload.module_seen)
            from gcs.payload.module_seen import seen_modules

            found, voted = seen_modules(found, {r["id"]: r for r in placed}, cams, lay)
            screening.update(voted)
    # the mission's whole analysis after the images' own (registration, merge, screening):
    # this thread's CPU per image
    mission_cpu_ms = (time.thread_time() - c0) * 1e3 / max(len(usable), 1)
    return {"findings": found, "registrations": regs, "screening": screening, "layout": lay,
            "registration_ms": reg_ms / max(len(usable), 1),
            "registration_cpu_ms": reg_cpu_ms / max(len(usable), 1),
            "mission_cpu_ms": mission_cpu_ms}  # fmt: skip


def registration_summary(
    regs: dict[Any, Any], per_image_ms: float, cpu_ms: float | None = None,
    mission_cpu_ms: float | None = None,
) -> dict[str, Any] | None:  # fmt: skip
    """Median / p95 / max correction (m) of the registered images, (wall, CPU) ms per image of
    the layout inference and registration, and CPU ms per image of the mission's whole
    analysis after the images' own (registration, merge, screening)."""
    moved = [math.hypot(r.dx_m, r.dy_m) for r in regs.values() if r.method != "gps"]
    if not regs:
        return None
    arr = np.asarray(moved) if moved else np.zeros(1)
    return {
        "images": len(regs), "registered": len(moved),
        "median_shift_m": round(float(np.median(arr)), 3),
        "p95_shift_m": round(float(np.percentile(arr, 95)), 3),
        "max_shift_m": round(float(arr.max()), 3), "ms_per_image": round(per_image_ms, 3),
        "cpu_ms_per_image": None if cpu_ms is None else round(cpu_ms, 3),
        "mission_cpu_ms_per_image": None if mission_cpu_ms is None else round(mission_cpu_ms, 3),
    }  # fmt: skip


async def finish_mission(
    store: Any,
    mission_id: int,
    regions: dict[str, Any],
    pipeline: Pipeline | None = None,
    layout: Any = None,
    on_step: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """Per mission, once its images are analysed: findings (stored with
    ``Store.replace_findings``), what the footprints inspected of every region (``regions``:
    id -> lon/lat ring; :func:`gcs.payload.inspected.inspected`) and the summary figures.
    ``layout``: the plant's as-built module layout, else the one saved with the mission
    (:func:`gcs.payload.layout_store.load_layout`), else inferred from the images. Each
    capture's ``analysis.registration`` gets the correction applied to its position; the
    screening (clutter candidates rejected) is kept as a ``findings_screened`` event.
    ``on_step(name)`` is told each step as it begins (:data:`gcs.payload.progress.REPORT_STEPS`:
    findings, storing, coverage, summary). Returns ``{"findings": [...], "coverage": {...} |
    None, "summary": {...}}``."""
    from gcs.payload.layout_store import load_layout

    step = on_step or (lambda name: None)
    step("findings")

    rows = await asyncio.to_thread(store.list_captures, mission_id)
    default = None
    if pipeline is not None and isinstance(pipeline.camera, Camera):
        default = pipeline.camera
    if layout is None:
        layout = await asyncio.to_thread(load_layout, store, mission_id)
    t0 = time.perf_counter()
    out = await asyncio.to_thread(inspect_mission, rows, regions, default, layout)
    step("storing")
    stored = await asyncio.to_thread(store.replace_findings, mission_id, out["findings"])
    by_id = {r["id"]: r for r in rows}
    for cid, reg in out["registrations"].items():
        r = by_id.get(cid)
        if r is not None:
            analysis = {**r["analysis"], "registration": reg.to_dict()}
            await asyncio.to_thread(store.upsert_capture, mission_id, r["system"],
                                    r["image_index"], analysis=analysis)  # fmt: skip
    screening = out["screening"]
    if screening is not None:
        await asyncio.to_thread(store.add_event, "findings_screened", mission_id=mission_id,
                                detail=screening)  # fmt: skip
    coverage = None
    step("coverage")
    if regions:
        rings = [r["footprint"] for r in rows if r.get("footprint")]
        coverage = await asyncio.to_thread(inspected, rings, regions)
    step("summary")
    states = {s: sum(r["state"] == s for r in rows) for s in ("reported", "downloaded", "failed")}
    summary = {
        "captures": len(rows), **states,
        "analysed": sum(1 for r in rows if r.get("analysis")),
        "findings": len(stored), "findings_ms": round((time.perf_counter() - t0) * 1e3, 1),
        "inspected_fraction": None if coverage is None else coverage["fraction"],
        "gaps": None if coverage is None else sum(
            len(r["gaps"]) for r in coverage["regions"].values()),
        "processing": timing_summary(rows),
        "registration": registration_summary(
            out["registrations"], out["registration_ms"], out["registration_cpu_ms"],
            out["mission_cpu_ms"]),
        "layout": None if out["layout"] is None else out["layout"].source,
        "rejected": None if screening is None else {
            k: screening.get(k, 0) for k in ("candidates", "off_module", "inconsistent",
                                             "one_sided", "module_voted", "module_renamed")},
    }  # fmt: skip
    return {"findings": stored, "coverage": coverage, "summary": summary}


# --- the report of a mission, from the store ------------------------------------------------
def mission_regions(
    mission: dict[str, Any], plan_geojson: Any = None
) -> tuple[LocalFrame | None, dict[str, Any]]:
    """(local frame, region id -> lon/lat ring) of a stored mission: from its scenario (local
    metres with an origin), else (no frame) the ``role: region`` polygons of its plan's GeoJSON
    export, else nothing."""
    scenario = mission.get("scenario")
    if isinstance(scenario, dict) and scenario.get("origin") and scenario.get("regions"):
        sc = Scenario.from_dict(scenario)
        frame = LocalFrame(sc.origin)  # type: ignore[arg-type]
        return frame, {
            r.id: [tuple(map(float, p)) for p in frame.points_to_wgs84(r.polygon)]
            for r in sc.regions
        }
    if isinstance(plan_geojson, dict):
        return None, regions_from_geojson(plan_geojson)
    return None, {}


def stored_progress(store: Any, mission: dict[str, Any], rows: list[dict[str, Any]]) -> dict:
    """The payload progress of a mission from the store (:func:`gcs.payload.progress.from_rows`;
    no rate or ETA): done once its ``payload_processed`` event is stored."""
    from gcs.payload.progress import from_rows

    processed = store.list_events(mission_id=mission["id"], kind="payload_processed", limit=1)
    ended = mission.get("status") in ("completed", "aborted", "failed")
    return from_rows(mission["id"], rows, bool(processed), ended)


def mission_report(
    store: Any, mission_id: int, progress: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The report documents of a mission (blocking: call it in a thread): ``json`` (mission,
    summary, inspected fraction and gaps per region, findings, ``partial`` and ``progress``),
    ``geojson`` (regions, image footprints, findings, gaps; WGS84) and ``html``
    (:mod:`gcs.payload.report`; a banner when partial). ``progress``: the live payload progress
    (:meth:`gcs.payload.progress.PayloadProgress.snapshot`), else read from the store. A report
    made before the analysis is done (images pending, findings not made) is ``partial``."""
    from gcs.payload import report

    m = store.get_mission(mission_id)
    if m is None:
        raise NotFoundError(f"no mission {mission_id}")
    stored_plan = store.get_plan(mission_id) or {}
    _, regions = mission_regions(m, stored_plan.get("geojson"))
    rows = store.list_captures(mission_id)
    findings = store.list_findings(mission_id)
    rings = [r["footprint"] for r in rows if r.get("footprint")]
    coverage = inspected(rings, regions) if regions else None
    screened = store.list_events(mission_id=mission_id, kind="findings_screened", limit=10**6)
    screening = screened[-1]["detail"] if screened else None
    if progress is None:
        progress = stored_progress(store, m, rows)
    return report.documents(m, rows, findings, regions, coverage, timing_summary(rows),
                            screening=screening, progress=progress)  # fmt: skip


def write_report(store: Any, mission_id: int, out: Path) -> list[Path]:
    """Write report.json, report.geojson, report.html and the findings' thumbnails (PNG)
    into ``out``; returns the paths written."""
    from gcs.payload import report

    docs = mission_report(store, mission_id)
    return report.write(docs, store.list_captures(mission_id), out)
