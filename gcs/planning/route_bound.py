"""A lower bound on the makespan of any sortie plan that flies *this* route (seconds).

Route-specific, like C*_split for the paper's cost: it bounds every plan whose sorties each fly
one interval of the global route (arc length [s, e]), the intervals tiling [0, L], whatever the
split among the UAVs and the cut positions (the planner's whole solution space); not other
routes. :mod:`gcs.planning.makespan` bounds the problem itself.

Argument. With N sorties, interval boundaries ``0 = x_0 < x_1 < ... < x_N = L``. Sortie j
flies ``|h - P(x_{j-1})| + (x_j - x_{j-1}) + |P(x_j) - h|`` metres, at most
``a = (usable_s - climb_s - land_s) * speed``. Let ``dmin_i`` be the distance from the nearest
launch point to route segment i: an interior boundary in segment i costs ``>= 2 dmin_i``
(the end of one sortie, the start of the next), and a sortie from segment i to segment j is
only possible if ``dmin_i + max(0, cum_j - cum_{i+1}) + dmin_j <= a`` (necessary). A DP over
the segment of each boundary gives ``E_N``, the least boundary cost of N sorties. Summed over
the UAVs, the flight time is ``>= N c0 + (L + d_0 + d_L + E_N) / v``; at most
``u = min(N, k)`` UAVs fly, so the swaps take ``>= (N - u) sw`` and the makespan is at least
the mean of the flying UAVs' times (the sum over u), and at least what the busiest UAV's
``ceil(N / k)`` sorties take with no distance. The bound is the least
of ``max(mean, busiest)`` over the feasible N.

Turns (:mod:`gcs.planning.turns`, as :class:`gcs.planning.sorties.SortieCutter` times them):
every sortie pays the stops ``F`` (m at cruise, :func:`gcs.planning.sorties.sortie_stops_m`)
and the turn penalty of every route vertex strictly inside its interval. The N intervals tile
[0, L] and a boundary is one point, so at most ``N - 1`` vertices (one per interior boundary)
go unpaid: the sorties pay at least ``Q - (sum of the N - 1 largest penalties)`` of the
penalties ``Q`` of the whole route, and ``N F``; and a sortie flies at most ``a - F`` metres
besides its turns (the feasibility test runs with ``a - F``).
"""

from __future__ import annotations

import math

import numpy as np

from gcs.planning.route import Route
from gcs.planning.sorties import corner_penalties_m, sortie_stops_m
from gcs.planning.vehicle import VehicleProfile

MAX_SORTIES = 200


def _segment_distance(points: np.ndarray, homes: np.ndarray) -> np.ndarray:
    """Per segment of the polyline ``points``: distance from the nearest home (m)."""
    a, b = points[:-1], points[1:]
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-18)
    out = np.full(len(a), np.inf)
    for h in homes:
        t = np.clip(((h - a) * d).sum(axis=1) / dd, 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(a + t[:, None] * d - h, axis=1))
    return out


def route_makespan_bound(route: Route, homes, profile: VehicleProfile) -> float:
    """The bound (s); 0 for a route of one point."""
    homes = np.asarray(homes, dtype=float).reshape(-1, 2)
    k = len(homes)
    pts, cum = route.points, route.cum
    total = route.length
    v, c0, sw = profile.speed, profile.overhead_s, profile.swap_s
    if len(pts) < 2 or k == 0:
        return 0.0
    d0 = float(np.linalg.norm(homes - pts[0], axis=1).min())
    dl = float(np.linalg.norm(homes - pts[-1], axis=1).min())
    stops = sortie_stops_m(profile)
    a = (profile.usable_s - c0) * v - stops
    pen = np.sort(corner_penalties_m(route, profile))[::-1]
    unpaid = np.concatenate([[0.0], np.cumsum(pen)])  # the n - 1 largest: unpaid[n - 1]

    def value(n: int, extra: float) -> float:
        used = min(n, k)  # at most this many UAVs fly: the mean is over them
        turns = n * stops + max(0.0, float(unpaid[-1] - unpaid[min(n - 1, len(pen))]))
        mean = (n * c0 + (n - used) * sw + (total + d0 + dl + extra + turns) / v) / used
        m = math.ceil(n / k)
        return max(mean, m * c0 + (m - 1) * sw)

    if math.isinf(a):  # one sortie per flying UAV, 1..k of them, cuts anywhere
        return min(value(n, 0.0) for n in range(1, k + 1))
    dmin = _segment_distance(pts, homes)
    n = len(dmin)
    best = value(1, 0.0) if d0 + total + dl <= a + 1e-9 else math.inf
    # G[j]: least boundary cost so far with the last boundary in segment j
    reach0 = d0 + cum[:-1] + dmin <= a + 1e-9  # first sortie from 0 to segment j
    g = np.where(reach0, 2.0 * dmin, np.inf)
    end_ok = dmin + (total - cum[1:]) + dl <= a + 1e-9
    # band of possible (i, j = i + off) pairs, built once
    offsets, masks = [], []
    for off in range(n):
        span = np.maximum(0.0, cum[off:n] - cum[1 : n - off + 1])
        ok = dmin[: n - off] + span + dmin[off:] <= a + 1e-9
        if not ok.any():
            if (span > a).all():
                break
            continue
        offsets.append(off)
        masks.append(ok)
    for sorties in range(2, MAX_SORTIES + 1):
        if not np.isfinite(g).any():
            break
        e = float(np.where(end_ok, g, np.inf).min())
        if np.isfinite(e):
            best = min(best, value(sorties, e))
        if sorties >= k and value(sorties + 1, 0.0) >= best:
            break  # from k sorties on, more cost more whatever the transit
        new = np.full(n, np.inf)
        for off, ok in zip(offsets, masks, strict=True):
            cand = np.where(ok, g[: n - off], np.inf)
            np.minimum(new[off:], cand, out=new[off:])
        g = new + 2.0 * dmin
    return float(best) if math.isfinite(best) else 0.0
