"""BINPAT (Luna et al., Sensors 22(6):2297, 2022) and the paper's Nelder-Mead weight tuning.

Faithful to the group's public code (``SwarmingLib.py`` / ``swarm_pylib/binpat.py``), see
PAPER_NOTES §1 steps 2-4 and §2.7. Lengths in metres.

1. Waypoints ``V = route.points``; segments ``D_i = |V[i+1] - V[i]|``; ``L = sum D_i``.
2. Capacities ``cap_j = w_j * L`` (weights neither normalised nor bounded; default 1/k).
3. :func:`bin_pack_alg2`: sequential greedy split into contiguous runs of segments
   (the exact rule is in its docstring); bin 0 and trailing bins may be empty.
4. Matching: ``C[u, j] = |p_u - V[first_j]| + len_j`` (+ ``|V[end_j] - home_u|`` if ``homes``),
   minimum-**sum** assignment by :func:`scipy.optimize.linear_sum_assignment`. An empty bin
   costs 0 for everybody: the UAV matched to it stays idle (Eq. 10: idle -> 0).

Deviations from the code (quirks fixed, PAPER_NOTES §1.7): the return leg (only with
``homes``) is measured from the *end* of the bin, and an empty bin is not charged the
flight to ``V[0]``. No altitude layers / vertical term (not part of Eq. 10).
"""

from __future__ import annotations

import numpy as np

from gcs.errors import PlanningError
from gcs.planning.assign.base import Assignment, Share
from gcs.planning.assign.costs import share_costs
from gcs.planning.route import Route

_MARGIN = 16  # segments of slack around the searchsorted guess in bin_pack_alg2


def bin_pack_alg2(seg: np.ndarray, caps: np.ndarray, cum: np.ndarray | None = None) -> np.ndarray:
    """The greedy contiguous split of ``bin_pack_alg2``; returns bin bounds ``(k+1,)``.

    Bin j holds segments ``bounds[j] .. bounds[j+1]-1`` (``bounds[0] = 0``,
    ``bounds[k] = len(seg)``). The rule, per segment i in route order: with current bin c,
    running sum s (0 at the start) and ``prev = |cap_0|`` initially, ``new = s + D_i``; if
    ``|cap_c - new| > prev`` then ``c = min(c+1, k-1)`` and ``new = D_i``; segment i goes to
    bin c; ``s = new``; ``prev = |cap_c - new|``.

    Vectorised, same floating-point operations as that loop: for each bin the switch segment
    is first located with ``np.searchsorted`` on ``cum[j] + cum[j+1]`` (in exact arithmetic
    segment j > start leaves bin c iff ``D_j > 0`` and ``S_before + S_after > 2 cap_c``, a
    monotone predicate), then confirmed on a window with the *sequential* running sum of
    the loop (``np.cumsum`` from the bin's first segment), widened until it is conclusive.
    Total work O(n + k log n) per call. ``cum`` (``(n+1,)``, cumulative ``seg``) may be passed
    to save its computation.
    """
    seg = np.asarray(seg, dtype=float)
    caps = np.asarray(caps, dtype=float)
    n, k = len(seg), len(caps)
    bounds = np.full(k + 1, n, dtype=np.intp)
    bounds[0] = 0
    if cum is None:
        cum = np.concatenate(([0.0], np.cumsum(seg)))
    pair = cum[:-1] + cum[1:]
    start = 0
    for c in range(k - 1):
        cap = caps[c]
        lo = start if c == 0 else start + 1  # first segment that may leave bin c
        guess = max(int(np.searchsorted(pair, 2.0 * (cap + cum[start]), side="right")), lo)
        end = min(n, guess + _MARGIN)
        while True:
            if c == 0:
                run = np.concatenate(([0.0], np.cumsum(seg[:end])))
            else:
                run = np.cumsum(seg[start:end])
            dist = np.abs(cap - run)
            inc = dist[1:] > dist[:-1]
            if inc.any():
                switch = lo + int(np.argmax(inc))
                break
            if end >= n:
                switch = n
                break
            end = min(n, start + 2 * (end - start) + _MARGIN)
        bounds[c + 1] = switch
        if switch >= n:
            break
        start = switch
    return bounds


