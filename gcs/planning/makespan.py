"""A proven lower bound on the makespan of a mission flown in sorties (seconds).

Makespan: the time from the first take-off until the last UAV has landed from its last sortie,
battery swaps included. Notation: k UAVs, cruise speed v, climb + landing ``c0``, swap ``sw``,
usable flight time per sortie ``U`` (endurance with the reserve off), so a sortie flies at most
``a = (U - c0) v`` metres. Footprint model: the disk of diameter l of :mod:`gcs.planning.bounds`
(PAPER_NOTES 4.4). Item capacity is not used (the bound stays valid, only weaker).

1. **Capacity.** Let D bound the total length of all flown paths from below. A UAV flying
   m >= 1 sorties within makespan T flies ``d <= m a`` and ``T >= d / v + m c0 + (m - 1) sw``.
   Let ``m* = ceil(D / (k a))`` and ``T1 = D / (k v) + m* c0 + (m* - 1) sw``. If T < T1,
   every UAV flies less than D / k: with ``m >= m*`` sorties,
   ``d <= (T - m c0 - (m-1) sw) v < (T1 - m* c0 - (m*-1) sw) v = D / k``; with ``m < m*``,
   ``d <= m a <= (m* - 1) a < D / k``. Then the k UAVs fly less than D in total:
   contradiction. So ``T >= T1``. Two choices of D: (a) ``total`` of
   :func:`gcs.planning.bounds.lower_bound` (transit included) when every gap weight is
   >= pi l / 4 (its main case, valid for any number of paths rooted at the launch points:
   sorties are such paths); (b) always: a sortie of length L_s covers at most
   ``l L_s + pi l^2 / 4``, so ``sum (L_s + pi l / 4) >= sum A / l``: argument 1 with
   ``D = sum A / l``, ``a + pi l / 4`` and ``c0 - pi l / (4 v)`` (needs
   ``c0 + sw >= pi l / (4 v)``). T1 is the larger.
2. **Farthest region.** Someone covers at least ``A_r / k`` of region r. Each of its sorties
   that covers a part ``a_s`` of r flies out to within l/2 of r (``>= w_r``, the nearest launch
   point's distance to r minus l/2), a connected stretch covering ``a_s`` (``>= a_s / l - pi l
   / 4``), and back (``>= w_r``). One sortie is the cheapest way when an extra one costs time
   (``c0 + sw + (2 w_r - pi l / 4) / v >= 0``, checked), so
   ``T >= T2_r = c0 + (2 w_r + A_r / (k l) - pi l / 4) / v``.

3. **Radial** (:mod:`gcs.planning.radial_bound`). Far work needs sorties that fly out to it
   and back: for each radius r, some UAV covers ``f(r) / k`` of the plant beyond r from every
   launch point, in at least ``ceil`` of that over one sortie's reach sorties, each paying
   ``2 (r - l/2)`` of transit out and back: ``T3 = max_r T_r``. At r = the plant's distance
   from the launch points this charges every sortie its way out and back, with the number of
   sorties endurance forces.

**Stops and turns.** Every sortie's planned duration (:class:`gcs.planning.sorties.
SortieCutter`) counts, whatever it flies, the stops ``F = 3 v / a`` s (a start from rest at the
launch point, a full stop at its first and at its last route point, a stop back at the launch
point; :func:`gcs.planning.sorties.sortie_stops_m`), so each argument above runs with
``c0 + F`` in place of ``c0`` (and ``a = (U - c0 - F) v``). The corners' turn penalties are
not counted: a disk-footprint argument cannot force them. Under this time model a turn by phi
split into n turns of phi / n costs ``n p(phi / n)``, which tends to 0 (``p`` is quartic in a
small angle: ``p ~ 5 v phi^4 / a``), so a corner rounded by many short legs costs its extra
length and nearly no turn time; any path can be so rounded with the same length up to an
arbitrarily small amount, and the bounds here see only length (and the item capacity, which
would limit the waypoints, is not used). The turns the planner's own routes cannot avoid are
counted by the route bounds, :mod:`gcs.planning.route_bound` and
:mod:`gcs.planning.split_bound`, which hold for plans along one route.

The bound is ``max(T1, max_r T2_r, T3)``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import shapely
from shapely.geometry import Polygon

from gcs.planning.bounds import lower_bound
from gcs.planning.radial_bound import radial_bound
from gcs.planning.sorties import sortie_stops_m
from gcs.planning.vehicle import VehicleProfile


def with_stops(profile: VehicleProfile) -> VehicleProfile:
    """``profile`` with the stops ``F`` every sortie pays added to its climb (s): the overhead
    ``c0 + F`` of a sortie that flies no distance in the planner's time model."""
    return replace(profile, climb_s=profile.climb_s + sortie_stops_m(profile) / profile.speed)


def makespan_lower_bound(
    regions: list[Polygon], starts, lane_width: float, profile: VehicleProfile
) -> dict:
    """``{'lower_bound': s, 'capacity': T1, 'farthest_region': max T2_r, 'radial': T3,
    'radial_radius': m, 'sorties_min': m*}`` (seconds; ``sorties_min`` is the fewest sorties
    the busiest UAV can fly, by argument 1 or 3)."""
    l = float(lane_width)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    k = len(starts)
    if k == 0 or not regions:
        return {
            "lower_bound": 0.0, "capacity": 0.0, "farthest_region": 0.0, "radial": 0.0,
            "radial_radius": 0.0, "sorties_min": 0,
        }  # fmt: skip
    profile = with_stops(profile)
    v, c0, sw = profile.speed, profile.overhead_s, profile.swap_s
    quarter = math.pi * l / 4
    lb = lower_bound(regions, starts, l)
    per_sortie = (profile.usable_s - c0) * v
    t1, m_star = _capacity(lb["coverage"], k, v, c0 - quarter / v, sw, per_sortie + quarter)
    # with every gap >= pi l / 4, D = the bound on the total length (transit included)
    main = lb["total"] > 0 and math.isclose(
        lb["total"], lb["coverage"] - len(regions) * quarter + lb["transit"], abs_tol=1e-6
    )
    if main:
        t1b, m_b = _capacity(lb["total"], k, v, c0, sw, per_sortie)
        if t1b > t1:
            t1, m_star = t1b, m_b
    d = shapely.distance(shapely.points(starts)[:, None], np.array(regions, dtype=object)[None])
    w = np.maximum(0.0, d.min(axis=0) - l / 2)
    areas = np.array([r.area for r in regions])
    t2 = c0 + (2 * w + np.maximum(0.0, areas / (k * l) - quarter)) / v
    valid = c0 + sw + (2 * w - quarter) / v >= 0
    t2_max = float(t2[valid].max()) if valid.any() else 0.0
    rad = radial_bound(regions, starts, l, profile)
    t3 = rad["radial"]
    return {
        "lower_bound": max(t1, t2_max, t3, 0.0),
        "capacity": t1,
        "farthest_region": t2_max,
        "radial": t3,
        "radial_radius": rad["radius"],
        "sorties_min": max(m_star, rad["sorties"]),
    }


def _capacity(dist: float, k: int, v: float, c0: float, sw: float, per_sortie: float):
    """(T1, m*) of argument 1 for a total of ``dist`` m; needs ``c0 + sw >= 0``."""
    if dist <= 0 or c0 + sw < 0 or per_sortie <= 0:
        return 0.0, 0
    m = 1 if math.isinf(per_sortie) else max(1, math.ceil(dist / (k * per_sortie)))
    return dist / (k * v) + m * c0 + (m - 1) * sw, m
