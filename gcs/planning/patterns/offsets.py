"""Spiral of inward offset rings for any simple polygon (the non-convex extension of the paper's
Algorithm 2): rings at the half-lane insets, which may split into pieces; the pieces form a tree
flown depth first, nearest piece next, with what the rings leave deeper (arms that end, the
centre, thin tails) flown as cores. Frames and units: local ENU metres.

The rings (``levels``: the pieces of each depth; ``children``: which pieces of the next depth
lie in each) come from :func:`offset_levels` (offsets of the region, each simplified) or from
:func:`gcs.planning.patterns.rings.chorded_levels` (each ring an offset of the ring flown
before it, with chords over its pockets); :func:`fly_levels` turns them into a path.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from gcs.planning.coverage import footprint
from gcs.planning.geometry import (
    EPS,
    dedupe,
    polygon_pieces,
    principal_segment,
    ring_array,
    spine,
)
from gcs.planning.patterns.boustrophedon import boustrophedon
from gcs.planning.patterns.patching import patch_gaps


def _residual(
    ring_poly: Polygon, inner: list[Polygon], l: float, outer: bool = False
) -> list[Polygon]:
    """What lies deeper than the footprint of ring ``ring_poly`` but out of reach of the rings
    ``inner`` nested in it (where inner edges vanished, arms that end, the centre): pieces big
    enough to matter (l^2/4, thicker than l/5: the rounded joins of offset rings leave slivers
    at every corner that are not worth a detour). ``outer``: ``ring_poly`` is the region
    itself (no ring flown on its boundary), so everything out of reach counts."""
    deep = ring_poly if outer else ring_poly.buffer(-l / 2, join_style="mitre")
    if deep.is_empty:
        return []
    if inner:
        reach = shapely.union_all(inner).buffer(l / 2, join_style="mitre", mitre_limit=10.0)
        deep = deep.difference(reach)
    return [g for g in polygon_pieces(deep, 0.25 * l * l) if not g.buffer(-0.1 * l).is_empty]


def _axis_from(core, here, l: float) -> list[np.ndarray]:
    """Fly what is left of the centre (thinner than a lane: inradius < l/2), nearest piece first:
    its long axis when that covers the piece, else a loop around it (for bent or forked cores,
    where a single chord would miss the arms)."""
    out: list[np.ndarray] = []
    pieces = [g for g in getattr(core, "geoms", [core]) if g.area >= 1e-3 * l * l]
    while pieces:
        piece = min(pieces, key=lambda g: g.exterior.distance(Point(here)))
        pieces.remove(piece)
        route = None
        for seg in (spine(piece, l), principal_segment(piece)):
            if seg is not None and piece.difference(footprint([seg], l)).area <= 2e-3 * piece.area:
                if np.linalg.norm(seg[-1] - here) < np.linalg.norm(seg[0] - here):
                    seg = seg[::-1]
                route = list(seg)
                break
        if route is None:
            route = list(_loop_from(ring_array(piece), here)[0])
        out.extend(route)
        here = route[-1]
    return out


def _loop_at_vertex(ring: np.ndarray, here: np.ndarray) -> tuple[np.ndarray, float]:
    """The closed CCW ring re-started at its vertex nearest ``here``; returns (points, length).
    Entered at a corner, as Algorithm 2's step-in (the corner of the ring inside lies on the
    line from where the outer ring stopped to its next corner: no extra vertex, no extra turn)."""
    k = int(np.argmin(np.linalg.norm(ring - here, axis=1)))
    loop = dedupe(np.vstack([ring[k:], ring[:k], ring[k : k + 1]]))
    return loop, float(np.linalg.norm(np.diff(loop, axis=0), axis=1).sum())


def _loop_from(ring: np.ndarray, here: np.ndarray) -> tuple[np.ndarray, float]:
    """The closed CCW ring re-started at the point nearest ``here``; returns (points, length)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    ab = b - a
    den = np.maximum((ab * ab).sum(axis=1), EPS)
    t = np.clip(((here - a) * ab).sum(axis=1) / den, 0.0, 1.0)
    proj = a + t[:, None] * ab
    k = int(np.argmin(np.linalg.norm(proj - here, axis=1)))
    entry = proj[k]
    loop = np.vstack([entry, ring[k + 1 :], ring[: k + 1], entry])
    loop = dedupe(loop)
    return loop, float(np.linalg.norm(np.diff(loop, axis=0), axis=1).sum())


