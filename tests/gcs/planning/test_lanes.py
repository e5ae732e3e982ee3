"""Back-and-forth lanes along the fastest direction, turns counted: never slower than the
minimum width, coverage kept, and only with an endurance."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gcs.mission.scenario_io import plant_scenario
from gcs.planning.coverage import coverage_fractions
from gcs.planning.geometry import min_width_direction, ring_array
from gcs.planning.lanes import fastest_lanes, hull_edges
from gcs.planning.patterns.boustrophedon import boustrophedon
from gcs.planning.planner import plan
from gcs.planning.turns import penalised_time
from gcs.planning.vehicle import VehicleProfile

PROFILE = VehicleProfile(endurance_min=25.0)


@pytest.fixture(scope="module")
def kingsmill():
    return plant_scenario(
        1, n_uavs=3, camera="boson640", altitude=30.0, overlap=(0.3, 0.6),
        options={"pattern": "boustrophedon", "assigner": "exact"},
    )  # fmt: skip


def test_the_chosen_lanes_are_faster_and_cover_as_much(kingsmill):
    l = kingsmill.lane_width
    changed = 0
    for r in kingsmill.regions:
        poly = r.shape
        entry = np.asarray(poly.centroid.coords[0])
        base = boustrophedon(poly, l, entry)
        lanes = fastest_lanes(poly, l, PROFILE)
        assert hull_edges(poly)[0][0] == pytest.approx(min_width_direction(ring_array(poly))[0])
        if lanes is None:
            continue
        changed += 1
        path = boustrophedon(poly, l, entry, lanes=lanes)
        v, a = PROFILE.speed, PROFILE.accel
        assert penalised_time(path, v, a) < penalised_time(base, v, a)
        own = coverage_fractions({"r": poly}, [path], l)["r"]
        assert own >= coverage_fractions({"r": poly}, [base], l)["r"] - 1e-6
    assert changed >= 1  # West Kingsmill has regions flown faster across their narrowest


def test_only_with_an_endurance(kingsmill):
    """Without an endurance the plan's region paths are the paper's (minimum width); with one,
    the plan is within limits and lands no later than with the minimum-width lanes would."""
    paper = plan(kingsmill)
    limited = plan(replace(kingsmill, vehicle=PROFILE))
    assert plan(replace(kingsmill, vehicle=VehicleProfile())).region_paths == paper.region_paths
    assert limited.region_paths != paper.region_paths
    assert min(limited.coverage.values()) >= 0.995
    assert limited.makespan_s >= limited.makespan_lower_bound_s


def test_a_region_the_joined_route_covers_too_little_keeps_its_path(kingsmill, monkeypatch):
    """The simplified route is measured as a whole; a region below the floor there is built
    again unsimplified (here every region: the floor set above 100 %)."""
    import gcs.planning.planner as planner

    order, raw, _ = planner.build_route(kingsmill)
    _, simple, _ = planner._simplified_route(kingsmill, order, None, raw=raw)
    assert sum(map(len, simple)) < sum(map(len, raw))  # simplification drops vertices
    monkeypatch.setattr(planner, "COVERAGE_FLOOR", 1.01)
    _, kept, _ = planner._simplified_route(kingsmill, order, None, raw=raw)
    assert [p.tolist() for p in kept] == [p.tolist() for p in raw]
