"""The radial makespan bound: its claim on random sorties, its far areas, and never above a
real plan of a plant far from the launch points (where it is the bound that binds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import LineString, Polygon

from gcs.planning.makespan import makespan_lower_bound
from gcs.planning.planner import plan
from gcs.planning.radial_bound import far_areas, radial_bound, sortie_time
from gcs.planning.types import UAV, PlanOptions, Region, Scenario
from gcs.planning.vehicle import VehicleProfile
from tests.gcs.planning.strategies import convex_polygons

TOL = 1e-6


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.integers(0, 2**31 - 1),
    st.floats(4.0, 15.0),
    st.floats(0.0, 1.0),
    st.integers(1, 12),
)
def test_claim_on_random_sorties(seed, l, frac, n):
    """L >= 2 r' + g / l - pi l / 4 for a closed path from the launch point covering g > 0 of
    the plant beyond r (footprint: the path buffered by l / 2, a polygon inside the disk
    footprint, so g is never overstated and the check is a consequence of the claim)."""
    rng = np.random.default_rng(seed)
    home = np.zeros(2)
    plant = Polygon([(100, -60), (260, -60), (260, 90), (100, 90)])
    wps = rng.uniform([60, -90], [300, 120], size=(n, 2))
    path = LineString(np.vstack([home, wps, home]))
    near = float(shapely.distance(shapely.Point(home), plant))
    far = float(np.hypot(260, 90))
    r = near + frac * (far - near)
    beyond = plant.difference(shapely.Point(home).buffer(r, quad_segs=64))
    g = path.buffer(l / 2, quad_segs=64).intersection(beyond).area
    if g <= 1e-6:
        return
    assert path.length >= 2 * max(0.0, r - l / 2) + g / l - math.pi * l / 4 - TOL


def test_far_areas_never_exceed_the_true_area_and_shrink():
    plant = shapely.union_all(
        [
            Polygon([(50, 0), (400, 0), (400, 80), (50, 80)]),
            Polygon([(0, 200), (90, 420), (0, 420)]),
        ]
    )
    homes = np.array([[-30.0, -40.0], [-28.0, -40.0]])
    radii = np.linspace(0.0, 700.0, 40)
    f = far_areas(plant, homes, radii)
    assert f[0] == pytest.approx(plant.area)
    assert np.all(np.diff(f) <= 1e-6) and f[-1] == pytest.approx(0.0, abs=1e-6)
    # a fine inscribed polygon leaves a little more than the disk does: an upper end
    for r, fr in zip(radii, f, strict=True):
        disks = shapely.union_all([shapely.Point(h).buffer(r, quad_segs=256) for h in homes])
        assert fr <= plant.difference(disks).area + 1e-6


def test_sortie_time_by_hand():
    """A far strip: 4 sorties forced, each paying 2 r' out and back."""
    prof = VehicleProfile(speed=5.0, endurance_min=25.0, reserve=0.2, swap_min=3.0)
    l, r, G = 10.0, 505.0, 170_000.0
    t, m = sortie_time(G, r, l, prof)
    a = (1200.0 - 60.0) * 5.0
    cap = l * (a - 1000.0) + math.pi * l * l / 4
    assert m == math.ceil(G / cap) == 4
    assert t == pytest.approx(4 * 60 + 3 * 180 + (4 * (1000 - math.pi * l / 4) + G / l) / 5)
    assert sortie_time(0.0, r, l, prof) == (0.0, 0)
    assert sortie_time(G, 3000.0, l, prof) == (0.0, 0)  # beyond any sortie's reach


@st.composite
def far_plants(draw):
    n = draw(st.integers(1, 3))
    dx, dy = draw(st.floats(150.0, 500.0)), draw(st.floats(-200.0, 200.0))
    regions = []
    for i in range(n):
        poly = draw(convex_polygons(30, 80))
        poly = affinity.translate(poly, dx + 100.0 * i - poly.bounds[0], dy - poly.bounds[1])
        ring = tuple(map(tuple, np.asarray(poly.exterior.coords)[:-1]))
        regions.append(Region(str(i + 1), ring))
    k = draw(st.integers(1, 3))
    uavs = tuple(UAV(f"u{j + 1}", (2.0 * j, 0.0)) for j in range(k))
    opts = PlanOptions(pattern=draw(st.sampled_from(["spiral", "boustrophedon"])))
    sc = Scenario(draw(st.floats(6.0, 10.0)), uavs, tuple(regions), options=opts)
    far = max(np.hypot(x, y) for r in regions for x, y in r.polygon) + 10.0
    speed = draw(st.floats(4.0, 8.0))
    need_s = 60.0 + 2 * far / speed
    prof = VehicleProfile(
        speed=speed, endurance_min=need_s * draw(st.floats(1.4, 3.0)) / 60.0 / 0.8,
        swap_min=draw(st.floats(0.0, 4.0)),
    )  # fmt: skip
    return sc, prof


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
@given(far_plants())
def test_never_above_a_real_plan(case):
    sc, prof = case
    p = plan(sc, prof)
    b = p.info["makespan_bound"]
    assert b["radial"] <= p.makespan_s + TOL
    assert p.makespan_lower_bound_s == pytest.approx(
        max(b["capacity"], b["farthest_region"], b["radial"])
    )
    assert p.makespan_lower_bound_s <= p.makespan_s + TOL
    assert max(len(u.sorties) for u in p.uavs) >= b["sorties_min"]


def test_binds_for_a_far_plant():
    """Far from the launch points, every sortie's way out and back counts: the radial term
    is above the older ones."""
    ring = ((600.0, 0.0), (1400.0, 0.0), (1400.0, 300.0), (600.0, 300.0))
    regions = [Polygon(ring)]
    prof = VehicleProfile(speed=5.0, endurance_min=25.0)
    starts = np.array([[0.0, 0.0], [2.0, 0.0]])
    b = makespan_lower_bound(regions, starts, 10.0, prof)
    assert b["radial"] > max(b["capacity"], b["farthest_region"]) * 1.05
    assert b["lower_bound"] == b["radial"]
    assert radial_bound(regions, starts, 10.0, prof)["radius"] >= 590.0


def test_every_sortie_pays_its_stops():
    """The bound counts the stops F = 3 v / a every sortie pays whatever it flies: with one
    sortie per UAV it moves by exactly the change of F (each argument has one c0 + F)."""
    from gcs.planning.makespan import with_stops

    regions = [Polygon([(40, 20), (160, 20), (160, 110), (40, 110)])]
    starts = np.array([[0.0, 0.0], [2.0, 0.0]])
    prof = VehicleProfile(endurance_min=None, speed=5.0, accel=2.5)
    fast = VehicleProfile(endurance_min=None, speed=5.0, accel=50.0)
    assert with_stops(prof).overhead_s == pytest.approx(prof.overhead_s + 3 * 5.0 / 2.5)
    b = makespan_lower_bound(regions, starts, 8.0, prof)
    f = makespan_lower_bound(regions, starts, 8.0, fast)
    assert b["sorties_min"] == f["sorties_min"] == 1
    assert b["lower_bound"] - f["lower_bound"] == pytest.approx(3 * 5.0 / 2.5 - 3 * 5.0 / 50.0)
