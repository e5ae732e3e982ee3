"""The cost model of the paper (Eqs. 10-12), shared by every assigner and the benchmark.

All lengths and costs are in metres (constant cruise speed, so Eq. 9 reduces to Eq. 10).

* Eq. 10, per UAV u with share [a_u, b_u] of the route (arc length):
  ``c_u = |p_u - P(a_u)| + (b_u - a_u)``  (transit from the start ``dl^u`` plus the flown share);
  an idle UAV (share ``None``) costs 0. Optional ("BINPAT-code" mode): a return leg
  ``|P(b_u) - home_u|``.
* Eq. 11: ``C = max_u c_u``.
* Eq. 12: ``CV = SD / mean * 100`` over the k individual costs (idle UAVs included, as zeros),
  population SD (``ddof=0``, numpy default; with ``ddof=1`` k=2 values would be larger by sqrt 2).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gcs.planning.assign.base import Share
from gcs.planning.route import Route


def share_costs(
    route: Route,
    starts: np.ndarray,
    shares: Sequence[Share],
    homes: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 10 for every UAV: ``(k,)`` costs in metres, in the order of ``starts``/``shares``.

    ``starts`` (k, 2) m; ``shares[u]`` = (a, b) arc lengths in m or ``None`` (idle -> 0).
    ``homes`` (k, 2) m, optional: adds the return leg |P(b) - home_u| (off by default).
    """
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    if len(shares) != len(p):
        raise ValueError(f"{len(shares)} shares for {len(p)} UAVs")
    out = np.zeros(len(p))
    active = [u for u, sh in enumerate(shares) if sh is not None]
    if not active:
        return out
    ab = np.array([shares[u] for u in active], dtype=float)
    idx = np.array(active)
    first = route.point_at(ab[:, 0])
    cost = np.linalg.norm(p[idx] - first, axis=1) + (ab[:, 1] - ab[:, 0])
    if homes is not None:
        h = np.asarray(homes, dtype=float).reshape(-1, 2)
        cost = cost + np.linalg.norm(h[idx] - route.point_at(ab[:, 1]), axis=1)
    out[idx] = cost
    return out


def mission_cost(costs) -> float:
    """Eq. 11: the mission cost C = max of the individual costs (m); 0 for no UAVs."""
    c = np.asarray(costs, dtype=float)
    return float(c.max()) if c.size else 0.0


def cv(costs) -> float:
    """Eq. 12: coefficient of variation in percent, population SD (ddof=0).

    Defined as 0.0 when every cost is 0 (nothing to balance) or there are no costs.
    """
    c = np.asarray(costs, dtype=float)
    if c.size == 0:
        return 0.0
    mean = float(c.mean())
    if mean <= 0.0:
        return 0.0
    return float(c.std(ddof=0) / mean * 100.0)


def split_lower_bound(route: Route, starts: np.ndarray) -> float:
    """A trivial lower bound (m) on C for any contiguous split of ``route`` among the UAVs.

    ``max(L / k, min_u |p_u - P(0)|)``: the k shares sum to L, and whoever flies the start
    of the route first travels there from its start position. (For L = 0 the second term is
    exact: somebody has to reach the single route point.)
    """
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("no UAVs")
    dl0 = float(np.linalg.norm(p - route.points[0], axis=1).min())
    return max(route.length / len(p), dl0)
