"""A PV plant's module layout: the as-built module outlines with their identifiers.

The layout is a GeoJSON FeatureCollection (RFC 7946, lon/lat WGS84) whose features with
``properties.role == "module"`` are module Polygons carrying ``region``, ``row``, ``table``
and ``index`` (the emulator's truth file is one; its ``role: "defect"`` features are ignored).
Other features are ignored, so a plan export or the truth itself can be passed as is.

:class:`PlantLayout` holds the modules in a local ENU frame (metres, x east, y north, one
tangent plane around the modules) with a spatial index: which module holds a ground point,
and a raster of "module / not module" over any window, which
:mod:`gcs.payload.register` correlates with what each image saw.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from PIL import Image, ImageDraw
from shapely.geometry import Polygon

from gcs.errors import GCSError
from gcs.geo import LocalFrame

__all__ = ["KEYS", "LayoutError", "PlantLayout", "module_id", "parse_layout"]

KEYS = ("region", "row", "table", "index")
MAX_MODULES = 2_000_000


class LayoutError(GCSError, ValueError):
    """A layout that is not a FeatureCollection of module polygons with their identifiers."""

    http_status = 422
    exit_code = 2


def module_id(props: Mapping[str, Any]) -> dict[str, Any]:
    """``{"region", "row", "table", "index"}`` of a module's properties (the keys' order)."""
    return {k: props.get(k) for k in KEYS}


@dataclass
class PlantLayout:
    """Modules of one plant. ``polys``: shapely Polygons in ``frame`` metres; ``ids``: their
    ``{"region", "row", "table", "index"}``; ``rings``: their lon/lat exterior rings;
    ``source``: "layout" (given as built) or "inferred" (from the images)."""

    frame: LocalFrame
    polys: list[Polygon]
    ids: list[dict[str, Any]]
    rings: list[list[list[float]]]
    source: str = "layout"

    def __post_init__(self) -> None:
        self.tree = shapely.STRtree(self.polys)
        self._coords = [np.asarray(p.exterior.coords)[:-1] for p in self.polys]
        b = np.array([p.bounds for p in self.polys])
        self.bounds = (float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()),
                       float(b[:, 3].max()))  # fmt: skip
        self.module_m2 = float(np.median([p.area for p in self.polys]))

    def __len__(self) -> int:
        return len(self.polys)

    def module_at(self, x: float, y: float, max_dist_m: float = 0.0) -> int | None:
        """The module holding local point (x, y) m, else the nearest within ``max_dist_m``."""
        pt = shapely.Point(float(x), float(y))
        hit = self.tree.query(pt, predicate="intersects")
        if len(hit):
            return int(hit[0])
        if max_dist_m <= 0:
            return None
        near = self.tree.query_nearest(pt, max_distance=max_dist_m)
        return int(near[0]) if len(near) else None

    def raster(self, x0: float, y0: float, nx: int, ny: int, res: float) -> np.ndarray:
        """(ny, nx) float32 of the window whose cell (i, j) centre is (x0 + (j + .5) res,
        y0 + (i + .5) res): +1 on a module, -1 off.

        Pillow fills the pixels a polygon's edges pass through, as if it floored the vertex
        coordinates (a box from 1.2 to 5.2 fills pixels 1..5): the vertices are given with the
        cells' corners at integers, so that the filled cells' centroid is the module's (their
        area is ~5 % larger). With the centres at integers (vertices - 0.5 cell) every module
        came out half a cell south-west, and every registration moved its image by as much
        (-0.025 m east and north at 0.05 m: the median correction of a flight with true GPS)."""
        win = shapely.box(x0, y0, x0 + nx * res, y0 + ny * res)
        im = Image.new("L", (nx, ny), 0)
        draw = ImageDraw.Draw(im)
        for k in self.tree.query(win):
            c = self._coords[int(k)]
            pts = [((px - x0) / res, (py - y0) / res) for px, py in c]
            draw.polygon(pts, fill=1)
        return np.asarray(im, dtype=np.float32) * 2.0 - 1.0

    def outline(self, k: int) -> list[list[float]]:
        """The module's closed lon/lat ring."""
        return self.rings[k]

    def feature(self, k: int, **extra: Any) -> dict[str, Any]:
        """The module as a GeoJSON Feature (``role: "module"``)."""
        return {
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [self.rings[k]]},
            "properties": {"role": "module", **self.ids[k], **extra},
        }

    def to_geojson(self) -> dict[str, Any]:
        """The layout as the FeatureCollection :func:`parse_layout` reads."""
        return {
            "type": "FeatureCollection",
            "properties": {"source": self.source, "modules": len(self)},
            "features": [self.feature(k) for k in range(len(self))],
        }


def _ring(geom: Any, n: int) -> list[list[float]]:
    if not isinstance(geom, Mapping) or geom.get("type") != "Polygon":
        raise LayoutError(f"layout: module feature {n} is not a Polygon")
    try:
        ring = [[float(p[0]), float(p[1])] for p in geom["coordinates"][0]]
    except (KeyError, IndexError, TypeError, ValueError):
        raise LayoutError(f"layout: module feature {n} has no [lon, lat] ring") from None
    if len(ring) < 4 or not all(math.isfinite(v) for p in ring for v in p):
        raise LayoutError(f"layout: module feature {n} needs a closed ring of >= 4 points")
    if not all(-180 <= p[0] <= 180 and -90 <= p[1] <= 90 for p in ring):
        raise LayoutError(f"layout: module feature {n} is not lon/lat degrees (RFC 7946)")
    return ring


def parse_layout(doc: Any, source: str = "layout") -> PlantLayout:
    """The modules of a layout FeatureCollection; :class:`LayoutError` naming what is wrong."""
    if isinstance(doc, PlantLayout):
        return doc
    if not isinstance(doc, Mapping) or doc.get("type") != "FeatureCollection":
        raise LayoutError("layout must be a GeoJSON FeatureCollection of module polygons")
    feats = doc.get("features")
    if not isinstance(feats, list):
        raise LayoutError("layout: 'features' must be a list")
    rings, ids = [], []
    for n, f in enumerate(feats):
        props = (f.get("properties") or {}) if isinstance(f, Mapping) else {}
        if not isinstance(props, Mapping) or props.get("role") != "module":
            continue
        missing = [k for k in KEYS if props.get(k) is None]
        if missing:
            raise LayoutError(f"layout: module feature {n} has no {', '.join(missing)}")
        for k in ("row", "table", "index"):
            if isinstance(props[k], bool) or not isinstance(props[k], int | str):
                raise LayoutError(f"layout: module feature {n}: {k} must be a number or name")
        rings.append(_ring(f.get("geometry"), n))
        ids.append(module_id(props))
        if len(rings) > MAX_MODULES:
            raise LayoutError(f"layout: more than {MAX_MODULES} modules")
    if not rings:
        raise LayoutError('layout has no module polygons (features with role: "module")')
    lons = [p[0] for r in rings for p in r]
    lats = [p[1] for r in rings for p in r]
    frame = LocalFrame.around(lons, lats)
    flat = frame.points_to_local([p for r in rings for p in r])
    polys, at = [], 0
    for r in rings:
        poly = Polygon(flat[at : at + len(r)])
        at += len(r)
        if not poly.is_valid or poly.area <= 0:
            poly = poly.buffer(0)
        if poly.geom_type != "Polygon" or poly.is_empty:
            raise LayoutError(f"layout: module {ids[len(polys)]} is not a simple polygon")
        polys.append(poly)
    return PlantLayout(frame, polys, ids, rings, source)
