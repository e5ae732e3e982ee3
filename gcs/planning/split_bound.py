"""A lower bound on the makespan of any sortie plan along *this* route that keeps the balance
(seconds): the min-max contiguous split of :mod:`gcs.planning.assign.exact`, run on a per-part
time that no real cutting into sorties can beat.

Frames and units: local ENU metres, arc length along the route (m), times in s.

:mod:`gcs.planning.route_bound` bounds the mean of the UAVs' times with every cut placed where
it costs least, wherever that leaves the balance; with one sortie per UAV it misses most of
the return legs. Here each UAV flies one contiguous part ``[a, b]`` (the planner's solution
space). Flown in m sorties of at most ``A = (usable_s - climb_s - land_s) * speed`` metres,
the part costs at least ``D = d(a) + (b - a) + d(b)`` metres (``d``: distance from the UAV's
launch point) plus ``2 delta`` per interior cut (``delta``: the least distance from the
launch point to the part), so ``m >= (D - 2 delta) / (A - 2 delta)`` when ``D > A``, and

    time >= m c0 + (m - 1) swap + (D + 2 (m - 1) delta) / v,

increasing in D, delta and m. On a coarse grid ``g_0 = 0 < ... < g_n = L`` of route vertices,
a part starting in ``(g_{i-1}, g_i]`` and ending in ``[g_j, g_{j+1})`` has ``D >= g_j - g_i +
d(g_i) + d(g_j)`` (``s - d(s)`` and ``s + d(s)`` are non-decreasing, P being 1-Lipschitz) and
``delta >=`` the least distance to the route over cells ``i - 1 .. j`` (exact per segment):
``t(i, j)``, below the time of every such part. A UAV starting in cell i can then end no later
than ``g_{j+1}`` for the last j with ``t(i, j) <= T``; the running maximum over i makes that
reach non-decreasing, an over-estimate of the real one, so the subset DP finding no split at T
proves that no plan along the route lands by T. Bisection on T. Exact DP only (k <= 14: the
beam could miss a split and overstate the bound), else 0.

Turns (as :class:`gcs.planning.sorties.SortieCutter` times them): each sortie pays the stops
``F`` (m at cruise) and the penalty of every route vertex strictly inside its interval. The
part contains the vertices strictly between ``g_i`` and ``g_j`` (``a <= g_i``, ``b >= g_j``),
penalties ``Q_in``, and its ``m - 1`` interior cuts leave at most one vertex each unpaid (at
most ``p_max``, the largest penalty): the sorties pay ``>= Q_in - (m - 1) p_max + m F``. So
``D`` above becomes ``D + Q_in + m F - (m - 1) p_max`` (``m F - (m - 1) p_max`` grows with m,
as ``F >= p_max``: one more sortie still costs time), the sorties flying ``<= A`` each gives
``m >= (D + Q_in + p_max - 2 delta) / (A - F + p_max - 2 delta)``, and ``m = 1`` needs
``D + Q_in + F <= A``. ``t(i, j)`` keeps its monotonicity (Q_in grows with j, shrinks with i).
"""

from __future__ import annotations

from math import comb

import numpy as np

from gcs.planning.assign.exact import EXACT_MAX_LAYER, _feasible, _Workspace
from gcs.planning.bisect import bisect_feasible
from gcs.planning.route import Route
from gcs.planning.route_bound import _segment_distance
from gcs.planning.sorties import corner_penalties_m, sortie_stops_m
from gcs.planning.vehicle import VehicleProfile

GRID = 300  # cells of the coarse grid
TOL_S = 0.05  # bisection tolerance (the bound is the infeasible end: still a bound)


