"""The global route: one polyline through all regions in visit order, addressed by arc length."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.planning.geometry import dedupe


@dataclass(frozen=True)
class Route:
    """``points`` (n, 2) in metres; ``cum[i]`` is the arc length at ``points[i]`` (``cum[0] = 0``);
    ``segment_region[i]`` is the index of the region that segment i covers, or -1 for transit;
    ``corner[i]`` is False for points added only by densification (collinear, dropped from
    the waypoints a UAV flies)."""

    points: np.ndarray
    cum: np.ndarray
    segment_region: np.ndarray
    corner: np.ndarray | None = None

    @classmethod
    def from_points(cls, points, segment_region=None, corner=None) -> Route:
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            raise ValueError("a route needs at least one point")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        if segment_region is None:
            segment_region = np.full(len(pts) - 1, -1, dtype=int)
        corner_arr = None if corner is None else np.asarray(corner, dtype=bool)
        return cls(pts, cum, np.asarray(segment_region, dtype=int), corner_arr)

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    def point_at(self, s) -> np.ndarray:
        """Point(s) at arc length ``s`` (scalar -> (2,), array -> (m, 2)); clipped to [0, L]."""
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        x = np.interp(s_arr, self.cum, self.points[:, 0])
        y = np.interp(s_arr, self.cum, self.points[:, 1])
        return np.stack([x, y], axis=-1)

    def cut(self, a: float, b: float, corners_only: bool = False) -> np.ndarray:
        """The sub-polyline from P(a) to P(b) (a <= b), with every route vertex in between
        (only the corner vertices if ``corners_only``: same path, fewer waypoints)."""
        a = float(np.clip(a, 0.0, self.length))
        b = float(np.clip(b, a, self.length))
        mask = (self.cum > a) & (self.cum < b)
        if corners_only and self.corner is not None:
            mask &= self.corner
        inner = np.nonzero(mask)[0]
        pts = [self.point_at(a), *self.points[inner], self.point_at(b)]
        # Drop zero-length steps (a or b on a vertex) so the polyline has no duplicate points.
        return dedupe(pts)


def polyline_length(points) -> float:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def densify(points, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Split every segment into ``ceil(len / spacing)`` equal pieces. Returns the points and,
    per point, the index of the original vertex it is (or -1 for an added point)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy(), np.arange(len(pts))
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    counts = np.maximum(1, np.ceil(seg / spacing - 1e-9).astype(int))
    seg_idx = np.repeat(np.arange(len(seg)), counts)
    step = np.concatenate([np.arange(1, c + 1) for c in counts]) / np.repeat(counts, counts)
    added = pts[seg_idx] + step[:, None] * (pts[seg_idx + 1] - pts[seg_idx])
    out = np.vstack([pts[:1], added])
    origin = np.full(len(out), -1)
    origin[0] = 0
    ends = np.cumsum(counts)  # positions of the original vertices 1..n-1 in `out`
    origin[ends] = np.arange(1, len(pts))
    return out, origin
