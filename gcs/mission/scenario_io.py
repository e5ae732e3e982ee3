"""Read scenarios: JSON in local metres, GeoJSON and KML/KMZ in WGS84, and the bundled plants.

- **Scenario JSON** (DESIGN.md): ``lane_width``, ``uavs[{id, start}]``, ``regions[{id, polygon}]``,
  optional ``origin {lat, lon, alt}``, ``options {pattern, assigner, spiral_finish, order,
  wp_spacing}`` and ``vehicle {speed, endurance_min, reserve, max_items, swap_min, climb_s,
  land_s, accel}`` (the limits of one battery and of the autopilot's memory:
  :class:`~gcs.planning.vehicle.VehicleProfile`; with it the plan is cut into sorties); local
  ENU metres (x east, y north). Instead of ``lane_width``: ``camera`` (a
  preset name or ``{width_px, height_px, sensor_w_mm, sensor_h_mm, focal_mm}``), ``altitude``
  (m above home) and ``overlap`` (``{"side", "front"}`` fractions or one number; defaults:
  :data:`gcs.planning.settings.DEFAULTS`): the lane width is the camera's survey spacing
  (:mod:`gcs.planning.camera`) and the scenario keeps the camera member for the plan. In every
  format these are settings like ``lane_width`` (GeoJSON properties, KML ExtendedData:
  ``overlap`` as ``0.7,0.8``, ``camera`` and ``vehicle`` objects as JSON text).
- **GeoJSON** FeatureCollection (lon, lat degrees): Polygon features are regions (id: property
  ``id``, else the feature ``id``, ``region``, ``name``, else the feature index; a MultiPolygon
  gives ``<id>-1``, ``<id>-2``...); Point features with ``"role": "uav"`` are UAV starts; other
  features (paths, labels, polygons with another ``role``) are ignored, so a plan exported
  by :mod:`gcs.mission.export` loads back as its scenario. ``lane_width``, ``origin`` and the
  options (flat or as ``options``) are top-level ``properties``.
- **KML/KMZ** (fastkml): Placemark polygons are regions named by the Placemark; Points named
  ``uav...`` or with ExtendedData ``role=uav`` are UAV starts; ``lane_width``, options and
  ``origin_lat``/``origin_lon``/``origin_alt`` from Document/Folder ExtendedData.

WGS84 is projected with :mod:`gcs.geo` around ``origin``, else the bounding-box centre.
``overrides`` (CLI: ``lane_width``, ``origin``, option names, ``camera``, ``altitude``,
``overlap``; None = not given) beat the file.
Errors are PlanningError (ScenarioFileError if the file cannot be read or parsed) with a field
path into the source (``features[3].polygon[5]``, ``Placemark[2].start``).
"""

from __future__ import annotations

import dataclasses
import io
import json
import re
import zipfile
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from lxml import etree

from gcs.errors import PlanningError, ScenarioFileError
from gcs.geo import LocalFrame, bbox_origin, check_lonlat
from gcs.mission.zones_io import add_zone, apply_zones, localise, zone_role
from gcs.planning.settings import DEFAULT_LANE_WIDTH, DEFAULT_PLANT_UAVS
from gcs.planning.types import Scenario
from gcs.planning.validate import (
    HOLES,
    OPTION_KEYS,
    build_origin,
    build_scenario,
    number,
    suggest,
)
from gcs.planning.vehicle import VehicleProfile

FORMATS = ("json", "geojson", "kml", "kmz")
CAMERA_KEYS = ("camera", "altitude", "overlap")
SETTING_KEYS = ("lane_width", "origin", "options", "vehicle", *OPTION_KEYS, *CAMERA_KEYS)
_KML_NS = "{http://www.opengis.net/kml/2.2}"


