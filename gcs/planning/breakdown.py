"""Where a sortie plan's makespan goes (pure): seconds per kind of time, summed over the UAVs.

Frames and units: local ENU metres, arc length along the global route (m), seconds.

Every UAV is busy or idle until the makespan, so over the k UAVs the terms below add up to
``k x makespan`` exactly (up to rounding):

- ``coverage_s``: the route's coverage legs (segments labelled with a region) at cruise;
- ``route_transit_s``: the route's transit legs between regions, inside sorties, at cruise;
- ``out_back_s``: the straight legs from the launch point to each sortie's start and back;
- ``turns_s``: what the turns cost beyond cruise (:mod:`gcs.planning.turns`: the corners'
  penalties and the stops at both ends of each sortie);
- ``climb_land_s``: take-off, climb and landing of every sortie;
- ``swaps_s``: the battery swaps between a UAV's sorties;
- ``idle_s``: the time a UAV has landed from its last sortie before the makespan.
"""

from __future__ import annotations

import numpy as np

from gcs.planning.route import Route
from gcs.planning.vehicle import VehicleProfile

TERMS = (
    "coverage_s", "route_transit_s", "out_back_s", "turns_s", "climb_land_s", "swaps_s", "idle_s",
)  # fmt: skip


def _on_route(route: Route, a: float, b: float) -> tuple[float, float]:
    """(coverage m, transit m) of the route between arc lengths a <= b."""
    lo = np.clip(route.cum[:-1], a, b)
    hi = np.clip(route.cum[1:], a, b)
    seg = hi - lo
    cov = route.segment_region >= 0
    return float(seg[cov].sum()), float(seg[~cov].sum())


def makespan_breakdown(route: Route, sorties_per_uav, profile: VehicleProfile) -> dict:
    """``{term: seconds}`` of :data:`TERMS` over all UAVs, plus ``makespan_s`` and ``uavs`` (k);
    ``sorties_per_uav``: per UAV its list of :class:`gcs.planning.sorties.Sortie` (empty:
    idle the whole time)."""
    v = profile.speed
    out = dict.fromkeys(TERMS, 0.0)
    ends = [s[-1].end_s for s in sorties_per_uav if s]
    makespan = max(ends, default=0.0)
    for sorties in sorties_per_uav:
        for s in sorties:
            cov, tr = _on_route(route, *s.share)
            flown = s.transit_out + s.length + s.transit_back
            out["coverage_s"] += cov / v
            out["route_transit_s"] += tr / v
            out["out_back_s"] += (s.transit_out + s.transit_back) / v
            # the waypoint polyline is the route between the cut points: same length
            out["turns_s"] += s.duration_s - profile.overhead_s - flown / v
            out["climb_land_s"] += profile.overhead_s
        out["swaps_s"] += profile.swap_s * max(len(sorties) - 1, 0)
        out["idle_s"] += makespan - (sorties[-1].end_s if sorties else 0.0)
    out["makespan_s"] = makespan
    out["uavs"] = len(sorties_per_uav)
    return out
