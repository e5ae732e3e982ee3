"""Keep-out zones and the geofence in planning (pure): coverage stays out, transits go around.

Local ENU metres throughout. The *forbidden* set F is the union of the keep-out polygons and,
when there is a fence, everything outside it. A UAV keeps ``clearance`` m from F:

- **Coverage**: a region is covered as the pieces of ``region - (F + clearance)`` (a piece with
  holes is cut into hole-free pieces by a north-south line through each hole), nearest piece
  first, the pieces joined by routed transits.
- **Transits** (between regions, and from a UAV's start to its first waypoint): the shortest
  path in the visibility graph over the vertices of ``F + clearance`` where that set is convex
  (a shortest path bends nowhere else). Edges between graph vertices may not enter
  ``F + clearance`` (shrunk by :data:`TOL`); the legs to an end point in the clearance band (a
  start close to a zone) may not enter ``F + clearance / 2`` (then F itself).
- **Repair** (:meth:`KeepOut.avoid`): a path's waypoints within ``clearance / 2`` of F are
  dropped and each of its legs that comes closer than that is replaced by a routed transit, so
  whatever a pattern or a simplification does near a zone, the flown polyline never enters F.

The rule tests check (:func:`violations`): no waypoint and no leg between consecutive waypoints
enters a keep-out zone (interiors meet).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import cached_property

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon, box
from shapely.geometry.polygon import orient
from shapely.ops import split, unary_union

from gcs.errors import PlanningError
from gcs.planning.geometry import dedupe, polygon_pieces
from gcs.planning.patterns import inside_only

DEFAULT_CLEARANCE = 2.0  # m a UAV keeps from a keep-out zone and from the fence
FENCE_MARGIN = 25.0  # m around the plant's hull (regions and starts): the default fence
TOL = 1e-3  # m: a leg this close to the clearance boundary still counts as outside
MITRE_LIMIT = 2.0  # buffered corners reach at most 2 clearances out (then bevelled)
MIN_PIECE = 1e-3  # fraction of the region's area below which a free piece is dropped


def default_fence(
    regions: Sequence[Polygon], starts: Sequence[Sequence[float]], margin: float = FENCE_MARGIN
) -> list[tuple[float, float]]:
    """The default inclusion fence: the convex hull of the regions and the UAV starts grown by
    ``margin`` m (mitred corners, so every point of the hull is at least ``margin`` inside).
    Counter-clockwise ring without the closing point."""
    pts = [p for r in regions for p in r.exterior.coords] + [tuple(s) for s in starts]
    hull = MultiPoint(pts).convex_hull
    # a convex ring simplified lies inside itself, by at most the tolerance
    hull = hull.simplify(min(1.0, margin / 10)) if hull.geom_type == "Polygon" else hull
    grown = orient(hull.buffer(margin, join_style="mitre", mitre_limit=MITRE_LIMIT), 1.0)
    return [(float(x), float(y)) for x, y in grown.exterior.coords[:-1]]


class KeepOut:
    """The forbidden geometry of a scenario: ``zones`` (keep-out polygons), ``fence`` (the
    inclusion polygon, or None) and the ``clearance`` (m) a UAV keeps from both."""

    def __init__(
        self,
        zones: Sequence[Polygon],
        fence: Polygon | None = None,
        clearance: float = DEFAULT_CLEARANCE,
    ):
        self.zones = [z for z in zones if not z.is_empty]
        self.fence = fence
        self.clearance = float(clearance)
        self._paths: dict[tuple[float, ...], np.ndarray] = {}

    @classmethod
    def of(cls, scenario) -> KeepOut | None:
        """The keep-out of a :class:`~gcs.planning.types.Scenario`, None when it has neither
        keep-out zones nor a fence of its own (the default fence is convex and holds the
        regions and the starts: straight legs between them never leave it)."""
        if not scenario.keep_out and scenario.fence is None:
            return None
        fence = Polygon(scenario.fence) if scenario.fence is not None else None
        zones = [Polygon(k.polygon) for k in scenario.keep_out]
        return cls(zones, fence, scenario.options.clearance)

    # -- geometry -------------------------------------------------------------------------
    @cached_property
    def forbidden(self):
        """F: the keep-out zones and, with a fence, a wide frame outside it."""
        parts = list(self.zones)
        if self.fence is not None:
            x0, y0, x1, y1 = self.fence.bounds
            pad = 1000.0 + 10 * self.clearance
            parts.append(box(x0 - pad, y0 - pad, x1 + pad, y1 + pad).difference(self.fence))
        return unary_union(parts) if parts else Polygon()

    def grown(self, distance: float):
        """F grown by ``distance`` m (mitred)."""
        if distance <= 0:
            return self.forbidden
        return self.forbidden.buffer(distance, join_style="mitre", mitre_limit=MITRE_LIMIT)

    @cached_property
    def obstacle(self):
        """F + clearance, the set transits route around."""
        return self.grown(self.clearance)

    @cached_property
    def _levels(self) -> list:
        """What a leg may not enter, strictest first: F + clearance, F + clearance / 2, F (each
        shrunk by TOL so that legs along the boundary pass), prepared for fast predicates."""
        out = [self.obstacle.buffer(-TOL), self.grown(self.clearance / 2).buffer(-TOL)]
        out.append(self.forbidden.buffer(-TOL) if self.forbidden.area > 0 else Polygon())
        for g in out:
            shapely.prepare(g)
        return out

    def _level(self, p: np.ndarray) -> int:
        for k, g in enumerate(self._levels):
            if not g.contains(Point(p)):
                return k
        raise PlanningError(
            f"point ({p[0]:.1f}, {p[1]:.1f}) m lies inside a keep-out zone or outside the fence",
            "keep_out",
        )

    def pieces(self, region: Polygon) -> list[Polygon]:
        """The hole-free pieces of ``region`` a UAV may cover (``region - obstacle``)."""
        free = region.difference(self.obstacle)
        out, todo = [], polygon_pieces(free, MIN_PIECE * region.area)
        while todo:
            piece = todo.pop()
            if not piece.interiors:
                out.append(orient(piece, 1.0))
                continue
            x = piece.interiors[0].centroid.x
            _, y0, _, y1 = piece.bounds
            cut = LineString([(x, y0 - 1.0), (x, y1 + 1.0)])
            todo.extend(polygon_pieces(split(piece, cut), 0.0))
        return out

    # -- the visibility graph -------------------------------------------------------------
    @cached_property
    def _nodes(self) -> np.ndarray:
        """Vertices of the obstacle where it is convex (left turns of its rings oriented
        exterior counter-clockwise, holes clockwise): the only places a shortest path bends."""
        out = []
        for poly in polygon_pieces(self.obstacle):
            poly = orient(poly, 1.0)
            for ring in [poly.exterior, *poly.interiors]:
                r = np.asarray(ring.coords)[:-1]
                if len(r) < 3:
                    continue
                d1 = r - np.roll(r, 1, axis=0)
                d2 = np.roll(r, -1, axis=0) - r
                cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
                out.extend(r[cross > 1e-12])
        return np.asarray(out, dtype=float).reshape(-1, 2)

    def _visible(self, a: np.ndarray, b: np.ndarray, level: int) -> np.ndarray:
        """Bool per pair of rows of ``a`` and ``b``: the segment a-b enters no level geometry."""
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return ~shapely.intersects(self._levels[level], lines)

    @cached_property
    def _graph(self) -> nx.Graph:
        n = self._nodes
        g = nx.Graph()
        g.add_nodes_from(range(len(n)))
        i, j = np.triu_indices(len(n), k=1)
        ok = self._visible(n[i], n[j], 0)
        for a, b in zip(i[ok], j[ok], strict=True):
            g.add_edge(int(a), int(b), weight=float(np.hypot(*(n[a] - n[b]))))
        return g

    def clear(self, p: Sequence[float], q: Sequence[float]) -> bool:
        """True when the straight leg p-q keeps the clearance its end points allow."""
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        level = max(self._level(p), self._level(q))
        return bool(self._visible(p[None], q[None], level)[0])

    def route(self, p: Sequence[float], q: Sequence[float]) -> np.ndarray:
        """The shortest path from ``p`` to ``q`` (both included, (m, 2)) that keeps out of the
        obstacle (PlanningError when none exists: ``q`` enclosed by zones)."""
        p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        key = (*p.round(6), *q.round(6))
        if key in self._paths:
            return self._paths[key]
        lp, lq = self._level(p), self._level(q)
        if self._visible(p[None], q[None], max(lp, lq))[0]:
            out = np.vstack([p, q])
        else:
            out = self._search(p, q, lp, lq)
        self._paths[key] = out
        return out

    def _search(self, p: np.ndarray, q: np.ndarray, lp: int, lq: int) -> np.ndarray:
        n = self._nodes
        g = self._graph.copy()
        for name, end, level in (("p", p, lp), ("q", q, lq)):
            ends = np.repeat(end[None], len(n), axis=0)
            for k in np.nonzero(self._visible(ends, n, level))[0]:
                g.add_edge(name, int(k), weight=float(np.hypot(*(end - n[k]))))

        def dist(a, b) -> float:
            pa = p if a == "p" else q if a == "q" else n[a]
            pb = p if b == "p" else q if b == "q" else n[b]
            return float(np.hypot(*(pa - pb)))

        try:
            hops = nx.astar_path(g, "p", "q", heuristic=dist, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            raise PlanningError(
                f"no way from ({p[0]:.1f}, {p[1]:.1f}) to ({q[0]:.1f}, {q[1]:.1f}) m around "
                f"the keep-out zones and inside the fence with {self.clearance:g} m clearance; "
                "leave a gap between the zones or move the fence",
                "keep_out",
            ) from None
        return np.vstack([p, *(n[k] for k in hops[1:-1]), q])

    # -- paths ----------------------------------------------------------------------------
    def avoid(self, path: Sequence[Sequence[float]]) -> np.ndarray:
        """``path`` without its waypoints within clearance / 2 of F and with every leg that
        comes closer routed around (see the module notes)."""
        pts = dedupe(np.asarray(path, dtype=float).reshape(-1, 2))
        if len(pts) == 0:
            return pts
        guard = self._levels[1]
        inside = shapely.contains_xy(guard, pts[:, 0], pts[:, 1])
        pts = pts[~inside]
        if len(pts) < 2:
            return pts
        bad = ~self._visible(pts[:-1], pts[1:], 1)
        if not bad.any():
            return pts
        out = [pts[:1]]
        for k in range(len(pts) - 1):
            out.append(self.route(pts[k], pts[k + 1])[1:] if bad[k] else pts[k + 1 : k + 2])
        return dedupe(np.vstack(out))

    def lead_in(self, start: Sequence[float], waypoints: np.ndarray) -> np.ndarray:
        """``waypoints`` with the detour from ``start`` to the first of them put in front (the
        start itself not included); unchanged when the straight leg is clear."""
        wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        if len(wps) == 0:
            return wps
        detour = self.route(start, wps[0])[1:-1]
        return np.vstack([detour, wps]) if len(detour) else wps


Pattern = Callable[[Polygon, float, np.ndarray, np.ndarray, str], np.ndarray]


def cover(
    pattern: Pattern,
    region: Polygon,
    lane_width: float,
    prev_centroid: np.ndarray,
    prev_point: np.ndarray,
    finish: str,
    keepout: KeepOut,
) -> np.ndarray:
    """The coverage path of ``region`` that keeps out: ``pattern`` over each free piece,
    nearest piece next, joined by routed transits (PlanningError when nothing is left)."""
    pieces = keepout.pieces(region)
    if not pieces:
        raise PlanningError(
            "a region lies wholly within the keep-out zones' clearance or outside the fence",
            "keep_out",
        )
    out: list[np.ndarray] = []
    here = np.asarray(prev_point, dtype=float)
    centroid = np.asarray(prev_centroid, dtype=float)
    while pieces:
        k = min(range(len(pieces)), key=lambda i: pieces[i].distance(Point(here)))
        piece = pieces.pop(k)
        with inside_only():  # what lies outside a piece may be a zone: the spiral as before
            path = np.asarray(pattern(piece, lane_width, centroid, here, finish), dtype=float)
        if len(path) == 0:
            continue
        if out:
            out.append(keepout.route(out[-1][-1], path[0])[1:-1])
        out.append(path)
        here, centroid = path[-1], np.asarray(piece.centroid.coords[0])
    if not out:
        raise PlanningError("the keep-out zones leave no area of a region to cover", "keep_out")
    return keepout.avoid(np.vstack(out))


def violations(
    waypoints: Sequence[Sequence[float]], zones: Sequence[Polygon], label: str = "path"
) -> list[str]:
    """What enters a zone: each waypoint inside one and each leg between consecutive
    waypoints whose interior meets a zone's interior (empty: the rule holds)."""
    pts = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    out = []
    for z in zones:
        zid = getattr(z, "id", None)
        inside = shapely.contains_xy(z, pts[:, 0], pts[:, 1]) if len(pts) else []
        out += [f"{label} waypoint {i} is inside zone {zid}" for i in np.nonzero(inside)[0]]
        for i in range(len(pts) - 1):
            if math.dist(pts[i], pts[i + 1]) < 1e-12:
                continue
            leg = LineString([pts[i], pts[i + 1]])
            if shapely.relate_pattern(leg, z, "T********"):
                out.append(f"{label} leg {i}-{i + 1} enters zone {zid}")
    return out
