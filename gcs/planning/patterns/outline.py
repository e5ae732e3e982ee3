"""A few-vertex outline around a many-vertex region, for the spiral (waypoint economy, issue 11).

Frames and units: local ENU metres.

OpenStreetMap traces PV arrays as staircases (one step per row of tables), so the inward offsets
of the spiral repeat every step on every ring: two or three waypoints per step and ring, and a
turn image at each. Back-and-forth lanes, parallel to the steps, do not see them. The spiral is
therefore flown around :func:`outer_outline`: the region's ring with every run of vertices that
lies within ``pocket`` inside a chord (and at most ``bulge`` outside it) replaced by the chord.
The chords only add *pockets* outside the region (the triangles between a staircase's tips), so
the outline contains the region up to ``bulge``; a ring flown ``l/2`` inside the outline stays
in the region while ``pocket < l/2``, and its image reaches the region's boundary. The pockets
it flies over cost ``area(outline - region) / l`` of path; the caller keeps the old spiral when
the new one leaves the region or covers less.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from gcs.planning.geometry import drop_collinear, ring_array

POCKET_FRACTION = 0.5  # of the lane width: deepest pocket a chord may add (ring 1 stays in)
BULGE_FRACTION = 0.02  # of the lane width: how far a vertex may stick out of a chord
MIN_GAIN = 2  # vertices the outline must save to be worth using
MAX_SPAN = 64  # vertices a chord may skip (bounds the scan: O(n * MAX_SPAN) chord tests)


def _farthest_chord(pts: np.ndarray, i: int, stop: int, pocket: float, bulge: float) -> int:
    """The largest j in i+2..stop for which chord i -> j holds, else i + 1. A chord holds when
    the vertices strictly between i and j (cyclic, CCW ring) lie on its inner side within
    ``pocket`` m, at most ``bulge`` m outside, and project onto it. Every chord from i is tested
    at once, as a (chords x vertices) array."""
    n = len(pts)
    js = np.arange(i + 2, stop + 1)
    if len(js) == 0:
        return i + 1
    a = pts[i % n]
    ks = np.arange(i + 1, js[-1])  # the vertices some chord passes over
    q = pts[ks % n] - a
    d = pts[js % n] - a
    ln = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (d[:, :1] * q[None, :, 1] - d[:, 1:] * q[None, :, 0]) / ln[:, None]
        t = (q[None, :, 0] * d[:, :1] + q[None, :, 1] * d[:, 1:]) / (ln * ln)[:, None]
    bad = (inner > pocket) | (inner < -bulge) | (t < -1e-9) | (t > 1 + 1e-9)
    ok = ~(bad & (ks[None, :] < js[:, None])).any(axis=1) & (ln >= 1e-9)
    hit = np.nonzero(ok)[0]
    return int(js[hit[-1]]) if len(hit) else i + 1


def outer_outline(
    region: Polygon,
    lane_width: float,
    pocket_fraction: float = POCKET_FRACTION,
    bulge_fraction: float = BULGE_FRACTION,
    min_gain: int = MIN_GAIN,
) -> Polygon:
    """The region's outline with staircase runs replaced by chords (see module docstring); the
    region itself when fewer than ``min_gain`` vertices are saved or the result is not a valid
    polygon containing the region up to the bulge. Holes are not handled (the region is
    returned)."""
    if region.interiors:
        return region
    pts = drop_collinear(ring_array(region))
    n = len(pts)
    if n < 3 + min_gain:
        return region
    l = float(lane_width)
    pocket, bulge = pocket_fraction * l, bulge_fraction * l
    # Start at the vertex farthest from the centroid: a tip, which every chord keeps.
    c = np.asarray(region.centroid.coords[0])
    s0 = int(np.argmax(np.linalg.norm(pts - c, axis=1)))
    keep = [s0]
    i = s0
    while i < s0 + n:
        # the farthest vertex a chord from i may reach (a reflex corner may fail where the
        # next tip passes: scan ahead, not only while it holds)
        j = _farthest_chord(pts, i, min(s0 + n, i + MAX_SPAN), pocket, bulge)
        keep.append(j)
        i = j
    out = pts[np.asarray(keep[:-1]) % n]
    if len(out) < 3 or len(out) > n - min_gain:
        return region
    poly = Polygon(out)
    if not poly.is_valid:
        return region
    if region.difference(poly).area > bulge * region.length + 1e-9:
        return region
    return poly