def _truncate(poly_line: np.ndarray, keep: float) -> np.ndarray:
    """The first ``keep`` metres of a polyline."""
    seg = np.linalg.norm(np.diff(poly_line, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if keep >= cum[-1]:
        return poly_line
    k = int(np.searchsorted(cum, keep, side="right"))
    t = (keep - cum[k - 1]) / max(seg[k - 1], EPS)
    end = poly_line[k - 1] + t * (poly_line[k] - poly_line[k - 1])
    return np.vstack([poly_line[:k], end])


Levels = tuple[list[list[Polygon]], list[list[list[int]]]]


def offset_levels(region: Polygon, lane_width: float, join: str, ring_tol: float) -> Levels:
    """Rings ``region ⊖ (i - 1/2) l`` (``join`` at reflex corners), each simplified by
    Douglas-Peucker at ``ring_tol`` lane widths; a piece's parent is the nearest piece one
    level up."""
    l = float(lane_width)
    min_area = 1e-4 * l * l
    simplify = ring_tol * l
    levels: list[list[Polygon]] = []
    d = 0.5 * l
    while True:
        shrunk = region.buffer(-d, quad_segs=4, join_style=join)
        pieces = [p.simplify(simplify) for p in polygon_pieces(shrunk, min_area)]
        pieces = [p for p in pieces if p.geom_type == "Polygon" and not p.is_empty]
        if not pieces:
            break
        levels.append(pieces)
        d += l
    children: list[list[list[int]]] = []
    for lv in range(len(levels)):
        kids: list[list[int]] = [[] for _ in levels[lv]]
        if lv + 1 < len(levels):
            for ci, child in enumerate(levels[lv + 1]):
                probe = child.representative_point()
                parent = min(range(len(levels[lv])), key=lambda pi: levels[lv][pi].distance(probe))
                kids[parent].append(ci)
        children.append(kids)
    return levels, children


def spiral_offsets(
    region: Polygon,
    lane_width: float,
    here: np.ndarray,
    finish: str,
    patch_region=None,
    join: str = "round",
    ring_tol: float = 0.02,
    levels: Levels | None = None,
    lanes_bias: float | None = None,
) -> np.ndarray:
    """Spiral of inward offsets for any simple polygon, starting nearest ``here``;
    ``patch_region`` (default ``region``): what the ``core`` finish patches the gaps of;
    ``join``: the offsets' joins at reflex corners (``mitre``: one corner where ``round``
    puts an arc; the images of two straight legs still reach the corner's edges); ``ring_tol``:
    each ring's Douglas-Peucker tolerance, in lane widths; ``levels``: the rings to fly
    instead of :func:`offset_levels` (``join`` and ``ring_tol`` are then unused), entered at
    their corners; ``lanes_bias``: with ``levels``, the insides that cost fewer items back and
    forth than by rings, the rings favoured by this factor, are flown back and forth
    (:func:`gcs.planning.patterns.rings.lanes_cores`)."""
    l = float(lane_width)
    given = levels is not None
    if levels is None:
        levels = offset_levels(region, l, join, ring_tol)
    rings, children = levels
    if not rings or not rings[0]:  # thinner than a lane
        seg = principal_segment(region)
        if seg is None:
            return np.asarray([here])
        return seg if np.linalg.norm(seg[0] - here) <= np.linalg.norm(seg[-1] - here) else seg[::-1]
    lanes_at: frozenset = frozenset()
    if given and lanes_bias is not None:
        from gcs.planning.patterns.rings import lanes_cores  # rings imports this module

        lanes_at = lanes_cores(rings, children, l, lanes_bias)
    return fly_levels(region, rings, children, l, here, finish, patch_region, lanes_at, given)


def fly_levels(
    region: Polygon,
    levels: list[list[Polygon]],
    children: list[list[list[int]]],
    l: float,
    here: np.ndarray,
    finish: str,
    patch_region=None,
    lanes_at: frozenset = frozenset(),
    at_vertex: bool = False,
) -> np.ndarray:
    """The path flying the ring tree ``levels`` / ``children`` of ``region`` from ``here``:
    each ring from the point nearest where the path stands, less its last lane width when
    rings lie inside it (the step-in covers it), its cores, then its children nearest first.
    ``lanes_at``: the pieces (level, index) whose inside is flown back and forth (lanes over
    the piece's offset at ``l/2``, from the lane end nearest the ring's end) instead of by the
    rings inside them. ``at_vertex``: each ring entered at its corner nearest where the path
    stands (Algorithm 2's step-in), not at the nearest point of an edge (an extra vertex and
    two extra turns per ring)."""
    path: list[np.ndarray] = []
    pos = np.asarray(here, float)

    def fly(lv: int, idx: int) -> None:
        nonlocal pos
        piece = levels[lv][idx]
        loop, length = (_loop_at_vertex if at_vertex else _loop_from)(ring_array(piece), pos)
        kids = list(children[lv][idx])
        if (lv, idx) in lanes_at:
            path.extend(loop)
            core = piece.buffer(-0.5 * l, join_style="mitre")
            for part in polygon_pieces(core, 1e-3 * l * l):
                lanes = boustrophedon(part, l, path[-1], patch=False)
                path.extend(lanes)
            pos = path[-1]
            return
        if kids:
            # Leave the last lane width of the loop: the step-in to the inner ring covers it.
            loop = _truncate(loop, max(length - l, 0.5 * length))
        path.extend(loop)
        pos = loop[-1]
        # What lies deeper than this ring's footprint but out of reach of the inner rings (arms
        # that end at this depth, the centre): flown as cores.
        cores = []
        if finish == "core":
            cores = _residual(piece, [levels[lv + 1][ci] for ci in kids], l)
        while cores:  # this ring's cores first: they lie next to it
            nc = min(cores, key=lambda g: g.exterior.distance(Point(pos)))
            cores.remove(nc)
            axis = _axis_from(nc, pos, l)
            path.extend(axis)
            if axis:
                pos = axis[-1]
        while kids:
            nk = min(kids, key=lambda ci: levels[lv + 1][ci].exterior.distance(Point(pos)))
            kids.remove(nk)
            fly(lv + 1, nk)

    # Parts thinner than a lane (tails, necks) lie out of reach of the outermost ring.
    thin = [] if finish == "none" else _residual(region, levels[0], l, outer=True)
    roots: list = list(range(len(levels[0]))) + thin
    while roots:
        here_pt = Point(pos)
        r = min(
            roots,
            key=lambda x: (levels[0][x] if isinstance(x, int) else x).exterior.distance(here_pt),
        )
        roots.remove(r)
        if isinstance(r, int):
            fly(0, r)
        else:
            axis = _axis_from(r, pos, l)
            path.extend(axis)
            if axis:
                pos = axis[-1]
    out = dedupe(np.asarray(path))
    target = region if patch_region is None else patch_region
    return patch_gaps(out, target, l) if finish == "core" else out
