"""Plant regions in, ground truth out: GeoJSON (RFC 7946, lon/lat WGS84) on both sides.

Regions come from a FeatureCollection: every Polygon (or each part of a MultiPolygon) that is
not a plan's path or start (`role` absent or "region"), e.g. the GCS's bundled
`gcs/data/pv_plants.geojson` (filtered by `properties.plant`) or a plan exported by
`gcs plan --export`. The plant frame is a local ENU tangent plane at the mean of the regions'
vertices. The truth file is the FeatureCollection of section 4 of docs/CONTRACTS.md.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from sim_vehicle.camera.truth import PlantTruth
from sim_vehicle.geo import LocalFrame

BUNDLED = "data/pv_plants.geojson"  # inside the gcs package (read as a file, never imported)


def bundled_plants() -> Path | None:
    """The GCS's bundled plant file, if the gcs package is installed next to us."""
    spec = importlib.util.find_spec("gcs")
    if spec is None or not spec.submodule_search_locations:
        return None
    p = Path(next(iter(spec.submodule_search_locations))) / BUNDLED
    return p if p.is_file() else None


def load_regions(source: str, plant_name: str | None = None) -> list[tuple[int, list]]:
    """(region number, exterior ring [(lon, lat), ...]) pairs; ValueError with the reason.

    `source` is a GeoJSON file, or a plant name of the bundled file.
    """
    path = Path(source)
    if not path.is_file():
        bundled = bundled_plants()
        if bundled is None or path.suffix.lower() in (".json", ".geojson"):
            raise ValueError(f"--plant: no such file {source!r}")
        path, plant_name = bundled, plant_name or source
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"--plant: cannot read {path}: {e}") from None
    feats = doc.get("features") if isinstance(doc, dict) else None
    if not isinstance(feats, list):
        raise ValueError(f"--plant: {path} is not a GeoJSON FeatureCollection")
    out, names = [], set()
    for n, f in enumerate(feats):
        geom = f.get("geometry") if isinstance(f, dict) else None
        props = (f.get("properties") or {}) if isinstance(f, dict) else {}
        if not isinstance(geom, dict) or geom.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        if props.get("role", "region") != "region":
            continue
        if "plant" in props:
            names.add(str(props["plant"]))
        if plant_name is not None and str(props.get("plant")) != plant_name:
            continue
        polys = geom["coordinates"] if geom["type"] == "MultiPolygon" else [geom["coordinates"]]
        number = props.get("region", props.get("id", n + 1))
        for rings in polys:
            ring = [(float(p[0]), float(p[1])) for p in rings[0]]
            if len(ring) >= 4:
                out.append((number, ring))
    if not out:
        if plant_name is not None:
            known = ", ".join(sorted(names)) or "none"
            raise ValueError(f"--plant-name: no regions of plant {plant_name!r} (plants: {known})")
        raise ValueError(f"--plant: {path} holds no region polygons")
    return out


def plant_frame(regions: list[tuple[int, list]], alt0: float) -> LocalFrame:
    pts = np.array([p for _, ring in regions for p in ring])
    return LocalFrame(float(pts[:, 1].mean()), float(pts[:, 0].mean()), alt0)


def regions_local(regions: list[tuple[int, list]], frame: LocalFrame) -> list[tuple[int, Polygon]]:
    """Regions as plant-frame ENU polygons (invalid rings repaired with buffer(0))."""
    out = []
    for number, ring in regions:
        poly = Polygon([frame.to_local(lat, lon)[:2] for lon, lat in ring])
        if not poly.is_valid:
            poly = poly.buffer(0)
        if poly.geom_type == "MultiPolygon":
            out.extend((number, p) for p in poly.geoms)
        elif not poly.is_empty:
            out.append((number, poly))
    return out


def _lonlat(frame: LocalFrame, xy: np.ndarray) -> list[list[float]]:
    ring = [[round(v, 8) for v in frame.to_global(float(x), float(y))[1::-1]] for x, y in xy]
    return [*ring, ring[0]]


def truth_geojson(truth: PlantTruth, frame: LocalFrame) -> dict:
    """Modules (`role: module`) and defects (`role: defect`) as a FeatureCollection."""
    rects = truth.module_rects()
    temps = truth.module_temp_k(with_defects=False)
    rows = truth.module_row(np.arange(truth.n_modules))
    feats = []
    for m in range(truth.n_modules):
        g = truth.regions[truth.m_region[m]]
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [_lonlat(frame, rects[m])]},
                "properties": {
                    "role": "module", "index": m, "row": int(rows[m]), "region": g.number,
                    "table": int(truth.m_t[m]), "temperature_k": round(float(temps[m]), 2),
                },
            }
        )  # fmt: skip
    L, W = truth.layout.module_long, truth.layout.module_short
    for i, d in enumerate(truth.defects):
        ab = d.outline_ab()
        if d.kind == "soiling":  # clip the patch to its module
            clipped = shapely.intersection(Polygon(ab), box(0, 0, L, W))
            ab = np.asarray(clipped.exterior.coords)[:-1]
        xy = truth.ab_to_plant(d.module, ab)
        c = Polygon(xy).centroid
        lat, lon, _ = frame.to_global(c.x, c.y)
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [round(lon, 8), round(lat, 8)]},
                "properties": {
                    "role": "defect", "index": i, "kind": d.kind, "delta_t_k": d.delta_t_k,
                    "module": d.module, "area_m2": round(Polygon(xy).area, 4),
                    "polygon": {"type": "Polygon", "coordinates": [_lonlat(frame, xy)]},
                },
            }
        )  # fmt: skip
    return {
        "type": "FeatureCollection",
        "properties": {
            "seed": truth.seed, "modules": truth.n_modules, "defects": len(truth.defects),
            "frame": {"lat": frame.lat0, "lon": frame.lon0, "alt": frame.alt0},
            "module_m": [L, W], "units": "kelvin",
        },
        "features": feats,
    }  # fmt: skip
