"""The makespan breakdown adds up to UAVs x makespan, and each term is what it says."""

from __future__ import annotations

import pytest

from gcs.planning.breakdown import TERMS
from gcs.planning.planner import plan
from gcs.planning.types import UAV, PlanOptions, Region, Scenario
from gcs.planning.vehicle import VehicleProfile

SC = Scenario(
    5.0,
    tuple(UAV(f"u{j}", (2.0 * j, -10.0)) for j in range(3)),
    (
        Region("A", ((10, 10), (120, 10), (120, 90), (10, 90))),
        Region("B", ((150, 10), (260, 20), (250, 110), (160, 100))),
    ),
    options=PlanOptions(assigner="exact"),
)


@pytest.mark.parametrize("profile", [None, VehicleProfile(endurance_min=6.0, max_items=150)])
def test_terms_add_up_to_the_fleet_time(profile):
    p = plan(SC, profile)
    b = p.info["makespan_breakdown"]
    assert b["uavs"] == 3 and b["makespan_s"] == pytest.approx(p.makespan_s)
    assert sum(b[t] for t in TERMS) == pytest.approx(3 * p.makespan_s, rel=1e-9)
    assert all(b[t] >= -1e-9 for t in TERMS)
    prof = p.vehicle or VehicleProfile()
    sorties = [s for u in p.uavs for s in u.sorties]
    assert b["climb_land_s"] == pytest.approx(len(sorties) * prof.overhead_s)
    swaps = sum(max(len(u.sorties) - 1, 0) for u in p.uavs)
    assert b["swaps_s"] == pytest.approx(swaps * prof.swap_s)
    flown = sum(s.length for s in sorties) / prof.speed
    assert b["coverage_s"] + b["route_transit_s"] == pytest.approx(flown)
    assert b["coverage_s"] > b["route_transit_s"] > 0  # two regions: one transit leg
    assert b["turns_s"] > 0