def part_times(route: Route, home, profile: VehicleProfile, grid: np.ndarray) -> np.ndarray:
    """``t[i, j]`` (s), (n + 1, n + 1) for the grid vertex indices ``grid`` (n + 1 of them):
    below the time of any part starting in cell i (exactly 0 for i = 0) and ending in cell j
    (exactly L for j = n); inf where no part can be flown, on the lower triangle too."""
    pts, cum = route.points, route.cum
    g = cum[grid]
    n = len(grid) - 1
    h = np.asarray(home, float)
    d = np.linalg.norm(pts[grid] - h, axis=1)
    seg = _segment_distance(pts, h[None, :])
    cell = np.minimum.reduceat(seg, grid[:-1]) if n > 0 else np.zeros(0)
    v, c0, sw = profile.speed, profile.overhead_s, profile.swap_s
    A = (profile.usable_s - c0) * v
    i = np.arange(n + 1)[:, None]
    j = np.arange(n + 1)[None, :]
    D = np.maximum(0.0, g[j] - g[i] + d[i] + d[j])
    pen = corner_penalties_m(route, profile)
    stops, p_max = sortie_stops_m(profile), float(pen.max(initial=0.0))
    Qc = np.concatenate([[0.0], np.cumsum(pen)])  # Qc[t]: vertices < t
    # vertices grid[i] + 1 .. grid[j] - 1 (none for j <= i)
    q_in = np.maximum(0.0, Qc[grid[j]] - Qc[np.minimum(grid[i] + 1, len(pen))])
    # delta over cells max(i - 1, 0) .. min(j, n - 1): prefix minima from each start cell
    lo = np.maximum(i[:, 0] - 1, 0)
    delta = np.full((n + 1, n + 1), np.inf)
    for r in range(n + 1):
        run = np.minimum.accumulate(cell[lo[r] :]) if n > 0 else np.zeros(0)
        cols = np.arange(n + 1)
        idx = np.clip(np.minimum(cols, n - 1) - lo[r], 0, None)
        delta[r] = run[np.minimum(idx, len(run) - 1)] if len(run) else 0.0
    if np.isinf(A):
        m = np.ones_like(D)
    else:
        den = A - stops + p_max - 2 * delta
        with np.errstate(divide="ignore", invalid="ignore"):
            need = np.ceil((D + q_in + p_max - 2 * delta) / den - 1e-12)
        m = np.where(D + q_in + stops <= A, 1.0, np.where(den > 0, np.maximum(need, 1.0), np.inf))
    with np.errstate(invalid="ignore"):
        paid = np.maximum(0.0, q_in - (m - 1) * p_max) + m * stops
        t = m * c0 + (m - 1) * sw + (D + paid + 2 * (m - 1) * delta) / v
    t = np.where(np.isfinite(m), t, np.inf)
    return np.where(j >= i - 1, t, np.inf)


def split_makespan_bound(
    route: Route, homes, profile: VehicleProfile, upper: float, grid_cells: int = GRID
) -> float:
    """The bound (s) for the UAVs launching at ``homes`` (k, 2); ``upper``: the makespan of a
    real plan along the route (bisection's upper end). 0 for k > 14 or a one-point route."""
    homes = np.asarray(homes, float).reshape(-1, 2)
    k = len(homes)
    n_pts = len(route.points)
    if k == 0 or n_pts < 2 or comb(k, k // 2) > EXACT_MAX_LAYER or not np.isfinite(upper):
        return 0.0
    grid = np.unique(np.linspace(0, n_pts - 1, min(grid_cells, n_pts - 1) + 1).astype(int))
    g = route.cum[grid]
    n = len(grid) - 1
    times = np.stack([part_times(route, h, profile, grid) for h in homes])  # (k, n+1, n+1)
    ends = np.concatenate([g[1:], [route.length]])  # sup of an end in cell j
    ws = _Workspace(k)

    def reach_table(T: float) -> np.ndarray:
        ok = times <= T
        last = np.where(ok.any(axis=2), n - np.argmax(ok[:, :, ::-1], axis=2), -1)  # (k, n+1)
        r = np.where(last >= 0, ends[np.maximum(last, 0)], 0.0)
        return np.maximum.accumulate(r, axis=1)

    def feasible(T: float) -> bool:
        table = reach_table(T)

        def reach(front, cost):
            # the cell (g_{i-1}, g_i] of each frontier; rounding errs to the later cell,
            # whose reach is no smaller
            cell = np.clip(np.searchsorted(g, front + 1e-9, side="left"), 0, n)
            return np.maximum(front[:, None], table[:, cell].T)

        return _feasible(route, homes, T, None, ws, reach_fn=reach) is not None

    lo, hi = 0.0, float(upper)
    if not feasible(hi):  # cannot be, by construction; never claim more than the plan
        return 0.0
    lo, _ = bisect_feasible(feasible, lo, hi, TOL_S)
    return lo