def load_scenario(
    source: str | Path | bytes | dict[str, Any],
    fmt: str | None = None,
    overrides: dict | None = None,
) -> Scenario:
    """Load and validate a scenario from a path, from the text itself (a string starting
    with ``{`` or ``<``, or bytes), or from an already parsed JSON object (scenario JSON or
    GeoJSON). ``fmt`` is one of :data:`FORMATS` or None (by extension, then content; ``json``
    also accepts GeoJSON content)."""
    if isinstance(source, dict):
        raw, kind = source, "json"
    else:
        data, label, kind = _read(source, fmt)
        if kind in ("kml", "kmz"):
            return _assemble(_kml_raw(data, label, kind == "kmz"), overrides)
        raw = _parse_json(data, label)
    if raw.get("type") in ("FeatureCollection", "Feature"):
        return _assemble(_geojson_raw(raw), overrides)
    if kind == "geojson":
        raise ScenarioFileError("expected a GeoJSON FeatureCollection", label)
    settings = _settings(raw, "", extra=("uavs", "regions", "fence", "keep_out"))
    out = _Raw(settings, raw.get("uavs"), raw.get("regions"), False)
    out.fence, out.keep_out = raw.get("fence"), raw.get("keep_out")
    return _assemble(out, overrides)


@dataclass
class _Raw:
    """A scenario before validation: WGS84 if ``lonlat``, else local metres. ``*_src`` name
    each item's place in the source file, for error fields."""

    settings: dict[str, Any]
    uavs: Any
    regions: Any
    lonlat: bool = True
    uav_src: list[str] = field(default_factory=list)
    region_src: list[str] = field(default_factory=list)
    hint: str = 'add "uavs": [{"id": "uav1", "start": [x, y]}]'  # for the "no UAVs" error
    fence: Any = None  # {"polygon": ring} (gcs.mission.zones_io)
    keep_out: Any = None  # [{"id", "polygon"}]
    fence_src: str = ""
    keep_out_src: list[str] = field(default_factory=list)


def _assemble(raw: _Raw, overrides: dict | None) -> Scenario:
    settings = dict(raw.settings)
    for key, value in (overrides or {}).items():
        if key not in SETTING_KEYS or key == "options":
            msg = f"unknown override {key!r}{suggest(key, SETTING_KEYS)}"
            raise PlanningError(msg, f"overrides.{key}")
        if value is not None and key == "vehicle" and isinstance(settings.get("vehicle"), dict):
            settings["vehicle"] = {**settings["vehicle"], **value}  # flags beat the file's
        elif value is not None:
            settings[key] = value
    camera = _camera(settings)
    vehicle = None
    if settings.get("vehicle") is not None:
        vehicle = VehicleProfile.from_dict(settings["vehicle"], field="vehicle")
    if settings.get("lane_width") is None:
        msg = (
            "no lane width given; add lane_width (metres) or a camera (with altitude and "
            "overlap) to the scenario, or pass --lane-width or --camera"
        )
        raise PlanningError(msg, "lane_width")
    if not raw.uavs:
        raise PlanningError(f"no UAV starts found; {raw.hint}", "uavs")
    options = dict(settings.get("options") or {})
    options.update({k: settings[k] for k in OPTION_KEYS if k in settings})
    origin = settings.get("origin")
    if raw.lonlat:
        pts = [p for r in raw.regions for p in r["polygon"]] + [u["start"] for u in raw.uavs]
        origin = build_origin(origin) or bbox_origin(*zip(*pts, strict=True))
        frame = LocalFrame(origin)
        for item, src in zip(raw.regions, raw.region_src, strict=True):
            item["polygon"] = frame.points_to_local(item["polygon"], src).tolist()
        for item, src in zip(raw.uavs, raw.uav_src, strict=True):
            item["start"] = [float(v) for v in frame.to_local(*item["start"], src)]
        localise(raw, frame)
    try:
        sc = build_scenario(settings["lane_width"], raw.uavs, raw.regions, origin, options, camera)
        sc = apply_zones(sc, raw)
        return sc if vehicle is None else dataclasses.replace(sc, vehicle=vehicle)
    except PlanningError as exc:
        m = re.match(r"(regions|uavs)\[(\d+)\](.*)", exc.field or "")
        srcs = raw.region_src if m and m.group(1) == "regions" else raw.uav_src
        if m and srcs:  # regions[k].polygon[5] -> features[i].polygon[5]
            exc.field = srcs[int(m.group(2))] + m.group(3)
        raise


