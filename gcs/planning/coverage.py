"""Coverage measured on the plan, never assumed.

covered fraction of a region = area(region ∩ union of the UAV paths buffered by lane_width / 2)
/ area(region). Two footprints:

- ``square`` (default): what a nadir camera whose square image is ``lane_width`` wide and
  aligned with the heading covers as it flies the path: the band of the path, square at its
  ends and where it doubles back (turns sharper than 150 degrees), and the outer corner of a
  turn filled as far as the image's diagonal reaches (mitre joins limited to sqrt(2) times the
  half width: a right-angle corner is covered, an acute one only partly).
- ``disk``: a round footprint (round ends and joins), the pessimistic model of PAPER_NOTES 4.4.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from gcs.planning.geometry import dedupe

FOOTPRINTS = ("square", "disk")
SQRT2 = math.sqrt(2.0)
REVERSAL_COS = -0.866  # turns sharper than 150 degrees: the image ends square there
CHUNK = 16  # legs per buffered piece


def _split_at_reversals(p: np.ndarray) -> tuple[list[np.ndarray], list[int]]:
    """``p`` cut at its reversals (turns sharper than 150 degrees), and where each piece starts."""
    d = np.diff(p, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    cuts = np.nonzero((u[:-1] * u[1:]).sum(axis=1) < REVERSAL_COS)[0] + 1
    bounds = [0, *cuts.tolist(), len(p) - 1]
    return [p[a : b + 1] for a, b in itertools.pairwise(bounds)], bounds[:-1]


def _chunks(q: np.ndarray, size: int = CHUNK) -> list[np.ndarray]:
    """``q`` cut into pieces of at most ``size`` legs, each cut at the middle of a leg (so the
    flat-ended bands of two pieces meet exactly and every turn lies inside one piece)."""
    n = len(q) - 1
    out, start, i = [], q[0], 0
    while i + size < n:
        j = i + size
        mid = (q[j - 1] + q[j]) / 2
        out.append(np.vstack([start, q[i + 1 : j], mid]))
        start, i = mid, j - 1
    out.append(np.vstack([start, q[i + 1 :]]))
    return out


def _turn_cos_cross(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cosine and cross product of consecutive unit leg directions ``u`` (one per inner vertex)."""
    u1, u2 = u[:-1], u[1:]
    return (u1 * u2).sum(axis=1), u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]


def _turn_vertices(cos: np.ndarray, cross: np.ndarray) -> np.ndarray:
    """Inner vertices (0 = the second point) where the path turns without reversing: each gets
    an outer wedge."""
    return np.nonzero((cos >= REVERSAL_COS) & (np.abs(cross) > 1e-9))[0]


