"""Image pixels <-> ground points, for the camera convention of docs/CONTRACTS.md section 4.

Frames and units:

* Attitude ``q = (w, x, y, z)``: the camera frame in the local NED world frame (MAVLink gimbal
  convention). ``q = (1, 0, 0, 0)`` looks forward (north), level. Camera frame FRD, x the
  optical axis. Nadir at heading psi is ``quaternion_from_euler(0, -pi/2, psi)``.
* Pixel ``(u, v)``: u to the right, v down, origin at the top-left corner of the top-left
  pixel (its centre is (0.5, 0.5)); principal point ``(W/2, H/2)``. Its ray in the camera frame
  is ``(1, (u - cx) / f_px, (v - cy) / f_px)``, in NED ``R(q) @ d_cam``.
* Ground: flat, at the home altitude; the camera is ``rel_alt`` metres above it.
* Geodesy: ground offsets (north, east) in metres from the point below the camera are laid
  out on the WGS84 ellipsoid as the azimuthal equidistant frame centred on the camera does
  (geodesic of that azimuth and length), or in a given ``frame`` (:class:`gcs.geo.LocalFrame`,
  e.g. the plan's; corrected for its grid convergence). ENU x = NED east, ENU y = NED north.

Angles in radians unless a name ends in ``_deg``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pyproj import Geod

from gcs.errors import GCSError
from gcs.geo import LocalFrame, check_lonlat
from gcs.planning.camera import Camera

__all__ = [
    "GeorefError",
    "euler_from_quaternion",
    "footprint",
    "ground_offsets",
    "ground_to_pixel",
    "nadir_quaternion",
    "pixel_rays",
    "pixel_to_ground",
    "quaternion_from_euler",
    "quaternion_multiply",
    "rotation_matrix",
]

_GEOD = Geod(ellps="WGS84")
MIN_DOWN = 1e-9  # a ray whose (unit) down component is below this never meets the ground


class GeorefError(GCSError, ValueError):
    """A pose or pixel that cannot be put on the ground (bad quaternion, ray above the horizon,
    camera not above the ground)."""

    http_status = 422
    exit_code = 2


# --- quaternions (w, x, y, z; body/camera -> NED) ------------------------------------------


def quaternion_from_euler(
    roll: float, pitch: float, yaw: float
) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the ZYX (yaw, then pitch, then roll) Euler angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quaternion(q: Any) -> tuple[float, float, float]:
    """(roll, pitch, yaw) ZYX of ``q``; yaw in (-pi, pi]. At pitch +-90 deg roll and yaw are
    not separable: the split returned is the one with roll = 0."""
    w, x, y, z = _unit(q)
    sin_p = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sin_p)
    if abs(sin_p) > 1.0 - 1e-9:  # gimbal lock: yaw - sign * roll is what is defined
        r = rotation_matrix((w, x, y, z))
        yaw = math.atan2(-r[0, 1], r[1, 1])  # R = Rz(yaw) Ry(+-90): column y = (-sin, cos, 0)
        return 0.0, pitch, yaw
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def nadir_quaternion(heading_deg: float) -> tuple[float, float, float, float]:
    """The camera looking straight down with the image top towards ``heading_deg`` (from north,
    clockwise)."""
    return quaternion_from_euler(0.0, -math.pi / 2, math.radians(heading_deg))


def quaternion_multiply(a: Any, b: Any) -> tuple[float, float, float, float]:
    """Hamilton product ``a * b`` (w, x, y, z): rotation ``b`` first, then ``a``; e.g. the
    vehicle's attitude times the gimbal's attitude in the vehicle frame gives the camera's."""
    aw, ax, ay, az = _unit(a)
    bw, bx, by, bz = _unit(b)
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def rotation_matrix(q: Any) -> np.ndarray:
    """3x3 matrix taking camera-frame (FRD) vectors to NED. ``q`` is normalised first."""
    w, x, y, z = _unit(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


# --- projection ----------------------------------------------------------------------------


def pixel_rays(camera: Camera, q: Any, u: Any, v: Any) -> np.ndarray:
    """NED rays of pixels ``(u, v)`` (arrays broadcast together): shape ``(..., 3)``, the
    camera-frame ray ``(1, (u - cx)/f, (v - cy)/f)`` rotated, not normalised."""
    ua, va = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
    f = camera.focal_px
    d_cam = np.stack(
        [np.ones_like(ua), (ua - camera.width_px / 2) / f, (va - camera.height_px / 2) / f],
        axis=-1,
    )
    return d_cam @ rotation_matrix(q).T


def ground_offsets(
    camera: Camera, q: Any, rel_alt: float, u: Any, v: Any, max_range: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(north, east) metres from the point below the camera to where pixels ``(u, v)`` meet
    the ground. A ray that misses the ground raises :class:`GeorefError`, unless ``max_range``
    (metres, horizontal) is given: then rays that miss it or meet it farther away are cut to
    that distance along their azimuth."""
    h = _height(rel_alt)
    d = pixel_rays(camera, q, u, v)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    down = d[..., 2]
    horiz = np.hypot(d[..., 0], d[..., 1])
    if max_range is None:
        if np.any(down <= MIN_DOWN):
            bad = int(np.count_nonzero(down <= MIN_DOWN))
            pitch = math.degrees(euler_from_quaternion(q)[1])
            raise GeorefError(
                f"{bad} pixel ray(s) point at or above the horizon (camera pitch {pitch:.1f} deg)"
                ": they never meet the ground; pass max_range to clip them"
            )
        t = h / down
        return t * d[..., 0], t * d[..., 1]
    if not (isinstance(max_range, int | float) and math.isfinite(max_range) and max_range > 0):
        raise GeorefError(f"max_range must be > 0 m, got {max_range!r}")
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.where(down > MIN_DOWN, h * horiz / np.maximum(down, MIN_DOWN), np.inf)
        dist = np.minimum(dist, max_range)
        scale = np.where(horiz > 0, dist / np.where(horiz > 0, horiz, 1.0), 0.0)
    return scale * d[..., 0], scale * d[..., 1]


def pixel_to_ground(
    camera: Camera,
    q: Any,
    lat: float,
    lon: float,
    rel_alt: float,
    u: Any,
    v: Any,
    *,
    frame: LocalFrame | None = None,
    max_range: float | None = None,
) -> tuple[Any, Any]:
    """WGS84 ``(lat, lon)`` degrees of the ground under pixels ``(u, v)`` of an image taken at
    ``lat, lon`` (degrees), ``rel_alt`` m above the ground, attitude ``q``. Scalars in ->
    floats out, arrays in -> arrays (broadcast shape)."""
    north, east = ground_offsets(camera, q, rel_alt, u, v, max_range)
    glon, glat = _place(frame, lat, lon, east, north)
    if np.ndim(u) == 0 and np.ndim(v) == 0:
        return float(glat), float(glon)
    return np.asarray(glat), np.asarray(glon)


def ground_to_pixel(
    camera: Camera,
    q: Any,
    lat: float,
    lon: float,
    rel_alt: float,
    ground_lat: Any,
    ground_lon: Any,
    *,
    frame: LocalFrame | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel ``(u, v)`` where ground points (degrees) appear; NaN for points behind the camera.
    Points outside ``[0, W] x [0, H]`` are outside the image."""
    h = _height(rel_alt)
    dx, dy = _offsets(frame, lat, lon, ground_lat, ground_lon)
    ned = np.stack([dy, dx, np.full(np.shape(dx), h)], axis=-1)
    d_cam = ned @ rotation_matrix(q)  # R^T applied to each row
    with np.errstate(divide="ignore", invalid="ignore"):
        front = d_cam[..., 0] > 1e-12
        f = camera.focal_px
        u = np.where(front, camera.width_px / 2 + f * d_cam[..., 1] / d_cam[..., 0], np.nan)
        v = np.where(front, camera.height_px / 2 + f * d_cam[..., 2] / d_cam[..., 0], np.nan)
    return u, v


def footprint(
    camera: Camera,
    q: Any,
    lat: float,
    lon: float,
    rel_alt: float,
    *,
    edge_samples: int = 0,
    frame: LocalFrame | None = None,
    max_range: float | None = None,
) -> list[tuple[float, float]]:
    """The ground outline of the image: a closed, counter-clockwise ring of ``(lon, lat)``
    degrees through the 4 image corners, with ``edge_samples`` more points along each edge
    (for a tilted camera near the horizon a straight edge stays straight on flat ground, so
    they are only needed with ``max_range`` clipping)."""
    if isinstance(edge_samples, bool) or not isinstance(edge_samples, int) or edge_samples < 0:
        raise GeorefError(f"edge_samples must be a whole number >= 0, got {edge_samples!r}")
    w, hgt = camera.width_px, camera.height_px
    corners = np.array([[0.0, 0.0], [w, 0.0], [w, hgt], [0.0, hgt]])
    pts = []
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        for t in np.arange(edge_samples + 1) / (edge_samples + 1):
            pts.append(a + t * (b - a))
    uv = np.asarray(pts)
    north, east = ground_offsets(camera, q, rel_alt, uv[:, 0], uv[:, 1], max_range)
    if _signed_area(east, north) < 0:
        east, north = east[::-1], north[::-1]
    glon, glat = _place(frame, lat, lon, east, north)
    ring = [(float(a), float(b)) for a, b in zip(glon, glat, strict=True)]
    return [*ring, ring[0]]


# --- helpers -------------------------------------------------------------------------------


def _unit(q: Any) -> tuple[float, float, float, float]:
    try:
        arr = np.asarray(q, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise GeorefError(f"a quaternion is 4 numbers [w, x, y, z], got {q!r:.60}") from None
    if arr.size != 4 or not np.all(np.isfinite(arr)):
        raise GeorefError(f"a quaternion is 4 finite numbers [w, x, y, z], got {q!r:.60}")
    n = float(np.linalg.norm(arr))
    if n < 1e-6:
        raise GeorefError("the quaternion is zero; the camera attitude is unknown")
    w, x, y, z = (arr / n).tolist()
    return w, x, y, z


def _check_position(lon: Any, lat: Any) -> None:
    """:func:`gcs.geo.check_lonlat` of a camera position; a plain pair of numbers in range is
    told in a few comparisons (the general check's numpy calls were a tenth of the image's
    georeferencing)."""
    if not (
        isinstance(lon, int | float)
        and isinstance(lat, int | float)
        and -180.0 <= lon <= 180.0
        and -90.0 <= lat <= 90.0
    ):
        check_lonlat(lon, lat, "position")  # NaN and every other case: its own error


def _signed_area(x: np.ndarray, y: np.ndarray) -> float:
    """Shoelace area of the ring of points (x, y) (m²): > 0 counter-clockwise (as
    :func:`gcs.planning.geometry.signed_area`, in plain floats for a footprint's few points)."""
    xs, ys = x.tolist(), y.tolist()
    return 0.5 * sum(xs[i - 1] * ys[i] - xs[i] * ys[i - 1] for i in range(len(xs)))


def _height(rel_alt: Any) -> float:
    try:
        h = float(rel_alt)
    except (TypeError, ValueError):
        raise GeorefError(
            f"relative altitude must be a number of metres, got {rel_alt!r}"
        ) from None
    if not math.isfinite(h) or h <= 0:
        raise GeorefError(
            f"the camera is {h:g} m above home: it must be above the ground to map its pixels"
        )
    return h


def _jacobian(frame: LocalFrame, lat: float, lon: float) -> tuple[float, float, np.ndarray]:
    """The camera's (x, y) in ``frame`` and the 2x2 map from true (east, north) metres at the
    camera to the frame's metres: off its centre the projection's grid north turns away from
    true north (meridian convergence, ~1e-4 rad per km at 50 deg latitude), which would shift
    a footprint corner by mm to cm."""
    x0, y0 = frame.to_local(float(lon), float(lat))
    step = 1e-4  # degrees: ~11 m, the Jacobian by finite differences
    xe, ye = frame.to_local(float(lon) + step, float(lat))
    xn, yn = frame.to_local(float(lon), float(lat) + step)
    me = _GEOD.inv(lon, lat, lon + step, lat)[2]  # true metres of the steps
    mn = _GEOD.inv(lon, lat, lon, lat + step)[2]
    jac = np.array([[(xe - x0) / me, (xn - x0) / mn], [(ye - y0) / me, (yn - y0) / mn]])
    return x0, y0, jac


def _place(
    frame: LocalFrame | None, lat: float, lon: float, east: Any, north: Any
) -> tuple[Any, Any]:
    """(lon, lat) degrees of ground points ``east, north`` true metres from (lat, lon).
    Without a frame: the WGS84 geodesic of that azimuth and length, which is exactly the
    azimuthal equidistant frame centred on the camera (``gcs.geo.LocalFrame``), without
    building a projection per image."""
    _check_position(lon, lat)
    if frame is None:
        e, n = np.asarray(east, dtype=float), np.asarray(north, dtype=float)
        az = np.degrees(np.arctan2(e, n))
        glon, glat, _ = _GEOD.fwd(np.full(e.shape, float(lon)), np.full(e.shape, float(lat)),
                                  az, np.hypot(e, n))  # fmt: skip
        return np.asarray(glon), np.asarray(glat)
    x0, y0, jac = _jacobian(frame, lat, lon)
    east, north = jac[0, 0] * east + jac[0, 1] * north, jac[1, 0] * east + jac[1, 1] * north
    return frame.to_wgs84(x0 + east, y0 + north)


def _offsets(
    frame: LocalFrame | None, lat: float, lon: float, glat: Any, glon: Any
) -> tuple[np.ndarray, np.ndarray]:
    """True (east, north) metres from (lat, lon) to ground points (degrees)."""
    _check_position(lon, lat)
    ga, go = np.asarray(glat, dtype=float), np.asarray(glon, dtype=float)
    check_lonlat(go, ga, "ground")
    if frame is None:
        az, _, dist = _GEOD.inv(np.full(ga.shape, float(lon)), np.full(ga.shape, float(lat)),
                                go, ga)  # fmt: skip
        az = np.radians(np.asarray(az))
        return np.asarray(dist) * np.sin(az), np.asarray(dist) * np.cos(az)
    x0, y0, jac = _jacobian(frame, lat, lon)
    gx, gy = frame.to_local(go, ga)
    dx, dy = np.asarray(gx) - x0, np.asarray(gy) - y0
    inv = np.linalg.inv(jac)  # frame metres -> true (east, north) at the camera
    return inv[0, 0] * dx + inv[0, 1] * dy, inv[1, 0] * dx + inv[1, 1] * dy