class _Prepared:
    """Per-route data reused by every BINPAT evaluation (one route, many weight vectors)."""

    def __init__(self, route: Route, starts: np.ndarray, homes: np.ndarray | None):
        self.route = route
        self.points = route.points
        self.seg = np.linalg.norm(np.diff(route.points, axis=0), axis=1)
        self.cum_seq = np.concatenate(([0.0], np.cumsum(self.seg)))
        self.total = float(self.cum_seq[-1])  # L, sequential sum as in the original code
        self.starts = np.asarray(starts, dtype=float).reshape(-1, 2)
        self.homes = None if homes is None else np.asarray(homes, dtype=float).reshape(-1, 2)
        self.k = len(self.starts)

    def evaluate(self, weights: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """One BINPAT run: (C, bounds, col, matrix); UAV u takes bin ``col[u]``."""
        caps = np.asarray(weights, dtype=float) * self.total
        bounds = bin_pack_alg2(self.seg, caps, self.cum_seq)
        first, last = bounds[:-1], bounds[1:]
        nonempty = last > first
        cum = self.route.cum
        length = cum[last] - cum[first]
        mat = np.linalg.norm(self.starts[:, None, :] - self.points[first][None], axis=2) + length
        if self.homes is not None:
            mat = mat + np.linalg.norm(self.homes[:, None, :] - self.points[last][None], axis=2)
        mat[:, ~nonempty] = 0.0
        from scipy.optimize import linear_sum_assignment  # 0.5-1.4 s: not at service start

        row, col = linear_sum_assignment(mat)
        cost = float(mat[row, col].max())
        return cost, bounds, col, mat

    def shares(self, bounds: np.ndarray, col: np.ndarray) -> list[Share]:
        cum = self.route.cum
        out: list[Share] = []
        for j in col:
            a, b = int(bounds[j]), int(bounds[j + 1])
            out.append((float(cum[a]), float(cum[b])) if b > a else None)
        return out


def _degenerate(route: Route, starts: np.ndarray) -> Assignment:
    """A route with no segment: the nearest UAV 'covers' the single point, the rest idle."""
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    u = int(np.argmin(np.linalg.norm(p - route.points[0], axis=1)))
    shares: list[Share] = [None] * len(p)
    shares[u] = (0.0, route.length)
    cost = float(share_costs(route, p, shares).max())
    return Assignment(shares, {"cost": cost, "weights": np.full(len(p), 1.0 / len(p))})


def _check_starts(starts) -> np.ndarray:
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        raise PlanningError("at least one UAV is needed to split the route", field="uavs")
    return p


def binpat(
    route: Route,
    starts: np.ndarray,
    weights: np.ndarray | None = None,
    homes: np.ndarray | None = None,
) -> Assignment:
    """Plain BINPAT with the given weights (default ``1/k`` each).

    ``info``: ``weights``, ``cost`` (C, m, Eq. 11 of the matched shares), ``bounds`` (bin
    bounds in segment indices, bins in route order), ``bin_of_uav`` (bin index per UAV).
    """
    p = _check_starts(starts)
    if len(route.points) < 2:
        return _degenerate(route, p)
    k = len(p)
    w = np.full(k, 1.0 / k) if weights is None else np.asarray(weights, dtype=float)
    prep = _Prepared(route, p, homes)
    cost, bounds, col, _ = prep.evaluate(w)
    info = {"weights": w, "cost": cost, "bounds": bounds, "bin_of_uav": col}
    return Assignment(prep.shares(bounds, col), info)


def binpat_nm(
    route: Route,
    starts: np.ndarray,
    homes: np.ndarray | None = None,
    maxiter_per_uav: int = 200,
) -> Assignment:
    """BINPAT with weights tuned by Nelder-Mead (the paper's method, PAPER_NOTES §2.7).

    ``minimize(f, x0=1/k each, method='Nelder-Mead', tol=1e-6, maxiter=200 k)`` with
    ``f(w) = C(BINPAT(route, starts, w))``, default initial simplex, no bounds; then BINPAT
    is rerun at ``res.x`` and the better of ``w0`` and ``res.x`` is kept (f is piecewise
    constant, so NM may stop on a plateau).

    ``info``: ``weights`` (kept), ``weights_nm`` (``res.x``), ``cost_w0`` (C with equal
    weights, m), ``cost`` (C after NM, m), ``nm_evaluations``, ``nm_iterations``,
    ``bounds``, ``bin_of_uav``.
    """
    p = _check_starts(starts)
    if len(route.points) < 2:
        out = _degenerate(route, p)
        out.info.update(cost_w0=out.info["cost"], nm_evaluations=0, nm_iterations=0)
        return out
    k = len(p)
    prep = _Prepared(route, p, homes)
    w0 = np.full(k, 1.0 / k)
    cost0, bounds0, col0, _ = prep.evaluate(w0)
    nfev, nit = 0, 0
    w_nm = w0
    if k > 1 and prep.total > 0.0:
        from scipy.optimize import minimize

        res = minimize(
            lambda w: prep.evaluate(w)[0],
            x0=w0,
            method="Nelder-Mead",
            tol=1e-6,
            options={"maxiter": maxiter_per_uav * k},
        )
        nfev, nit, w_nm = int(res.nfev), int(res.nit), np.asarray(res.x, dtype=float)
    cost, bounds, col, _ = prep.evaluate(w_nm)  # final BINPAT rerun at the optimum
    w = w_nm
    if cost0 < cost:
        cost, bounds, col, w = cost0, bounds0, col0, w0
    info = {
        "weights": w,
        "weights_nm": w_nm,
        "cost_w0": cost0,
        "cost": cost,
        "nm_evaluations": nfev,
        "nm_iterations": nit,
        "bounds": bounds,
        "bin_of_uav": col,
    }
    return Assignment(prep.shares(bounds, col), info)