def _camera(settings: dict[str, Any]) -> dict[str, Any] | None:
    """The camera member of ``camera``/``altitude``/``overlap`` (None without a camera); sets
    ``settings["lane_width"]`` to the camera's (a lane width given too must agree within 1 %)."""
    if settings.get("camera") is None:
        if settings.get("overlap") is not None:
            raise PlanningError("overlap needs a camera to apply to; add camera", "overlap")
        return None
    from gcs.planning.camera import camera_member

    member = camera_member(
        settings["camera"], settings.get("altitude"), settings.get("overlap"),
        settings.get("lane_width"),
    )  # fmt: skip
    settings["lane_width"] = member["lane_width"]
    return member


def _geojson_raw(raw: dict[str, Any]) -> _Raw:
    features = [raw] if raw.get("type") == "Feature" else raw.get("features")
    if not isinstance(features, list):
        raise PlanningError("a FeatureCollection needs a list of features", "features")
    props = raw.get("properties") if raw.get("type") == "FeatureCollection" else None
    out = _Raw(_settings(props or {}, "properties."), [], [])
    out.hint = 'add Point features with "role": "uav"'
    for i, feat in enumerate(features):
        if not isinstance(feat, dict) or feat.get("type") != "Feature":
            raise PlanningError("expected a GeoJSON Feature", f"features[{i}]")
        _add_feature(out, feat, f"features[{i}]", i, is_uav=None)
    if not out.regions:
        raise PlanningError("no regions found; add Polygon features", "features")
    return out


def _add_feature(out: _Raw, feat: dict, src: str, index: int, is_uav: bool | None) -> None:
    """Add one GeoJSON-like feature (lon/lat) to ``out``; ``is_uav`` overrides its role."""
    props, geom = feat.get("properties") or {}, feat.get("geometry")
    if not isinstance(props, dict) or not isinstance(geom, dict):
        return
    gtype, role = geom.get("type"), str(props.get("role", "")).strip().lower()
    fid = next((v for v in (props.get("id"), feat.get("id")) if v is not None), None)
    if gtype == "Point" and (role == "uav" if is_uav is None else is_uav):
        uid = fid if fid is not None else props.get("name", f"uav{len(out.uavs) + 1}")
        out.uavs.append({"id": uid, "start": _lonlat(geom.get("coordinates"), f"{src}.start")})
        out.uav_src.append(src)
        return
    if (zone := zone_role(role, None if is_uav is None else props.get("id"))) is not None:
        return add_zone(out, zone, fid, geom, src, _lonlat)
    if role not in ("", "region"):
        return
    rid = next((v for v in (fid, props.get("region"), props.get("name")) if v is not None), index)
    coords = geom.get("coordinates")
    if gtype == "GeometryCollection":  # a KML MultiGeometry: its polygons
        coords = [g.get("coordinates") for g in geom["geometries"] if g["type"] == "Polygon"]
        gtype, coords = ("Polygon", coords[0]) if len(coords) == 1 else ("MultiPolygon", coords)
    if gtype == "Polygon":
        _add_region(out, rid, coords, src)
    elif gtype == "MultiPolygon":
        for k, rings in enumerate(_list(coords, f"{src}.coordinates")):
            _add_region(out, f"{rid}-{k + 1}", rings, f"{src}.part[{k}]")


def _add_region(out: _Raw, rid: Any, rings: Any, src: str) -> None:
    rings = _list(rings, f"{src}.polygon")
    if len(rings) != 1:
        msg = HOLES.format(label=f"region {str(rid)!r}") if rings else "polygon has no ring"
        raise PlanningError(msg, f"{src}.polygon")
    ring = _list(rings[0], f"{src}.polygon")
    out.regions.append(
        {"id": rid, "polygon": [_lonlat(p, f"{src}.polygon[{j}]") for j, p in enumerate(ring)]}
    )
    out.region_src.append(src)


