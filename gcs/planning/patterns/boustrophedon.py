"""Back-and-forth (boustrophedon) coverage of one region (PAPER_NOTES 2.4).

Lanes run parallel to the edge e* that attains the region's minimum width W (rotating calipers);
``n = ceil(W / l)`` lanes at spacing ``s = W / n <= l``, lane i at offset ``(i - 1/2) s`` from e*'s
line, each clipped exactly to the region (ends on the boundary, or ``lane_end_inset`` inside).
The entry is the lane end (first or last lane, either end) nearest the previous route point.
Gaps the lanes leave (notches of non-convex regions) are measured and flown as excursions.

Non-convex regions: a lane may cross the region several times. The lane pieces are grouped into
cells (a piece continues a cell when it overlaps exactly one piece of the previous lane, and that
piece only it), each cell is flown back and forth, and the nearest unflown cell comes next.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LineString, Polygon

from gcs.planning.geometry import dedupe, min_width_direction, ring_array
from gcs.planning.patterns.patching import patch_gaps


def _lane_pieces(region: Polygon, base, u, normal, offset: float, span: tuple[float, float]):
    """Sorted (t0, t1) intervals of the line base + offset*normal + t*u inside the region."""
    origin = base + offset * normal
    t_lo, t_hi = span
    line = LineString([origin + (t_lo - 1.0) * u, origin + (t_hi + 1.0) * u])
    inter = line.intersection(region)
    out = []
    for g in getattr(inter, "geoms", [inter]):
        if g.geom_type != "LineString" or g.length <= 1e-9:
            continue
        c = np.asarray(g.coords)
        t = (c - origin) @ u
        out.append((float(t.min()), float(t.max())))
    out.sort()
    return origin, out


def _cells(lanes):
    """Group lane pieces into cells: lists of (lane index, piece index)."""
    cells: list[list[tuple[int, int]]] = []
    open_cell: dict[int, int] = {}  # piece index in previous lane -> cell index
    prev: list[tuple[float, float]] = []
    for li, (_, pieces) in enumerate(lanes):
        new_open: dict[int, int] = {}
        for pi, (a, b) in enumerate(pieces):
            over_prev = [k for k, (c, d) in enumerate(prev) if c < b and a < d]
            cont = None
            if len(over_prev) == 1 and over_prev[0] in open_cell:
                k = over_prev[0]
                c, d = prev[k]
                over_back = [q for q, (x, y) in enumerate(pieces) if x < d and c < y]
                if over_back == [pi]:
                    cont = open_cell[k]
            if cont is None:
                cells.append([])
                cont = len(cells) - 1
            cells[cont].append((li, pi))
            new_open[pi] = cont
        open_cell, prev = new_open, pieces
    return cells


def boustrophedon(
    region: Polygon,
    lane_width: float,
    prev_point,
    lane_end_inset: float = 0.0,
    patch: bool = True,
    lanes=None,
) -> np.ndarray:
    """Waypoints (m, 2) covering ``region`` back and forth, entered nearest ``prev_point``;
    ``patch=False`` gives the lanes alone (the paper's comparator)."""
    l = float(lane_width)
    pts = ring_array(region)
    # lanes: (width, unit direction, point) of a hull edge to run the lanes along, as
    # min_width_direction returns them (gcs.planning.lanes picks one by flight time)
    width, u, base = min_width_direction(pts) if lanes is None else lanes
    normal = np.array([-u[1], u[0]])
    t_all = (pts - base) @ u
    span = (float(t_all.min()), float(t_all.max()))
    n = max(1, math.ceil(width / l - 1e-9))
    s = width / n
    lanes = []
    for i in range(n):
        origin, pieces = _lane_pieces(region, base, u, normal, (i + 0.5) * s, span)
        if lane_end_inset > 0:
            pieces = [
                (a + lane_end_inset, b - lane_end_inset)
                if b - a > 2 * lane_end_inset
                else ((a + b) / 2, (a + b) / 2)
                for a, b in pieces
            ]
        lanes.append((origin, pieces))

    def seg(li, pi, forward):
        origin, pieces = lanes[li]
        a, b = pieces[pi]
        p, q = origin + a * u, origin + b * u
        return (p, q) if forward else (q, p)

    here = np.asarray(prev_point, dtype=float)
    todo = [c for c in _cells(lanes) if c]
    path: list[np.ndarray] = []
    while todo:
        best = None
        for ci, cell in enumerate(todo):
            for reverse in (False, True):
                first = cell[-1] if reverse else cell[0]
                for forward in (True, False):
                    d = float(np.linalg.norm(seg(*first, forward)[0] - here))
                    if best is None or d < best[0]:
                        best = (d, ci, reverse, forward)
        _, ci, reverse, forward = best
        cell = todo.pop(ci)
        order = cell[::-1] if reverse else cell
        for li, pi in order:
            p, q = seg(li, pi, forward)
            path.append(p)
            if np.linalg.norm(q - p) > 1e-9:
                path.append(q)
            forward = not forward
        here = path[-1]
    out = dedupe(path)
    # Convex regions come out whole; lane pieces of non-convex ones can leave gaps at notches.
    return patch_gaps(out, region, l) if patch else out
