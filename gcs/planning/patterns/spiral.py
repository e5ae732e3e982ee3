"""Spiral coverage of one region (paper Algorithm 2, PAPER_NOTES 2.3), and its extension to
non-convex regions.

Convex regions follow Algorithm 2: the start vertex is the one nearest the previous region's
centroid (OptimalArrange, Eq. 8), ``rings = floor(dc_min / l)``, ring i runs along the parallels
of the edges at the half-lane insets ``d_i = (i - 1/2) l``, and ring i is entered on the last
edge's parallel of ring i - 1 (the step-in that makes it a spiral, not nested loops). Each ring is
computed as the intersection of the inset half-planes, so edges that vanish at depth ``d_i`` are
skipped instead of folding the path back.

``finish`` (what happens at the centre):
- ``none``  the paper as printed: stop at the last ring's last corner (coverage incomplete);
- ``close`` also fly the last ring's final edge;
- ``core``  keep adding rings while the inset survives, then fly the long axis of what is left.

Non-convex regions: the rings are inward offsets ``R ⊖ d_i`` (shapely buffers), which may split
into several pieces; the pieces form a tree that is flown depth first, nearest piece next.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from gcs.planning.coverage import coverage_fractions
from gcs.planning.geometry import (
    EPS,
    area_centroid,
    dedupe,
    drop_collinear,
    is_convex,
    line_intersection,
    principal_segment,
    ring_array,
)
from gcs.planning.items import turn_count
from gcs.planning.patterns.offsets import spiral_offsets
from gcs.planning.patterns.outline import outer_outline
from gcs.planning.patterns.patching import patch_gaps
from gcs.planning.patterns.rings import chorded_levels
from gcs.planning.simplify import COVERAGE_FLOOR, JOIN_MARGIN, SLACK, simplify_region_path
from gcs.planning.turns import penalised_time
from gcs.planning.vehicle import VehicleProfile


def spiral(
    region: Polygon,
    lane_width: float,
    prev_centroid,
    prev_point,
    finish: str = "core",
) -> np.ndarray:
    """Waypoints (m, 2) covering ``region``. ``prev_centroid`` is c_0 of Algorithm 2 (previous
    region's centroid, or the UAVs' centroid); ``prev_point`` is where the route stands now.

    A non-convex region is flown around its :func:`outer_outline` (staircases of OSM traces
    replaced by chords; Algorithm 2 itself when that outline is convex), its rings with mitre
    or round joins, simplified to 0.02 lane widths (:data:`RING_VARIANTS`), or around
    the outlines whose chords span pockets up to :data:`POCKET_DEPTHS` lanes deep, in chorded
    rings (:mod:`gcs.planning.patterns.rings`: each ring an offset of the one flown before,
    entered at a corner, back and forth inside where that costs fewer items): the variant with
    the fewest items (waypoints and turns) that takes at most 12 % longer to fly (turns
    included), keeps its waypoints in the region (or its outline) and covers the region as
    well as the plain offsets (round joins, 0.02) within 0.05 points (and >= 99.65 % where
    those reach it); the plain offsets otherwise; then simplified
    (:func:`gcs.planning.simplify.simplify_region_path`: >= 99.5 % kept)."""
    c0, here = np.asarray(prev_centroid, float), np.asarray(prev_point, float)
    l = float(lane_width)
    pts = drop_collinear(ring_array(region))
    if is_convex(pts):
        return spiral_convex(pts, l, c0, finish)
    plain = spiral_offsets(region, l, here, finish)
    outline = outer_outline(region, l)
    opts = drop_collinear(ring_array(outline))
    cands = []  # (path, where its waypoints must lie)
    if outline is not region and is_convex(opts):
        cands.append((spiral_convex(opts, l, c0, finish, patch_region=region), region))
    else:
        for join, tol in RING_VARIANTS:
            if outline is region and (join, tol) == ("round", 0.02):
                continue  # that is ``plain``
            path = spiral_offsets(outline, l, here, finish, region, join, ring_tol=tol)
            cands.append((path, region))
    from gcs.planning.patterns import STAY_INSIDE  # the package imports this module

    # Pieces left by keep-out zones get the spiral as before: what lies outside them may be a
    # zone (and with chorded rings there the exported and uploaded camera items disagreed:
    # tests/gcs/mission/test_export_upload.py, not understood yet)
    for depth in () if STAY_INSIDE.get() else POCKET_DEPTHS:
        cands.extend(_chorded_spirals(region, l, c0, here, finish, depth))
    have = coverage_fractions({"r": region}, [plain], l)["r"]
    # as well as plain within 0.05 points, and never so low that simplifying may take the
    # region below the floor (simplify keeps >= the floor from a path >= floor + slack)
    need = max(have - SLACK, min(have, COVERAGE_FLOOR + JOIN_MARGIN + SLACK))
    ok = [c for c, within in cands if _acceptable(region, c, plain, need, l, within)]
    best = min(ok, key=_weight) if ok else plain
    # Waypoint economy for plans whose limits do not bind (the planner simplifies the others):
    # the vertices the coverage can spare go here already.
    if STAY_INSIDE.get():  # keep-out pieces: as before
        return best
    return simplify_region_path(region, best, l)[0]


def _chorded_spirals(region, l: float, c0, here, finish: str, depth: float) -> list:
    """The spirals of the outline whose chords span pockets up to ``depth`` lanes deep
    (flown over: they lie outside the region, inside its hull): Algorithm 2 where that outline
    is convex, and chorded rings with back-and-forth insides where those are cheaper."""
    shell = outer_outline(region, l, depth, SHELL_BULGE, min_gain=1)
    if shell is region and depth > POCKET_DEPTHS[0]:
        return []  # the same as the shallower outline's
    out = []
    within = shell.union(region)  # patches fly the slivers the chords cut off
    spts = drop_collinear(ring_array(shell))
    if is_convex(spts):
        out.append((spiral_convex(spts, l, c0, finish, patch_region=region), within))
    levels = chorded_levels(shell, l)
    path = spiral_offsets(shell, l, here, finish, region, levels=levels, lanes_bias=LANES_BIAS)
    return [*out, (path, within)]


# (join, ring tolerance in lane widths) of the offset rings tried on non-convex regions
# (the 0.15 variants went: the chorded rings win where they did, and each variant costs a
# spiral and a coverage measure per region)
RING_VARIANTS = (("round", 0.02), ("mitre", 0.02))


MAX_LONGER = 0.12  # a variant may take at most this fraction more time than the plain offsets
# Pocket depths (lane widths) of the outlines whose chorded rings are tried: 0.5 keeps ring 1
# in the region; deeper pockets are flown over (waste: their area / l of path) to save the
# waypoints and turns of OSM staircases on every ring (issue 11: waypoint economy).
POCKET_DEPTHS = (0.5, 1.5, 3.0)
SHELL_BULGE = 0.02  # lane widths an outline's chord may cut into the region (a gap that wide)
LANES_BIAS = 1.2  # rings are kept unless back-and-forth insides cost 1/1.2 of their items


def _time(path: np.ndarray) -> float:
    """Seconds to fly ``path`` at the default vehicle's cruise and acceleration, turns
    included (:func:`gcs.planning.turns.penalised_time`): fewer turns buy some length."""
    v = VehicleProfile()
    return penalised_time(path, v.speed, v.accel)


def _weight(path: np.ndarray) -> int:
    """Mission items a path costs with a camera: a waypoint each, a turn image per turn."""
    return len(path) + turn_count(path)


def _acceptable(
    region: Polygon, cand: np.ndarray, plain: np.ndarray, need: float, l: float, within=None
) -> bool:
    """``cand`` costs fewer items than ``plain``, takes at most 12 % longer to fly, has its
    waypoints in ``within`` (default the region) and covers >= ``need`` of the region (``plain``'s
    coverage less 0.05 points)."""
    if _weight(cand) >= _weight(plain):
        return False
    if _time(cand) > (1.0 + MAX_LONGER) * _time(plain):  # items are not worth flight time
        return False
    within = region if within is None else within
    grown = within.buffer(max(1e-6 * within.length, 1e-3 * l))  # patches run along edges
    if not shapely.contains_xy(grown, cand[:, 0], cand[:, 1]).all():
        return False
    return coverage_fractions({"r": region}, [cand], l)["r"] >= need


# --- Algorithm 2 on convex polygons -------------------------------------------------------------


def _clip(verts: list, labels: list, normal, offset: float, label: int):
    """Sutherland-Hodgman clip of a convex polygon by {p : normal . p >= offset}; every vertex
    carries the label of the edge leaving it, so each edge of the result knows its line."""
    out_v, out_l = [], []
    n = len(verts)
    for k in range(n):
        a, b, lab = verts[k], verts[(k + 1) % n], labels[k]
        fa = normal[0] * a[0] + normal[1] * a[1] - offset
        fb = normal[0] * b[0] + normal[1] * b[1] - offset
        if fa >= -1e-12:
            out_v.append(a)
            out_l.append(lab)
            if fb < -1e-12:
                t = fa / (fa - fb)
                out_v.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
                out_l.append(label)
        elif fb >= -1e-12:
            t = fa / (fa - fb)
            out_v.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
            out_l.append(lab)
    return out_v, out_l


def _inset_ring(pts, normals, offsets, d: float, tol: float):
    """Vertices and edge labels (CCW) of the intersection of the inward half-planes at depth d,
    with zero-length edges removed; ([], []) if empty."""
    verts = [tuple(p) for p in pts]
    labels = [-1] * len(verts)  # original boundary edges: never survive a positive inset
    for j in range(len(pts)):
        verts, labels = _clip(verts, labels, normals[j], offsets[j] + d, j)
        if len(verts) < 3:
            return [], []
    keep_v, keep_l = [], []
    for k in range(len(verts)):
        nxt = verts[(k + 1) % len(verts)]
        if abs(nxt[0] - verts[k][0]) + abs(nxt[1] - verts[k][1]) > tol:
            keep_v.append(verts[k])
            keep_l.append(labels[k])
    if len(keep_v) < 3:
        return [], []
    arr = np.asarray(keep_v)
    x, y = arr[:, 0], arr[:, 1]
    if 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) <= tol * tol:
        return [], []
    # Rotate so the ring starts with the lowest surviving edge index (edge order of R').
    start = int(np.argmin(keep_l))
    return keep_v[start:] + keep_v[:start], keep_l[start:] + keep_l[:start]


def _clamp_on_edge(p, a, b):
    """Project p onto segment ab (the step-in must stay on the edge it belongs to)."""
    a, b, p = np.asarray(a), np.asarray(b), np.asarray(p)
    ab = b - a
    den = float(ab @ ab)
    if den < EPS:
        return a
    t = float(np.clip((p - a) @ ab / den, 0.0, 1.0))
    return a + t * ab


def spiral_convex(
    pts: np.ndarray, lane_width: float, c0: np.ndarray, finish: str, patch_region=None
) -> np.ndarray:
    """Algorithm 2 on a convex CCW polygon ``pts`` (n, 2); ``patch_region`` (default the
    polygon): what the ``core`` finish patches the gaps of."""
    l = float(lane_width)
    start = int(np.argmin(np.linalg.norm(pts - c0, axis=1)))  # OptimalArrange (Eq. 8)
    pts = np.roll(pts, -start, axis=0)
    n = len(pts)
    edges = np.roll(pts, -1, axis=0) - pts
    lengths = np.linalg.norm(edges, axis=1)
    dirs = edges / lengths[:, None]
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)  # inward for CCW
    offsets = (normals * pts).sum(axis=1)
    c = area_centroid(pts)
    dc_min = float(((normals * c).sum(axis=1) - offsets).min())
    tol = 1e-7 * max(1.0, float(lengths.max()))

    def line(j, d):  # point on and direction of L_{j,d}
        return pts[j] + normals[j] * d, dirs[j]

    if dc_min < l / 2:  # thinner than a lane: one pass along the principal axis
        seg = principal_segment(Polygon(pts))
        if seg is None:
            return pts[:1].copy()
        return seg if np.linalg.norm(seg[0] - c0) <= np.linalg.norm(seg[-1] - c0) else seg[::-1]

    rings = max(1, int(np.floor(dc_min / l)))
    path: list[np.ndarray] = []
    prev_last, prev_d = n - 1, 0.0  # Line_0: the boundary line of the last edge
    prev_verts = [tuple(p) for p in pts]
    prev_labels = list(range(n))
    i = 1
    while True:
        d = (i - 0.5) * l
        verts, labels = _inset_ring(pts, normals, offsets, d, tol)
        if not verts or (i > rings and finish != "core"):
            break
        # Step-in: L_{last, i-1} ∩ L_{first, i}, kept on the last edge of the previous ring.
        pa, da = line(prev_last, prev_d)
        pb, db = line(labels[0], d)
        step = line_intersection(pa, da, pb, db)
        k_last = len(prev_labels) - 1
        seg_a, seg_b = prev_verts[k_last], prev_verts[0]
        step = np.asarray(verts[0]) if step is None else _clamp_on_edge(step, seg_a, seg_b)
        path.append(step)
        path.extend(np.asarray(v) for v in verts[1:])
        prev_last, prev_d, prev_verts, prev_labels = labels[-1], d, verts, labels
        i += 1

    if finish in ("close", "core"):
        path.append(np.asarray(prev_verts[0]))  # fly the last ring's final edge: ring closed
    if finish == "core":
        target = Polygon(pts) if patch_region is None else patch_region
        return patch_gaps(dedupe(np.asarray(path)), target, l)
    return dedupe(np.asarray(path))