def _lonlat(pos: Any, field: str) -> tuple[float, float]:
    if not isinstance(pos, list | tuple) or len(pos) < 2:
        raise PlanningError(f"expected a position [lon, lat], got {pos!r:.40}", field)
    lon, lat = number(pos[0], f"{field}[0]"), number(pos[1], f"{field}[1]")
    check_lonlat(lon, lat, field)
    return lon, lat


# --- KML / KMZ -----------------------------------------------------------------------------


def _kml_raw(data: bytes, label: str, kmz: bool) -> _Raw:
    from fastkml import config, kml

    try:
        if kmz or data[:4] == b"PK\x03\x04":
            with zipfile.ZipFile(io.BytesIO(data)) as z:
                names = [n for n in z.namelist() if n.lower().endswith(".kml")] or [None]
                data = z.read("doc.kml" if "doc.kml" in names else names[0])
        root = etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True))
    except (zipfile.BadZipFile, KeyError, TypeError):
        raise ScenarioFileError("not a KMZ archive with a .kml file in it", label) from None
    except etree.XMLSyntaxError as exc:
        raise ScenarioFileError(f"not valid XML: {exc.msg}", label) from None
    qname = etree.QName(root)
    if qname.localname != "kml":
        raise ScenarioFileError(f"not a KML document (root element <{qname.localname}>)", label)
    ns = f"{{{qname.namespace}}}" if qname.namespace else _KML_NS
    for el in root.iter() if not qname.namespace else ():  # fastkml needs namespaced tags
        if isinstance(el.tag, str) and not el.tag.startswith("{"):
            el.tag = _KML_NS + el.tag
    try:
        spaces = {**config.NAME_SPACES, "kml": ns}
        doc = kml.KML.class_from_element(ns=ns, name_spaces=spaces, strict=True, element=root)
    except Exception as exc:  # fastkml raises several types for malformed content
        raise ScenarioFileError(f"invalid KML: {str(exc).splitlines()[0]}", label) from None
    ext: dict[str, str] = {}
    placemarks: list[Any] = []

    def walk(node: Any) -> None:
        for feat in getattr(node, "features", None) or []:
            if hasattr(feat, "features"):  # Document or Folder: settings in ExtendedData
                ext.update(_ext_data(feat))
                walk(feat)
            elif type(feat).__name__ == "Placemark":
                placemarks.append(feat)

    walk(doc)
    settings: dict[str, Any] = {k: v for k, v in ext.items() if not k.startswith("origin_")}
    numeric = ("lane_width", "wp_spacing", "altitude", "overlap")
    settings.update({k: _maybe_float(ext[k]) for k in numeric if k in ext})
    for key in ("vehicle", "camera"):  # objects as JSON text
        if ext.get(key, "").startswith("{"):
            try:
                settings[key] = json.loads(ext[key])
            except json.JSONDecodeError as exc:
                msg = f"{key} is not valid JSON: {exc.msg}"
                raise PlanningError(msg, f"ExtendedData.{key}") from None
    if origin := {k[7:]: _maybe_float(v) for k, v in ext.items() if k.startswith("origin_")}:
        settings["origin"] = origin
    out = _Raw(_settings(settings, "ExtendedData."), [], [])
    out.hint = "add a Point Placemark named uav... (or with ExtendedData role=uav)"
    for i, pm in enumerate(placemarks):
        data_ = _ext_data(pm)
        name = (pm.name or "").strip() or pm.id or None
        geom = pm.geometry.__geo_interface__ if pm.geometry is not None else None
        is_uav = data_.get("role", "").lower() == "uav" or (name or "").lower().startswith("uav")
        feat = {"properties": {**data_, "id": name}, "geometry": geom}
        _add_feature(out, feat, f"Placemark[{i}]", i, is_uav=is_uav)
    if not out.regions:
        raise PlanningError("no regions found; add Placemarks with Polygons", "kml")
    return out


