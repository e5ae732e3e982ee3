"""WGS84 (degrees, lon/lat order as in GeoJSON) <-> local ENU metres around a plant origin.

The local frame is the azimuthal equidistant projection ``+proj=aeqd +lat_0 +lon_0
+datum=WGS84`` centred on the origin: x east, y north, metres; distances and bearings from the
origin are exact, and over a plant (a few km) the scale error elsewhere is below 1e-6, so
planning lengths are true lengths. Heights are not projected: altitude stays "metres above the
origin/home" throughout.

One origin per plant. When an input gives none, :func:`bbox_origin` takes the centre of the
input's lon/lat bounding box.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import lru_cache
from typing import Any

import numpy as np
from pyproj import CRS, Transformer

from gcs.errors import PlanningError
from gcs.planning.types import Origin

__all__ = [
    "LocalFrame",
    "bbox_origin",
    "check_lonlat",
    "to_local",
    "to_wgs84",
]


class LocalFrame:
    """The local ENU frame of one origin. Methods are vectorised: scalars in -> floats out,
    array-likes in -> numpy arrays out (same shape)."""

    def __init__(self, origin: Origin):
        check_lonlat(origin.lon, origin.lat, field="origin")
        self.origin = origin
        self._fwd, self._inv = _transformers(float(origin.lat), float(origin.lon))

    @classmethod
    def around(cls, lons: Any, lats: Any, alt: float = 0.0) -> LocalFrame:
        """A frame centred on the bounding box of the given WGS84 points."""
        return cls(bbox_origin(lons, lats, alt))

    def to_local(self, lon: Any, lat: Any, field: str | None = None) -> tuple[Any, Any]:
        """WGS84 degrees -> (x east, y north) metres. Out-of-range input -> PlanningError."""
        check_lonlat(lon, lat, field)
        x, y = self._fwd.transform(lon, lat)
        return _out(x, lon), _out(y, lat)

    def to_wgs84(self, x: Any, y: Any, field: str | None = None) -> tuple[Any, Any]:
        """(x east, y north) metres -> (lon, lat) degrees."""
        xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if not (np.all(np.isfinite(xa)) and np.all(np.isfinite(ya))):
            raise PlanningError("local coordinates must be finite numbers", field)
        lon, lat = self._inv.transform(x, y)
        return _out(lon, x), _out(lat, y)

    def points_to_local(self, lonlats: Iterable[Any], field: str | None = None) -> np.ndarray:
        """``[(lon, lat), ...]`` -> (n, 2) array of (x, y) metres (extra z values ignored)."""
        arr = _pairs(lonlats, field)
        x, y = self.to_local(arr[:, 0], arr[:, 1], field)
        return np.column_stack([x, y])

    def points_to_wgs84(self, xys: Iterable[Any], field: str | None = None) -> np.ndarray:
        """``[(x, y), ...]`` metres -> (n, 2) array of (lon, lat) degrees."""
        arr = _pairs(xys, field)
        lon, lat = self.to_wgs84(arr[:, 0], arr[:, 1], field)
        return np.column_stack([lon, lat])

    def __repr__(self) -> str:
        return f"LocalFrame(lat={self.origin.lat!r}, lon={self.origin.lon!r})"


def to_local(lon: Any, lat: Any, origin: Origin) -> tuple[Any, Any]:
    """WGS84 degrees -> local (x, y) metres around ``origin`` (see :class:`LocalFrame`)."""
    return LocalFrame(origin).to_local(lon, lat)


def to_wgs84(x: Any, y: Any, origin: Origin) -> tuple[Any, Any]:
    """Local (x, y) metres around ``origin`` -> WGS84 (lon, lat) degrees."""
    return LocalFrame(origin).to_wgs84(x, y)


def check_lonlat(lon: Any, lat: Any, field: str | None = None) -> None:
    """PlanningError unless every lon is in [-180, 180] and every lat in [-90, 90] (finite)."""
    try:
        lo = np.asarray(lon, dtype=float)
        la = np.asarray(lat, dtype=float)
    except (TypeError, ValueError):
        raise PlanningError("coordinates must be numbers (lon, lat in degrees)", field) from None
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(la))):
        raise PlanningError("coordinates must be finite numbers (NaN or inf found)", field)
    bad_lat = np.abs(la) > 90.0
    if np.any(bad_lat):
        value = float(np.ravel(la)[np.argmax(np.ravel(bad_lat))])
        raise PlanningError(
            f"latitude {value:g} is outside [-90, 90]; GeoJSON and KML order is lon, lat", field
        )
    bad_lon = np.abs(lo) > 180.0
    if np.any(bad_lon):
        value = float(np.ravel(lo)[np.argmax(np.ravel(bad_lon))])
        raise PlanningError(f"longitude {value:g} is outside [-180, 180]", field)


def bbox_origin(lons: Any, lats: Any, alt: float = 0.0) -> Origin:
    """The centre of the lon/lat bounding box of the points (handles the antimeridian)."""
    lo = np.asarray(lons, dtype=float).ravel()
    la = np.asarray(lats, dtype=float).ravel()
    if lo.size == 0:
        raise PlanningError("no coordinates to centre a local frame on", "origin")
    check_lonlat(lo, la)
    if lo.max() - lo.min() > 180.0:  # a plant across the antimeridian: centre in [0, 360)
        lo = np.mod(lo, 360.0)
    lon = 0.5 * (lo.min() + lo.max())
    lon = (lon + 180.0) % 360.0 - 180.0
    lat = 0.5 * (la.min() + la.max())
    return Origin(lat=float(lat), lon=float(lon), alt=float(alt))


@lru_cache(maxsize=64)
def _transformers(lat: float, lon: float) -> tuple[Transformer, Transformer]:
    crs = CRS.from_proj4(f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +datum=WGS84 +units=m +no_defs")
    fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    inv = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    return fwd, inv


def _pairs(points: Iterable[Any], field: str | None) -> np.ndarray:
    try:
        rows = [tuple(p)[:2] for p in points]
        arr = np.asarray(rows, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        raise PlanningError("expected a list of coordinate pairs", field) from None
    return arr


def _out(value: Any, like: Any) -> Any:
    """Return a float for scalar input, an array otherwise."""
    if np.ndim(like) == 0:
        return float(np.asarray(value))
    return np.asarray(value, dtype=float)