def _leg_pieces(p: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Convex quadrilaterals ((k, 4, 2) each) whose union is the square footprint of polyline
    ``p``: a flat band per leg and the outer wedge of every turn (mitre, at most the image
    diagonal); and apart, the square caps where the image ends (path ends, reversals)."""
    a, b = p[:-1], p[1:]
    u = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    h = half
    out = [np.stack([a + h * n, b + h * n, b - h * n, a - h * n], axis=1)]
    u1, u2 = u[:-1], u[1:]
    cos, cross = _turn_cos_cross(u)
    rev = np.nonzero(cos < REVERSAL_COS)[0]
    ends = [(p[0], -u[0], n[0]), (p[-1], u[-1], n[-1])]
    for i in rev:
        ends += [(p[i + 1], u1[i], n[i]), (p[i + 1], -u2[i], n[i + 1])]
    caps = np.asarray(
        [[e + h * m, e + h * (m + f), e + h * (f - m), e - h * m] for e, f, m in ends]
    )
    turn = _turn_vertices(cos, cross)
    if len(turn):
        v = p[turn + 1]
        side = np.where(cross[turn] > 0, -1.0, 1.0)[:, None]  # the outer side of the turn
        o1, o2 = side * n[turn], side * n[turn + 1]
        bis = (o1 + o2) / np.linalg.norm(o1 + o2, axis=1)[:, None]
        cos_half = np.clip((bis * o1).sum(axis=1), 1e-9, 1.0)
        reach = np.minimum(h / cos_half, SQRT2 * h)[:, None]
        out.append(np.stack([v, v + h * o1, v + reach * bis, v + h * o2], axis=1))
    return np.concatenate(out), caps


def _quad_area(q: np.ndarray) -> np.ndarray:
    x, y = q[..., 0], q[..., 1]
    return 0.5 * np.abs((x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y).sum(axis=-1))


def _plausible(bufs: np.ndarray, chunks: list[np.ndarray], wedge: np.ndarray, half: float):
    """Which of the GEOS buffers ``bufs`` of ``chunks`` are right. GEOS mis-buffers some pieces
    whose legs run exactly a lane apart (their band edges coincide): too large, or with holes
    along a leg. A buffer must be valid, no larger than its quadrilaterals (:func:`_leg_pieces`:
    a band of 2 half x length per leg and the wedge of each turn inside the chunk, ``wedge``
    (k,)), and hold points 0.9 half-widths either side of each leg (at 1/4, 1/2, 3/4). All
    chunks at once: one call per check, not one per chunk."""
    k = len(chunks)
    legs = np.asarray([len(c) - 1 for c in chunks])
    a = np.concatenate([c[:-1] for c in chunks])
    b = np.concatenate([c[1:] for c in chunks])
    length = np.linalg.norm(b - a, axis=1)
    owner = np.repeat(np.arange(k), legs)
    bound = 2 * half * np.bincount(owner, weights=length, minlength=k) + wedge
    ok = shapely.is_valid(bufs) & (shapely.area(bufs) <= bound * (1 + 1e-6) + 1e-6)
    u = (b - a) / length[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    pts = np.concatenate(
        [a + t * (b - a) + s * 0.9 * half * n for t in (0.25, 0.5, 0.75) for s in (-1, 1)]
    )
    shapely.prepare(bufs)
    inside = shapely.contains_xy(bufs[np.tile(owner, 6)], pts[:, 0], pts[:, 1])
    return ok & (np.bincount(np.tile(owner, 6), weights=~inside, minlength=k) == 0)


def _wedge_areas(p: np.ndarray, quads: np.ndarray, pieces: list[list[np.ndarray]], starts):
    """Area of the turn wedges inside each chunk, from ``quads`` = ``_leg_pieces(p)[0]`` (one
    band per leg, then one wedge per turn vertex); ``pieces[k]`` are the chunks of the piece of
    ``p`` from vertex ``starts[k]`` on. :func:`_chunks` cuts legs at their middle, so a chunk's
    turns are the vertices of ``p`` it holds, with the same wedges (a piece's ends are
    reversals: no wedge)."""
    a, b = p[:-1], p[1:]
    u = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    per_vertex = np.zeros(len(p))
    per_vertex[_turn_vertices(*_turn_cos_cross(u)) + 1] = _quad_area(quads[len(p) - 1 :])
    out = []
    for chunks, first in zip(pieces, starts, strict=True):
        first += 1  # a chunk of m points holds m - 2 vertices of p
        for c in chunks:
            out.append(per_vertex[first : first + len(c) - 2].sum())
            first += len(c) - 2
    return np.asarray(out)


def _square_footprint(p: np.ndarray, half: float) -> list:
    """Buffer ``p`` in short pieces with GEOS (fast); a piece GEOS gets wrong (see _plausible)
    is replaced by the union of its quadrilaterals (exact). The pieces between reversals, each
    followed by the square caps at its ends (one GEOS call for all the chunks of ``p``)."""
    qs, starts = _split_at_reversals(p)
    pieces = [_chunks(q) for q in qs]
    chunks = [c for cs in pieces for c in cs]
    lines = shapely.linestrings(
        np.concatenate(chunks), indices=np.repeat(np.arange(len(chunks)), [len(c) for c in chunks])
    )
    bufs = shapely.buffer(lines, half, cap_style="flat", join_style="mitre", mitre_limit=SQRT2)
    quads, caps = _leg_pieces(p, half)  # caps: p's start, p's end, then two per reversal
    good = _plausible(bufs, chunks, _wedge_areas(p, quads, pieces, starts), half)
    caps = shapely.polygons(caps)
    out, i, last = [], 0, len(qs) - 1
    for k, cs in enumerate(pieces):
        for c in cs:
            fine, buf = good[i], bufs[i]
            out.append(buf if fine else robust_union(shapely.polygons(_leg_pieces(c, half)[0])))
            i += 1
        out += [caps[0 if k == 0 else 2 * k + 1], caps[1 if k == last else 2 * k + 2]]
    return out


def footprint(paths, lane_width: float, kind: str = "square"):
    """Union of the footprints of the polylines in ``paths`` (each (m, 2))."""
    half = lane_width / 2.0
    geoms = []
    for p in paths:
        p = dedupe(p)
        if len(p) == 0:
            continue
        if len(p) == 1:
            cap = "square" if kind == "square" else "round"
            geoms.append(shapely.buffer(shapely.points(p[0]), half, cap_style=cap))
        elif kind == "square":
            geoms.extend(_square_footprint(p, half))
        else:
            lines = [shapely.linestrings(c) for c in _chunks(p)]
            geoms.extend(shapely.buffer(np.asarray(lines, dtype=object), half, quad_segs=8))
    if not geoms:
        return Polygon()
    return robust_union(geoms)


def robust_union(geoms):
    """Union of polygons. GEOS's floating-point overlay can fail on nearly coincident edges
    (bands exactly a lane apart): it raises a TopologyException or returns an invalid polygon;
    then snap-rounding on a 1 µm grid, robust by construction, is used."""
    try:
        out = shapely.union_all(geoms)
        if out.is_valid:
            return out
    except shapely.errors.GEOSException:
        pass
    return shapely.union_all(shapely.make_valid(np.asarray(geoms, dtype=object)), grid_size=1e-6)


def coverage_fractions(
    regions: dict[str, Polygon], paths, lane_width: float, kind: str = "square"
) -> dict[str, float]:
    """Covered fraction (0..1) of each region by the footprint of ``paths``."""
    cover = footprint(paths, lane_width, kind)
    out = {}
    for rid, poly in regions.items():
        frac = poly.intersection(cover).area / poly.area if poly.area > 0 else 0.0
        out[rid] = float(min(1.0, max(0.0, frac)))  # clip floating-point noise
    return out