def _ext_data(feat: Any) -> dict[str, str]:
    """ExtendedData ``<Data name=..><value>`` and ``<SchemaData><SimpleData>`` as a dict."""
    out: dict[str, str] = {}
    for el in getattr(feat.extended_data, "elements", None) or []:
        for item in [el, *(getattr(el, "data", None) or [])]:
            if getattr(item, "name", None) and getattr(item, "value", None) is not None:
                out[str(item.name).strip()] = str(item.value).strip()
    return out


def _read(source: str | Path | bytes, fmt: str | None) -> tuple[bytes, str, str]:
    """(content, label for errors, format: ``fmt``, else by extension, else by content)."""
    if fmt is not None and fmt.strip().lower().lstrip(".") not in FORMATS:
        raise PlanningError(f"unknown format {fmt!r}; use one of {', '.join(FORMATS)}", "format")
    ext = ""
    if isinstance(source, bytes):
        data, label = source, "scenario"
    elif isinstance(source, str) and source.lstrip()[:1] in ("{", "[", "<"):
        data, label = source.encode("utf-8"), "scenario"
    else:
        path = Path(source)
        label, ext = str(path), path.suffix.lower().lstrip(".")
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ScenarioFileError(f"cannot read the file: {exc.strerror or exc}", label) from None
    if fmt is not None:
        return data, label, fmt.strip().lower().lstrip(".")
    if ext in FORMATS:
        return data, label, ext
    if data[:4] == b"PK\x03\x04":
        return data, label, "kmz"
    head = data.lstrip(b"\xef\xbb\xbf \t\r\n")[:1]
    return data, label, "kml" if head == b"<" else "json"


def _parse_json(data: bytes, label: str) -> dict[str, Any]:
    try:
        raw = json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise ScenarioFileError("not UTF-8 text; save the file as UTF-8 JSON", label) from None
    except json.JSONDecodeError as exc:
        msg = f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        raise ScenarioFileError(msg, label) from None
    if not isinstance(raw, dict):
        msg = "expected a JSON object (a scenario or a GeoJSON FeatureCollection)"
        raise ScenarioFileError(msg, label)
    return raw


