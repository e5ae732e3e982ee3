"""Chorded rings: each spiral ring an inward offset of the ring flown before it, with chords over
its pockets (waypoint economy, issue 11). Frames and units: local ENU metres.

The plain offset rings of :mod:`gcs.planning.patterns.offsets` are offsets of the region, so
every step of an OSM staircase, every round join and every kink comes back on every ring: a
waypoint each, and a turn image at each turn. Here ring 1 is the region's offset at ``l/2`` and
ring ``i + 1`` the offset at ``l`` of the ring *flown* at ``i``, each replaced by its
:func:`~gcs.planning.patterns.outline.outer_outline`: runs of vertices that lie within a pocket
of a chord become the chord. A chord only moves the ring outwards, towards the ring before it
(by at most ``pocket`` lane widths), so consecutive rings stay at most a lane apart and their
images meet: no gap opens between them, the pockets are flown twice (overlap), and the ring
after a chorded one is a straight offset of it, so a staircase is repeated on one or two rings
instead of all. Inward moves (``bulge``, a small fraction of the lane) are the only gaps. Ring 1
keeps its pockets under half a lane: it stays in the region and its image still reaches the
boundary.

Where the rings inside a ring would cost more items than lanes back and forth over its inside
(rings of many obtuse corners: each costs a waypoint and a turn image per corner, two lanes'
worth of width), :func:`lanes_cores` picks the back-and-forth core instead.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from gcs.planning.geometry import polygon_pieces, ring_array
from gcs.planning.items import turn_count
from gcs.planning.patterns.boustrophedon import boustrophedon
from gcs.planning.patterns.offsets import Levels
from gcs.planning.patterns.outline import outer_outline

FIRST_POCKET = 0.45  # of the lane: ring 1's chords (flown over the region, not beyond it)
POCKET = 0.95  # of the lane: deeper rings' chords (stay inside the ring before)
BULGE = 0.02  # of the lane: how far a chord may cut inside the offset (a gap that wide)


def _chorded(piece: Polygon, parent: Polygon, l: float, pocket: float, bulge: float) -> Polygon:
    """``piece`` with chords over its pockets (at most ``pocket`` lane widths deep), or
    ``piece`` itself where the chorded ring would leave ``parent``."""
    out = outer_outline(piece, l, pocket, bulge, min_gain=1)
    if out is piece or not parent.buffer(1e-6 * max(1.0, parent.length)).contains(out):
        return piece
    return out


def chorded_levels(
    region: Polygon,
    lane_width: float,
    join: str = "mitre",
    first_pocket: float = FIRST_POCKET,
    pocket: float = POCKET,
    bulge: float = BULGE,
) -> Levels:
    """The ring tree (levels, children) of ``region``: ring 1 its offset at ``l/2``, each
    deeper ring the offset at ``l`` of its parent ring, all chorded (module docstring)."""
    l = float(lane_width)
    min_area = 1e-4 * l * l
    first = polygon_pieces(region.buffer(-0.5 * l, quad_segs=4, join_style=join), min_area)
    levels = [[_chorded(p, region, l, first_pocket, bulge) for p in first]]
    children: list[list[list[int]]] = []
    while levels[-1]:
        nxt: list[Polygon] = []
        kids: list[list[int]] = []
        for ring in levels[-1]:
            inner = polygon_pieces(ring.buffer(-l, quad_segs=4, join_style=join), min_area)
            kids.append(list(range(len(nxt), len(nxt) + len(inner))))
            nxt.extend(_chorded(p, ring, l, pocket, bulge) for p in inner)
        children.append(kids)
        levels.append(nxt)
    levels.pop()  # the empty level that ended the loop
    return levels, children


def _ring_items(piece: Polygon) -> int:
    """Waypoints and turn images of flying once around ``piece``."""
    ring = ring_array(piece)
    closed = np.vstack([ring, ring[:2]])
    return len(ring) + turn_count(closed)


def _lanes_items(piece: Polygon, l: float) -> int:
    """Waypoints and turn images of flying back and forth over ``piece`` inside its ring."""
    core = piece.buffer(-0.5 * l, join_style="mitre")
    total = 0
    for part in polygon_pieces(core, 1e-3 * l * l):
        lanes = boustrophedon(part, l, np.asarray(part.exterior.coords[0]), patch=False)
        total += len(lanes) + turn_count(lanes)
    return total


def lanes_cores(levels, children, l: float, bias: float) -> frozenset:
    """The pieces (level, index) whose inside costs fewer items back and forth than by the
    rings inside them, the rings favoured by ``bias`` (lanes chosen when ``bias`` x their
    items < the rings' items), outermost first (none inside another). The ring of a chosen
    piece is still flown: the spiral keeps at least its outer ring ("a back-and-forth core
    once the rings stop paying", issue 11)."""
    best: dict[tuple[int, int], int] = {}
    chosen: set[tuple[int, int]] = set()
    for lv in range(len(levels) - 1, -1, -1):
        for idx, piece in enumerate(levels[lv]):
            kids = children[lv][idx]
            rings = sum(_ring_items(levels[lv + 1][c]) + best[(lv + 1, c)] for c in kids)
            if not kids:
                best[(lv, idx)] = 0
                continue
            lanes = _lanes_items(piece, l)
            if bias * lanes < rings:
                chosen.add((lv, idx))
                best[(lv, idx)] = lanes
            else:
                best[(lv, idx)] = rings
    return frozenset(
        c for c in chosen if not any(_inside(c, o, children) for o in chosen if o != c)
    )


def _inside(c, o, children) -> bool:
    """Piece ``c`` lies in the subtree of piece ``o``."""
    lv, idx = o
    frontier = [idx]
    while lv < c[0] and frontier:
        frontier = [k for i in frontier for k in children[lv][i]]
        lv += 1
    return lv == c[0] and c[1] in frontier
