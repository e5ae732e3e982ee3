"""Detections of many images -> defects on the ground (findings), classified, with regions.

1. :func:`locate`: each :class:`~gcs.payload.detect.Detection` of a capture is put on the ground
   with the capture's pose (:func:`gcs.payload.georef.pixel_to_ground`): its centroid
   (``lat, lon``), the ground outline of its equivalent rectangle, its area in m² (pixel count x
   the ground area of one pixel there) and a view score (0 at the image centre, 1 at a corner).
2. :func:`merge`: observations of one defect in overlapping images are clustered by ground
   distance (scipy cKDTree pairs, shortest first, union-find): two observations link when they
   are within ``max(merge_min_m, merge_size_factor x the larger one's long side)``, look alike
   (peak ΔT and area within ``merge_dt_ratio`` / ``merge_area_ratio``; a view cut by the image
   border only not larger than the area ratio allows) and their clusters share no capture (two
   blobs of one image are two defects).
3. :func:`classify`: the kind from the best view (lowest view score; a view that touches the
   image border only when no other) by the rules of :class:`ClassifyParams`, the one place
   of the thresholds. Position: the mean of the observations weighted by ``1 / (0.1 + view²)``.
4. :func:`assign_region`: the region whose polygon holds the finding, else None.
5. Faint findings (peak ΔT below ``soiling_max_dt_k``) seen in two images or more get
   ``detail.side_share``: per view ``[capture, least contrast to the glass around it / its
   ΔT]`` (:mod:`gcs.payload.sides`, from the images' ``file_path``; the screening of
   :mod:`gcs.payload.modules` does not count a view where it is one-sided).

:func:`build_findings` runs the chain on capture rows (docs/CONTRACTS.md section 1: ``id, lat,
lon, relative_alt, q, analysis``) and returns finding dicts of the findings table: ``kind, lat,
lon, delta_t_k, area_m2, region, captures, detail``. :func:`evaluate` scores findings against
the emulator's ground truth (section 4). Degrees WGS84, metres, kelvin throughout.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import Point, shape
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import Polygon
from shapely.prepared import prep

from gcs.geo import LocalFrame
from gcs.payload.detect_types import Detection
from gcs.payload.georef import GeorefError, pixel_to_ground
from gcs.payload.sides import side_shares
from gcs.planning.camera import Camera

__all__ = [
    "KINDS",
    "ClassifyParams",
    "Observation",
    "assign_region",
    "build_findings",
    "classify",
    "evaluate",
    "locate",
    "merge",
    "region_geometries",
]

KINDS = ("hot_spot", "substring", "hot_module", "soiling")


@dataclass(frozen=True)
class ClassifyParams:
    """Classification and merge thresholds. Sizes relative to a module of ``module_long_m`` x
    ``module_short_m`` with ``cells`` cells; ΔT is the detection's peak over its background.

    Rules, first match wins:

    1. ``hot_spot``: area <= ``hot_spot_max_cells`` cells and ΔT >= ``hot_spot_min_dt_k``;
    2. ``soiling``: ΔT < ``soiling_max_dt_k`` (a warm but faint patch of any shape);
    3. ``substring``: elongation >= ``substring_min_elongation`` and area within
       ``substring_area`` (fraction of a module; a bypass-diode third is ~0.33);
    4. ``hot_module``: area within ``hot_module_area`` (fraction of a module) and box fill >=
       ``hot_module_min_fill`` (rectangular);
    5. otherwise ``soiling`` when ragged (box fill < ``hot_module_min_fill``) and ``hot_spot``
       when smaller than ``substring_area[0]``, else ``hot_module``.
    """

    module_long_m: float = 1.7
    module_short_m: float = 1.0
    cells: int = 60
    hot_spot_max_cells: float = 4.0
    hot_spot_min_dt_k: float = 5.0
    soiling_max_dt_k: float = 3.6
    substring_min_elongation: float = 2.5
    substring_area: tuple[float, float] = (0.15, 0.65)
    hot_module_area: tuple[float, float] = (0.5, 2.5)
    hot_module_min_fill: float = 0.78
    merge_min_m: float = 1.5  # link distance floor (GPS bias between images up to ~1 m)
    merge_size_factor: float = 0.6  # ... or this times the larger blob's long side
    merge_dt_ratio: float = 2.0  # linked blobs' peak ΔT differ by at most this factor
    merge_area_ratio: float = 4.0  # ... and their areas (unless one touches the image border)

    @property
    def module_area_m2(self) -> float:
        """The area of one PV module, m²."""
        return self.module_long_m * self.module_short_m


@dataclass
class Observation:
    """One detection on the ground. ``view``: 0 image centre .. 1 corner."""

    capture: Any  # the capture's id
    detection: Detection
    lat: float
    lon: float
    area_m2: float
    major_m: float
    minor_m: float
    outline: list[tuple[float, float]]  # closed (lon, lat) ring of the equivalent rectangle
    view: float

    @property
    def weight(self) -> float:
        """How much this view counts when views are merged: the image centre most, the corners
        least."""
        return 1.0 / (0.1 + self.view**2)


def locate(
    detections: Iterable[Detection],
    capture: Mapping[str, Any],
    camera: Camera,
    *,
    frame: LocalFrame | None = None,
) -> list[Observation]:
    """Ground observations of one capture's detections (pose from ``capture``: ``lat``,
    ``lon`` degrees, ``relative_alt`` m, ``q`` [w, x, y, z] camera attitude in NED)."""
    dets = list(detections)
    if not dets:
        return []
    lat, lon = float(capture["lat"]), float(capture["lon"])
    rel_alt, q = float(capture["relative_alt"]), capture["q"]
    fr = frame or LocalFrame.around([lon], [lat])
    cx, cy = camera.width_px / 2, camera.height_px / 2
    # per detection 7 pixels: centroid, +1 px in u and in v (the pixel's ground area), and
    # the 4 corners of the equivalent rectangle; all of a capture's put on the ground at once
    # (one pose, one Jacobian of the frame: per detection they cost 10 ms on a cluttered image)
    pts = []
    for d in dets:
        th = math.radians(d.orientation_deg)
        e1 = np.array([math.cos(th), math.sin(th)]) * d.major_px / 2
        e2 = np.array([-math.sin(th), math.cos(th)]) * d.minor_px / 2
        c = np.array([d.u, d.v])
        one_u, one_v = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        pts.append([c, c + one_u, c + one_v, c - e1 - e2, c + e1 - e2, c + e1 + e2,
                    c - e1 + e2])  # fmt: skip
    uv = np.asarray(pts).reshape(-1, 2)
    glat_all, glon_all = pixel_to_ground(camera, q, lat, lon, rel_alt, uv[:, 0], uv[:, 1],
                                         frame=fr)  # fmt: skip
    xy_all = fr.points_to_local(np.column_stack([glon_all, glat_all]))
    out = []
    for k, d in enumerate(dets):
        glat, glon, xy = glat_all[7 * k : 7 * k + 7], glon_all[7 * k : 7 * k + 7], xy_all[7 * k :]
        du, dv = xy[1] - xy[0], xy[2] - xy[0]
        px_m2 = abs(du[0] * dv[1] - du[1] * dv[0])
        ring = [(float(a), float(b)) for a, b in zip(glon[3:], glat[3:], strict=True)]
        out.append(
            Observation(
                capture=capture.get("id"), detection=d, lat=float(glat[0]), lon=float(glon[0]),
                area_m2=float(d.area_px * px_m2),
                major_m=float(np.linalg.norm(xy[4] - xy[3])) if d.major_px else 0.0,
                minor_m=float(np.linalg.norm(xy[6] - xy[3])) if d.minor_px else 0.0,
                outline=[*ring, ring[0]],
                view=float(math.hypot((d.u - cx) / cx, (d.v - cy) / cy) / math.sqrt(2)),
            )
        )  # fmt: skip
    return out


def merge(
    observations: Sequence[Observation], params: ClassifyParams = ClassifyParams()
) -> list[list[Observation]]:
    """Clusters of observations of the same defect (module docstring, step 2)."""
    obs = list(observations)
    if not obs:
        return []
    frame = LocalFrame.around([o.lon for o in obs], [o.lat for o in obs])
    xy = frame.points_to_local([(o.lon, o.lat) for o in obs])
    size = np.array([o.major_m for o in obs])
    reach = max(params.merge_min_m, params.merge_size_factor * float(size.max()))
    pairs = cKDTree(xy).query_pairs(reach, output_type="ndarray")
    parent = list(range(len(obs)))
    caps = [{o.capture} for o in obs]

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if len(pairs):
        dist = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
        for k in np.argsort(dist, kind="stable"):
            i, j = int(pairs[k, 0]), int(pairs[k, 1])
            limit = max(params.merge_min_m, params.merge_size_factor * max(size[i], size[j]))
            if dist[k] > limit or not _alike(obs[i], obs[j], params):
                continue
            ri, rj = root(i), root(j)
            if ri == rj or caps[ri] & caps[rj]:
                continue
            parent[rj] = ri
            caps[ri] |= caps[rj]
    groups: dict[int, list[Observation]] = {}
    for i, o in enumerate(obs):
        groups.setdefault(root(i), []).append(o)
    return list(groups.values())


def _alike(a: Observation, b: Observation, params: ClassifyParams) -> bool:
    """Could two observations be one defect? Peak ΔT and area within the merge ratios. A view
    cut by the image border (partial, against a biased background) may have any ΔT and be any
    smaller part of the whole, but not larger than ``merge_area_ratio`` x a whole view: a cut
    removes pixels. (A large warm area cut by the border, 1.8 m², once linked a glint's
    0.02 m² fragment on the next module 1.5 m away in the next image, so the glint counted as
    seen from two viewpoints and became a finding: West Kingsmill, seed 1, clutter on.)"""
    da, db = a.detection, b.detection
    if da.touches_border and db.touches_border:
        return True
    lo, hi = sorted((max(a.area_m2, 1e-9), max(b.area_m2, 1e-9)))
    if da.touches_border or db.touches_border:
        cut, whole = (a, b) if da.touches_border else (b, a)
        return max(cut.area_m2, 1e-9) <= params.merge_area_ratio * max(whole.area_m2, 1e-9)
    lo_t, hi_t = sorted((max(da.peak_dt_k, 1e-6), max(db.peak_dt_k, 1e-6)))
    if hi_t > params.merge_dt_ratio * lo_t:
        return False
    return hi <= params.merge_area_ratio * lo


def classify(obs: Observation, params: ClassifyParams = ClassifyParams()) -> str:
    """The defect kind of one (best) observation by the rules of :class:`ClassifyParams`."""
    d = obs.detection
    module = params.module_area_m2
    cell = module / params.cells
    area, dt = obs.area_m2, d.peak_dt_k
    fill = d.box_fill
    if area <= params.hot_spot_max_cells * cell and dt >= params.hot_spot_min_dt_k:
        return "hot_spot"
    if dt < params.soiling_max_dt_k:
        return "soiling"
    lo, hi = params.substring_area
    if d.elongation >= params.substring_min_elongation and lo * module <= area <= hi * module:
        return "substring"
    lo_m, hi_m = params.hot_module_area
    if lo_m * module <= area <= hi_m * module and fill >= params.hot_module_min_fill:
        return "hot_module"
    if fill < params.hot_module_min_fill:
        return "soiling"
    return "hot_spot" if area < lo * module else "hot_module"


def region_geometries(regions: Any) -> list[tuple[Any, BaseGeometry]]:
    """(key, lon/lat shapely geometry) from {key: ring | GeoJSON geometry | shapely} or a
    GeoJSON FeatureCollection (its region polygons; key: ``properties.region``, else
    ``properties.id``, else the feature's ``id``, else its position)."""
    if regions is None:
        return []
    items: list[tuple[Any, Any]] = []
    if isinstance(regions, Mapping) and regions.get("type") == "FeatureCollection":
        for i, f in enumerate(regions.get("features", [])):
            props = f.get("properties") or {}
            if props.get("role", "region") != "region" or not f.get("geometry"):
                continue
            if f["geometry"].get("type") not in ("Polygon", "MultiPolygon"):
                continue
            key = props.get("region", props.get("id", f.get("id", i)))
            items.append((key, shape(f["geometry"])))
    else:
        for key, g in dict(regions).items():
            if isinstance(g, BaseGeometry):
                geom = g
            elif isinstance(g, Mapping):
                geom = shape(g)
            else:
                geom = Polygon([tuple(p)[:2] for p in g])
            items.append((key, geom))
    return items


def _region_shapes(regions: Any) -> list[tuple[Any, Any]]:
    return [(k, prep(g)) for k, g in region_geometries(regions)]


def assign_region(lat: float, lon: float, regions: Any) -> Any:
    """The key of the first region (:func:`region_geometries`) holding the point, or None."""
    return _region_at(lat, lon, _region_shapes(regions))


def _region_at(lat: float, lon: float, shapes: list[tuple[Any, Any]]) -> Any:
    pt = Point(lon, lat)
    for key, geom in shapes:
        if geom.intersects(pt):
            return key
    return None


def _detections_of(capture: Mapping[str, Any]) -> list[Detection]:
    a = capture.get("analysis")
    if isinstance(a, Mapping):
        a = a.get("detections")
    return [d if isinstance(d, Detection) else Detection.from_dict(d) for d in a or []]


def build_findings(
    captures: Iterable[Mapping[str, Any]],
    camera: Camera | Mapping[Any, Camera],
    *,
    regions: Any = None,
    params: ClassifyParams = ClassifyParams(),
) -> list[dict[str, Any]]:
    """Finding dicts of the findings table from capture rows with ``analysis`` (a list of
    detection dicts, or ``{"detections": [...]}``). ``camera``: one Camera, or a mapping from
    the capture's ``system`` to its Camera. Captures whose pose cannot be put on the ground
    (:class:`~gcs.payload.georef.GeorefError`: camera not above home, looking at the sky) are
    left out. Sorted by kind, then ΔT (hottest first)."""
    observations: list[Observation] = []
    captures = list(captures)
    pts = [(float(c["lon"]), float(c["lat"])) for c in captures if c.get("lat") is not None]
    # one frame for the mission (a projection per capture cost ~10 ms each)
    frame = LocalFrame.around([p[0] for p in pts], [p[1] for p in pts]) if pts else None
    for k, cap in enumerate(captures):
        dets = _detections_of(cap)
        if not dets:
            continue
        if cap.get("id") is None:  # an unsaved row: its position names it
            cap = {**cap, "id": f"#{k}"}
        cam = camera if isinstance(camera, Camera) else camera[cap.get("system")]
        try:
            observations.extend(locate(dets, cap, cam, frame=frame))
        except GeorefError:  # a pose that does not meet the ground: its image cannot be placed
            continue
    shapes = _region_shapes(regions)
    out = []
    groups = merge(observations, params)
    bests = [min([o for o in g if not o.detection.touches_border] or g, key=lambda o: o.view)
             for g in groups]  # fmt: skip
    # faint candidates seen in two images or more: warmer than the glass on every side in
    # each view? (gcs.payload.sides: the sunny side of a cloud shadow's edge is not)
    faint = [i for i, (g, b) in enumerate(zip(groups, bests, strict=True))
             if b.detection.peak_dt_k < params.soiling_max_dt_k
             and len({o.capture for o in g}) >= 2]  # fmt: skip
    by_id = {c["id"] if c.get("id") is not None else f"#{k}": c for k, c in enumerate(captures)}
    sides = dict(zip(faint, side_shares([groups[i] for i in faint], by_id), strict=True))
    for i, group in enumerate(groups):
        best = bests[i]
        w = np.array([o.weight for o in group])
        lat = float(np.dot(w, [o.lat for o in group]) / w.sum())
        lon = float(np.dot(w, [o.lon for o in group]) / w.sum())
        d = best.detection
        kind = classify(best, params)
        out.append(
            {
                "kind": kind,
                "lat": lat,
                "lon": lon,
                "delta_t_k": round(d.peak_dt_k, 3),
                "area_m2": round(best.area_m2, 4),
                "region": _region_at(lat, lon, shapes),
                "captures": sorted({o.capture for o in group}, key=str),
                "detail": {
                    "observations": len(group),
                    "best_capture": best.capture,
                    "u": round(d.u, 2),
                    "v": round(d.v, 2),
                    "bbox": list(d.bbox),
                    "mean_dt_k": round(d.mean_dt_k, 3),
                    "background_k": round(d.background_k, 2),
                    "size_m": [round(best.major_m, 3), round(best.minor_m, 3)],
                    "elongation": round(d.elongation, 3),
                    "fill": round(d.box_fill, 3),
                    "view": round(best.view, 3),
                    "outline": [[round(a, 8), round(b, 8)] for a, b in best.outline],
                },
            }
        )
        if i in sides:  # [capture, least side contrast / own ΔT] per view
            out[-1]["detail"]["side_share"] = [[c, round(v, 3)] for c, v in sides[i].items()]
    out.sort(key=lambda f: (KINDS.index(f["kind"]), -f["delta_t_k"]))
    return out


def evaluate(
    findings: Sequence[Mapping[str, Any]], truth: Mapping[str, Any], tolerance_m: float = 1.0
) -> dict[str, Any]:
    """Findings against the emulator's truth FeatureCollection (its ``role: "defect"`` Points):
    each truth defect is matched to at most one finding within ``tolerance_m`` (closest pairs
    first). Returns ``recall``, ``precision`` (1.0 when there is nothing to count), ``matched``,
    ``truth``, ``findings``, ``error_m`` {``median``, ``p95``, ``max``} over the matches (None
    without), ``kind_accuracy`` (share of the matches of the right kind), ``per_kind`` {truth
    kind: {``truth``, ``found``, ``recall``}} and ``confusion`` {truth kind: {found kind |
    "missed": n}}."""
    if not (isinstance(tolerance_m, int | float) and tolerance_m > 0):
        raise ValueError(f"tolerance_m must be > 0 metres, got {tolerance_m!r}")
    defects = [
        f for f in truth.get("features", [])
        if (f.get("properties") or {}).get("role") == "defect"
    ]  # fmt: skip
    t_ll = [tuple(f["geometry"]["coordinates"][:2]) for f in defects]
    f_ll = [(float(f["lon"]), float(f["lat"])) for f in findings]
    confusion: dict[str, dict[str, int]] = {}
    errors: list[float] = []
    matched_t: set[int] = set()
    matched_f: set[int] = set()
    pairs: list[tuple[float, int, int]] = []
    if t_ll and f_ll:
        frame = LocalFrame.around([p[0] for p in t_ll + f_ll], [p[1] for p in t_ll + f_ll])
        txy, fxy = frame.points_to_local(t_ll), frame.points_to_local(f_ll)
        tree = cKDTree(fxy)
        for i, near in enumerate(tree.query_ball_point(txy, tolerance_m)):
            for j in near:
                pairs.append((float(np.hypot(*(txy[i] - fxy[j]))), i, j))
    for dist, i, j in sorted(pairs):
        if i in matched_t or j in matched_f:
            continue
        matched_t.add(i)
        matched_f.add(j)
        errors.append(dist)
        tk = defects[i]["properties"].get("kind", "?")
        fk = findings[j]["kind"]
        confusion.setdefault(tk, {}).setdefault(fk, 0)
        confusion[tk][fk] += 1
    for i, f in enumerate(defects):
        if i not in matched_t:
            tk = f["properties"].get("kind", "?")
            confusion.setdefault(tk, {}).setdefault("missed", 0)
            confusion[tk]["missed"] += 1
    n = len(matched_t)
    err = np.array(errors)
    return {
        "truth": len(defects),
        "findings": len(findings),
        "matched": n,
        "recall": n / len(defects) if defects else 1.0,
        "precision": n / len(findings) if findings else 1.0,
        "error_m": {
            "median": float(np.median(err)) if n else None,
            "p95": float(np.percentile(err, 95)) if n else None,
            "max": float(err.max()) if n else None,
        },
        "kind_accuracy": (sum(v.get(k, 0) for k, v in confusion.items()) / n if n else None),
        "per_kind": {k: _kind_score(v) for k, v in sorted(confusion.items())},
        "confusion": confusion,
    }


def _kind_score(row: Mapping[str, int]) -> dict[str, Any]:
    truth = sum(row.values())
    found = truth - row.get("missed", 0)
    return {"truth": truth, "found": found, "recall": found / truth if truth else 1.0}