def _settings(raw: dict[str, Any], prefix: str, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """lane_width, origin and options (nested or flat) of ``raw``. Unknown keys are tolerated
    (metadata) unless they look like a misspelt known key."""
    for key in raw:
        if key not in (*SETTING_KEYS, *extra) and suggest(key, SETTING_KEYS, cutoff=0.8):
            raise PlanningError(
                f"unknown key {key!r}{suggest(key, SETTING_KEYS)}", f"{prefix}{key}"
            )
    out = {k: raw[k] for k in SETTING_KEYS if k in raw and k != "options"}
    nested = raw.get("options")
    if nested is not None:
        if not isinstance(nested, dict):
            raise PlanningError("options must be an object", f"{prefix}options")
        for key, value in nested.items():
            if key in out and out[key] != value:
                msg = f"{key} given twice, as {out[key]!r} and {value!r}"
                raise PlanningError(msg, f"{prefix}options.{key}")
        out["options"] = nested
    return out


def _list(value: Any, field: str) -> list[Any]:
    if not isinstance(value, list | tuple):
        raise PlanningError(f"expected a list of coordinates, got {value!r:.40}", field)
    return list(value)


def _maybe_float(text: Any) -> Any:
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


# --- bundled plants ------------------------------------------------------------------------


@dataclass(frozen=True)
class PlantInfo:
    """A bundled plant: 1-based index, OSM name, bbox centre (degrees WGS84), array area (m²)."""

    index: int
    name: str
    n_regions: int
    lat: float
    lon: float
    area_m2: float


def list_plants() -> list[PlantInfo]:
    """The 7 real UK plants of ``gcs/data/pv_plants.geojson`` (OSM, ODbL), in file order."""
    out = []
    for i, (name, feats) in enumerate(_plants().items(), start=1):
        sc = plant_scenario(name, n_uavs=1, lane_width=10.0)
        area = sum(r.shape.area for r in sc.regions)
        out.append(PlantInfo(i, name, len(feats), sc.origin.lat, sc.origin.lon, area))  # type: ignore[union-attr]
    return out


def plant_name(name_or_index: str | int) -> str:
    """The full name of the bundled plant named by a 1-based index or a case-insensitive part
    of its name (PlanningError listing the plants unless exactly one matches)."""
    names = list(_plants())
    key = str(name_or_index).strip()
    norm = re.sub(r"[^a-z0-9]", "", key.lower())
    hits = [n for n in names if norm and norm in re.sub(r"[^a-z0-9]", "", n.lower())]
    if key.isdigit():
        hits = [names[int(key) - 1]] if 1 <= int(key) <= len(names) else []
    if len(hits) != 1:
        listing = "; ".join(f"{i} {n}" for i, n in enumerate(names, start=1))
        raise PlanningError(f"{key!r} names no single plant; use one of: {listing}", "plant")
    return hits[0]


def plant_scenario(
    name_or_index: str | int,
    n_uavs: int = DEFAULT_PLANT_UAVS,
    lane_width: float | None = None,
    options: dict | None = None,
    *,
    start_spacing: float = 2.0,
    start_offset: float = 10.0,
    camera: Any = None,
    altitude: float | None = None,
    overlap: Any = None,
) -> Scenario:
    """A scenario over one bundled plant (1-based index, or a case-insensitive part of its name).

    Regions are the plant's arrays, ids ``"1"``..``"n"`` as in the data; the origin is the centre
    of their bounding box. The UAVs (uav1..uavN) start side by side as in the paper, on a launch
    line ``start_offset`` m south of the bounding box, from its south-west corner eastwards,
    ``start_spacing`` m apart. ``lane_width`` defaults to :data:`DEFAULT_LANE_WIDTH`; with
    ``camera`` (and ``altitude``, ``overlap``) it comes from the camera as in
    :func:`load_scenario`.
    """
    name = plant_name(name_or_index)
    if isinstance(n_uavs, bool) or not isinstance(n_uavs, int) or n_uavs < 1:
        raise PlanningError(f"need a whole number of UAVs >= 1, got {n_uavs!r}", "n_uavs")
    spacing, offset = number(start_spacing, "start_spacing"), number(start_offset, "start_offset")
    feats = _plants()[name]
    rings = [f["geometry"]["coordinates"][0] for f in feats]
    origin = bbox_origin(*zip(*(p for r in rings for p in r), strict=True))
    frame = LocalFrame(origin)
    regions = [
        {"id": f["properties"]["region"], "polygon": frame.points_to_local(r).tolist()}
        for f, r in zip(feats, rings, strict=True)
    ]
    x0 = min(p[0] for r in regions for p in r["polygon"])
    y0 = min(p[1] for r in regions for p in r["polygon"]) - offset
    uavs = [{"id": f"uav{k + 1}", "start": [x0 + k * spacing, y0]} for k in range(n_uavs)]
    settings = {
        "camera": camera,
        "altitude": altitude,
        "overlap": overlap,
        "lane_width": lane_width,
    }
    member = _camera(settings)
    lw = DEFAULT_LANE_WIDTH if settings["lane_width"] is None else settings["lane_width"]
    return build_scenario(lw, uavs, regions, origin, options, member)


@lru_cache(maxsize=1)
def _plants() -> dict[str, list[dict[str, Any]]]:
    text = resources.files("gcs").joinpath("data/pv_plants.geojson").read_text("utf-8")
    out: dict[str, list[dict[str, Any]]] = {}
    for feat in json.loads(text)["features"]:
        out.setdefault(feat["properties"]["plant"], []).append(feat)
    return out
