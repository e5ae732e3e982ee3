"""Algorithm 1 of the paper (PAPER_NOTES §3.1): waypoints -> smoothed, timed reference.

1. Heading saturation (:func:`saturate_heading`): an interior waypoint whose horizontal turn
   ``wrap(atan2(W[i+1] - W[i]) - atan2(W[i] - W[i-1]))`` exceeds 90° is dropped
   ("crntPoint <- nextPoint") and its new neighbours are re-checked, to a fixed point.
   Endpoints are kept; exact right angles (back-and-forth lane changes) are kept.
2. "lineSeries" (:class:`TimedPolyline`): the polyline is time-stamped at constant cruise
   speed, ``t_i = t0 + cumulative length / v``, and interpolated linearly.
3. Reference model, Eq. 5, per axis: ``G_m = omega^2 / (s^2 + 2 zeta omega s + omega^2)``
   (omega = 1.5 rad/s, zeta = 1) driven by the timed polyline gives x_d, dx_d, ddx_d. It is
   sampled on a uniform grid (10 ms) with the exact transition of a piecewise-linear input
   and interpolated linearly in between (error ~1e-5 m).
4. Yaw: heading of the current segment (unwrapped) through a reference model with
   omega = 1 rad/s, or a fixed yaw (``yaw="fixed"``, as in the group's missions).

Frames ENU, SI units. The reference lags the timed polyline by about 2 zeta v / omega
(2.7 m at 2 m/s) along the track; tracking is judged against x_d, coverage against the
polyline (:func:`cross_track_distance`).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence

import numpy as np

from .reference import Reference

TURN_LIMIT = math.pi / 2.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _as_points(points) -> list[tuple[float, float, float]]:
    out = []
    for p in points:
        p = tuple(float(v) for v in p)
        if len(p) == 2:
            p = (p[0], p[1], 0.0)
        if len(p) != 3:
            raise ValueError("waypoints must be (x, y) or (x, y, z)")
        if not out or math.dist(out[-1], p) > 1e-9:
            out.append(p)
    return out


def turn_angle(a, b, c) -> float | None:
    """Signed horizontal turn (rad) at ``b`` going a -> b -> c; None if a leg is vertical."""
    h1x, h1y, h2x, h2y = b[0] - a[0], b[1] - a[1], c[0] - b[0], c[1] - b[1]
    if math.hypot(h1x, h1y) < 1e-9 or math.hypot(h2x, h2y) < 1e-9:
        return None
    return _wrap(math.atan2(h2y, h2x) - math.atan2(h1y, h1x))


def saturate_heading(points, max_turn: float = TURN_LIMIT, tol: float = 1e-6):
    """Drop interior waypoints whose turn exceeds ``max_turn`` (rad), to a fixed point.

    Returns ``(kept, dropped)``: the kept points (3-tuples; 2-D input gets z = 0) and the
    dropped ones in the order they were removed. Consecutive duplicates are merged first.
    """
    pts = _as_points(points)
    dropped = []
    i = 1
    while i < len(pts) - 1:
        turn = turn_angle(pts[i - 1], pts[i], pts[i + 1])
        if turn is not None and abs(turn) > max_turn + tol:
            dropped.append(pts.pop(i))
            i = max(i - 1, 1)
        else:
            i += 1
    return pts, dropped


class TimedPolyline:
    """A polyline flown at constant speed: the paper's "lineSeries" (ENU, m, s)."""

    def __init__(self, points, speed: float, t0: float = 0.0):
        if speed <= 0:
            raise ValueError("speed must be > 0")
        self.points = np.array(_as_points(points), dtype=float)
        if len(self.points) == 0:
            raise ValueError("need at least one waypoint")
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.cumlen = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self.cumlen[-1])
        self.speed, self.t0 = float(speed), float(t0)
        self.stamps = self.t0 + self.cumlen / self.speed
        self.t_end = float(self.stamps[-1])

    def at(self, t) -> np.ndarray:
        """Point(s) on the polyline at time(s) ``t``; clamped to the ends. Shape (..., 3)."""
        t = np.asarray(t, dtype=float)
        if len(self.points) == 1:
            return np.broadcast_to(self.points[0], (*t.shape, 3)).copy()
        return np.stack([np.interp(t, self.stamps, self.points[:, k]) for k in range(3)], -1)


