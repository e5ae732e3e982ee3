"""The global route: one polyline through all regions in visit order, addressed by arc length."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Route:
    """``points`` (n, 2) in metres; ``cum[i]`` is the arc length at ``points[i]`` (``cum[0] = 0``);
    ``segment_region[i]`` is the index of the region that segment i covers, or -1 for transit."""

    points: np.ndarray
    cum: np.ndarray
    segment_region: np.ndarray

    @classmethod
    def from_points(cls, points, segment_region=None) -> Route:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            raise ValueError("a route needs at least one point")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        if segment_region is None:
            segment_region = np.full(len(pts) - 1, -1, dtype=int)
        return cls(pts, cum, np.asarray(segment_region, dtype=int))

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    def point_at(self, s) -> np.ndarray:
        """Point(s) at arc length ``s`` (scalar -> (2,), array -> (m, 2)); clipped to [0, L]."""
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        x = np.interp(s_arr, self.cum, self.points[:, 0])
        y = np.interp(s_arr, self.cum, self.points[:, 1])
        return np.stack([x, y], axis=-1)

    def cut(self, a: float, b: float) -> np.ndarray:
        """The sub-polyline from P(a) to P(b) (a <= b), with every route vertex in between."""
        a = float(np.clip(a, 0.0, self.length))
        b = float(np.clip(b, a, self.length))
        inner = np.nonzero((self.cum > a) & (self.cum < b))[0]
        pts = [self.point_at(a), *self.points[inner], self.point_at(b)]
        out = np.asarray(pts)
        # Drop zero-length steps (a or b on a vertex) so the polyline has no duplicate points.
        keep = np.concatenate([[True], np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9])
        return out[keep]


def polyline_length(points) -> float:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def densify(points, spacing: float) -> np.ndarray:
    """Split every segment into ``ceil(len / spacing)`` equal pieces (vertices kept)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    out = [pts[:1]]
    for p, q in zip(pts[:-1], pts[1:], strict=True):
        d = float(np.linalg.norm(q - p))
        n = max(1, int(np.ceil(d / spacing - 1e-9)))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(p + t * (q - p))
    return np.concatenate(out)