def segment_headings(points: np.ndarray, initial: float | None = None) -> np.ndarray:
    """Unwrapped horizontal heading of each segment (vertical ones inherit the previous)."""
    d = np.diff(points, axis=0)
    out = []
    prev = initial
    for dx, dy, _ in d:
        if math.hypot(dx, dy) < 1e-9:
            h = prev if prev is not None else 0.0
        else:
            h = math.atan2(dy, dx)
            if prev is not None:
                h = prev + _wrap(h - prev)
        out.append(h)
        prev = h
    return np.array(out if out else [initial or 0.0])


def _model_matrices(omega: float, zeta: float, h: float):
    """Exact transition over h of x'' = w^2 (r - x) - 2 zeta w x' with r linear in time."""
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[1, 0], a[1, 1], a[1, 2] = -omega * omega, -2.0 * zeta * omega, omega * omega
    a[2, 3] = 1.0
    from scipy.linalg import expm  # 0.45 s of import: only once a trajectory is shaped

    m = expm(a * h)
    return tuple(m[0, :4]), tuple(m[1, :4])


def reference_model(r: np.ndarray, h: float, omega: float, zeta: float, x0=None, v0=None):
    """Filter samples ``r`` (K, C) taken every ``h`` s through Eq. 5 (linear in between).

    Returns ``(x, v, a)`` arrays of shape (K, C): reference position, rate, acceleration.
    """
    r = np.asarray(r, dtype=float)
    k, ch = r.shape
    (p0, p1, p2, p3), (q0, q1, q2, q3) = _model_matrices(omega, zeta, h)
    rd = np.zeros_like(r)
    rd[:-1] = np.diff(r, axis=0) / h
    xs = np.empty_like(r)
    vs = np.empty_like(r)
    for c in range(ch):
        x = float(r[0, c] if x0 is None else x0[c])
        v = float(0.0 if v0 is None else v0[c])
        rc, rdc = r[:, c].tolist(), rd[:, c].tolist()
        xo, vo = [0.0] * k, [0.0] * k
        for i in range(k):
            xo[i], vo[i] = x, v
            ri, si = rc[i], rdc[i]
            x, v = p0 * x + p1 * v + p2 * ri + p3 * si, q0 * x + q1 * v + q2 * ri + q3 * si
        xs[:, c], vs[:, c] = xo, vo
    acc = omega * omega * (r - xs) - 2.0 * zeta * omega * vs
    return xs, vs, acc


def cross_track_distance(points, polyline, chunk: int = 4096) -> np.ndarray:
    """Distance (m) from each of ``points`` (M, 3) to the nearest segment of ``polyline``."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    w = np.asarray(polyline, dtype=float)
    if len(w) == 1:
        return np.linalg.norm(p - w[0], axis=1)
    a, b = w[:-1], w[1:]
    ab = b - a
    ll = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    out = np.empty(len(p))
    for s in range(0, len(p), chunk):
        q = p[s : s + chunk, None, :]
        u = np.clip(np.einsum("mkj,kj->mk", q - a, ab) / ll, 0.0, 1.0)
        d = q - (a + u[..., None] * ab)
        out[s : s + chunk] = np.sqrt(np.einsum("mkj,mkj->mk", d, d).min(axis=1))
    return out


class TrajectoryFollower:
    """Algorithm 1 for one vehicle: waypoints + cruise speed -> :class:`Reference` stream.

    Args:
        waypoints: polyline, (x, y, z) ENU m; the first point is normally the vehicle's
            current position (Algorithm 1's list starts at p_k).
        speed: cruise speed v (m/s) of the time stamping.
        t0: sim time (s) at which the first waypoint is stamped.
        omega, zeta: Eq. 5 reference model (1.5 rad/s, 1).
        yaw: "heading" (segment heading through a yaw reference model of ``yaw_omega``) or
            "fixed" (``fixed_yaw``, default ``initial_yaw`` or 0).
        initial_yaw: current yaw of the vehicle (rad), start of the yaw model.
        saturate: apply the heading saturation (turns > ``max_turn`` dropped).
        dt_ref: sampling period of the precomputed reference (s).

    ``reference_at(t)`` is stateless (any t, any order); before t0 it gives the start, long
    after the last stamp the settled end point.
    """

    def __init__(
        self,
        waypoints: Sequence,
        speed: float = 2.0,
        t0: float = 0.0,
        *,
        omega: float = 1.5,
        zeta: float = 1.0,
        yaw: str = "heading",
        yaw_omega: float = 1.0,
        initial_yaw: float | None = None,
        fixed_yaw: float | None = None,
        saturate: bool = True,
        max_turn: float = TURN_LIMIT,
        dt_ref: float = 0.01,
    ):
        pts = _as_points(waypoints)
        self.input_waypoints = pts
        self.dropped: list = []
        if saturate:
            pts, self.dropped = saturate_heading(pts, max_turn)
        self.line = TimedPolyline(pts, speed, t0)
        self.waypoints = self.line.points
        self.t0, self.t_end, self.h = float(t0), self.line.t_end, float(dt_ref)
        settle = 12.0 / min(omega, yaw_omega)
        n = math.ceil((self.t_end - self.t0 + settle) / self.h) + 2
        tg = self.t0 + np.arange(n) * self.h
        x, v, a = reference_model(self.line.at(tg), self.h, omega, zeta)
        if yaw == "heading":
            heads = segment_headings(self.waypoints, initial_yaw)
            y0 = heads[0] if initial_yaw is None else float(initial_yaw)
            idx = np.searchsorted(self.line.stamps, tg, side="right") - 1
            target = heads[np.clip(idx, 0, len(heads) - 1)][:, None]
            psi, dpsi, _ = reference_model(target, self.h, yaw_omega, 1.0, x0=[y0])
        elif yaw == "fixed":
            y = fixed_yaw if fixed_yaw is not None else (initial_yaw or 0.0)
            psi, dpsi = np.full((n, 1), float(y)), np.zeros((n, 1))
        else:
            raise ValueError("yaw must be 'heading' or 'fixed'")
        self.grid_t = tg
        # (n, 11) reference components, stored once as doubles (88 B per 10 ms); the numpy
        # view is what a vector group gathers from, the flat array what scalar lookups slice
        self._flat = array("d", np.hstack([x, v, a, psi, dpsi]).ravel().tobytes())
        self.grid = np.frombuffer(self._flat, dtype=float).reshape(n, 11)
        self._n = n
        self._ih = 1.0 / self.h

    @classmethod
    def goto(cls, start, target, speed: float, t0: float = 0.0, **kw) -> TrajectoryFollower:
        """Straight "go to point at speed v" guidance from ``start`` to ``target``."""
        return cls([start, target], speed, t0, **kw)

    @property
    def duration(self) -> float:
        """Time (s) from t0 to the last waypoint's stamp."""
        return self.t_end - self.t0

    def components_at(self, t: float) -> list[float]:
        """The 11 reference components (see :mod:`.controller`) at sim time t."""
        u = (t - self.t0) * self._ih
        g = self._flat
        if u <= 0.0:
            return list(g[0:11])
        k = int(u)
        if k >= self._n - 1:
            return list(g[-11:])
        f = u - k
        b = 11 * k
        return [a + f * (c - a) for a, c in zip(g[b : b + 11], g[b + 11 : b + 22], strict=True)]

    def reference_at(self, t: float) -> Reference:
        """Smoothed reference (x_d, dx_d, ddx_d, yaw, yaw rate) at sim time t."""
        c = self.components_at(t)
        return Reference(pos=c[0:3], vel=c[3:6], acc=c[6:9], yaw=c[9], yaw_rate=c[10])

    def done(self, t: float, tol: float = 0.05) -> bool:
        """True once past the last stamp with the reference within ``tol`` m of the end."""
        if t < self.t_end:
            return False
        c = self.components_at(t)
        return math.dist(c[0:3], self.waypoints[-1]) <= tol

    def cross_track(self, points) -> np.ndarray:
        """Distance (m) from flown points (M, 3) to the (saturated) polyline."""
        return cross_track_distance(points, self.waypoints)
