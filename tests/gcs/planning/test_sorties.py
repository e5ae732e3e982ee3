"""Sorties: within the limits, timed consistently, makespan >= its lower bound; a profile
without an endurance that does not bind leaves today's plan unchanged, an endurance that does
not bind gets the makespan split."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely import affinity

from gcs.errors import PlanningError
from gcs.planning.planner import plan
from gcs.planning.route import polyline_length
from gcs.planning.sorties import Sortie
from gcs.planning.turns import penalised_time
from gcs.planning.types import UAV, PlanOptions, Region, Scenario
from gcs.planning.vehicle import VehicleProfile
from tests.gcs.planning.strategies import convex_polygons, l_shapes

TOL = 1e-6


@st.composite
def scenarios(draw):
    n = draw(st.integers(1, 3))
    regions = []
    for i in range(n):
        poly = draw(st.one_of(convex_polygons(25, 70), l_shapes()))
        poly = affinity.translate(poly, 90.0 * i - poly.bounds[0], 20.0 - poly.bounds[1])
        ring = tuple(map(tuple, np.asarray(poly.exterior.coords)[:-1]))
        regions.append(Region(str(i + 1), ring))
    k = draw(st.integers(1, 4))
    uavs = tuple(UAV(f"u{j + 1}", (2.0 * j, 0.0)) for j in range(k))
    opts = PlanOptions(
        pattern=draw(st.sampled_from(["spiral", "boustrophedon"])),
        assigner=draw(st.sampled_from(["exact", "binpat"])),
    )
    camera = {"trigger_distance": 6.0} if draw(st.booleans()) else None
    sc = Scenario(draw(st.floats(5.0, 10.0)), uavs, tuple(regions), options=opts, camera=camera)
    speed = draw(st.floats(3.0, 10.0))
    reserve = draw(st.floats(0.0, 0.4))
    far = max(np.hypot(x, y) for r in regions for x, y in r.polygon) + 10.0
    # enough for the farthest point and back, and some
    need_s = 60.0 + 2 * far / speed
    endurance = need_s * draw(st.floats(1.3, 4.0)) / 60.0 / (1.0 - reserve)
    profile = VehicleProfile(
        speed=speed, endurance_min=endurance, reserve=reserve,
        max_items=draw(st.integers(40, 400)), swap_min=draw(st.floats(0.0, 5.0)),
    )  # fmt: skip
    return sc, profile


def check_sorties(sc: Scenario, p, profile: VehicleProfile) -> None:
    starts = {u.id: np.asarray(u.start) for u in sc.uavs}
    for u in p.uavs:
        if u.share is None:
            assert not u.sorties
            continue
        assert u.sorties
        t = 0.0
        joined = []
        for j, s in enumerate(u.sorties):
            assert s.duration_s <= profile.usable_s + TOL  # endurance, reserve taken off
            assert s.items <= profile.max_items
            back = Sortie.from_dict(json.loads(json.dumps(s.to_dict())))
            assert back.to_dict() == s.to_dict()
            w = np.asarray(s.waypoints)
            assert s.length == pytest.approx(polyline_length(w), abs=1e-6)
            assert s.transit_out == pytest.approx(np.linalg.norm(w[0] - starts[u.id]))
            assert s.transit_back == pytest.approx(np.linalg.norm(w[-1] - starts[u.id]))
            flown = s.transit_out + s.length + s.transit_back
            # turns: at least the corners' penalties (home, waypoints, home), at most the
            # ends' bound beyond them (a full stop at both ends of the coverage path)
            turns = penalised_time([starts[u.id], *w, starts[u.id]], profile.speed, profile.accel)
            turns -= flown / profile.speed
            assert s.duration_s >= profile.duration_s(flown) + turns - TOL
            bound = 2.0 * profile.speed / profile.accel
            assert s.duration_s <= profile.duration_s(flown) + turns + bound + TOL
            assert s.energy == pytest.approx(s.duration_s / (profile.endurance_min * 60))
            assert s.start_s == pytest.approx(t)
            assert s.end_s == pytest.approx(t + s.duration_s)
            t = s.end_s + profile.swap_s
            if j:
                assert s.share[0] == pytest.approx(u.sorties[j - 1].share[1])
                assert np.allclose(w[0], joined[-1])
                joined.extend(s.waypoints[1:])
            else:
                joined.extend(s.waypoints)
        assert u.sorties[0].share[0] == pytest.approx(u.share[0])
        assert u.sorties[-1].share[1] == pytest.approx(u.share[1])
        assert np.allclose(np.asarray(joined), np.asarray(u.waypoints))
    ends = [u.sorties[-1].end_s for u in p.uavs if u.sorties]
    assert p.makespan_s == pytest.approx(max(ends))
    assert p.makespan_lower_bound_s <= p.makespan_s + TOL
    assert p.info["makespan_route_bound_s"] <= p.makespan_s + TOL


@settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
@given(scenarios())
def test_sorties_within_limits_and_makespan_above_bound(case):
    sc, profile = case
    p = plan(sc, profile)
    check_sorties(sc, p, profile)
    assert min(p.coverage.values()) >= min(plan(sc).coverage.values()) - 0.005
    d = json.loads(json.dumps(p.to_dict()))
    assert d["makespan_s"] == pytest.approx(p.makespan_s)
    assert all(
        set(s) >= {"waypoints", "length", "duration_s", "items", "energy", "start_s", "end_s"}
        for u in d["uavs"]
        for s in u["sorties"]
    )


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_a_profile_that_does_not_bind_keeps_todays_plan(case):
    sc, _ = case
    today = plan(sc)
    loose = VehicleProfile(endurance_min=None, max_items=100_000, speed=5.0)
    p = plan(sc, loose)
    assert p.info["sorties_cut"] is False
    a, b = today.to_dict(), p.to_dict()
    for d in (a, b):
        d.pop("elapsed_ms")
        d.pop("vehicle", None)
        d["info"].pop("analysis_ms")
        for u in d["uavs"]:
            for s in u["sorties"]:
                s.pop("energy")
    b["makespan_lower_bound_s"] = a["makespan_lower_bound_s"]  # the bound sees the endurance
    for key in ("makespan_bound", "makespan_route_bound_s"):
        b["info"][key] = a["info"][key]
    assert a == b
    assert all(len(u.sorties) == (1 if u.share else 0) for u in today.uavs)
    assert today.makespan_s >= today.makespan_lower_bound_s - TOL


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_an_endurance_that_does_not_bind_gets_the_makespan_split(case):
    """With an endurance the paper's one sortie each keeps to, the exact assigner still
    minimises the makespan (turns, the way back): never later than the paper's split, within
    the limits, above the bound; BINPAT keeps the paper's split. (Spiral: with an endurance
    the back-and-forth lanes may change direction, gcs.planning.lanes, and so the route.)"""
    sc, _ = case
    sc = replace(sc, options=replace(sc.options, pattern="spiral"))
    today = plan(sc)
    loose = VehicleProfile(endurance_min=600.0, max_items=100_000, speed=5.0)
    p = plan(sc, loose)
    check_sorties(sc, p, loose)
    assert p.info["sorties_cut"] is False
    assert p.makespan_s <= today.makespan_s + TOL
    if sc.options.assigner == "binpat":
        assert [u.share for u in p.uavs] == [u.share for u in today.uavs]
    elif p.info.get("split") == "makespan":
        assert p.makespan_s < today.makespan_s


def test_exact_makespan_not_worse_than_binpat_cut():
    sc = Scenario(
        5.0,
        tuple(UAV(f"u{j}", (2.0 * j, -10.0)) for j in range(3)),
        (
            Region("A", ((10, 10), (120, 10), (120, 90), (10, 90))),
            Region("B", ((150, 10), (260, 20), (250, 110), (160, 100))),
        ),
        options=PlanOptions(assigner="exact"),
    )
    prof = VehicleProfile(endurance_min=6.0, max_items=150)
    ex = plan(sc, prof)
    bp = plan(Scenario(sc.lane_width, sc.uavs, sc.regions, options=PlanOptions()), prof)
    check_sorties(sc, ex, prof)
    check_sorties(sc, bp, prof)
    assert ex.info["sorties"] > 3
    assert ex.makespan_s <= bp.makespan_s + 0.1
    assert ex.makespan_s >= ex.makespan_lower_bound_s


def test_unreachable_point_is_a_planning_error():
    sc = Scenario(
        5.0, (UAV("u1", (0.0, 0.0)),), (Region("A", ((900, 0), (960, 0), (960, 40), (900, 40))),)
    )
    with pytest.raises(PlanningError) as err:
        plan(sc, VehicleProfile(endurance_min=3.0, speed=5.0))
    assert err.value.field == "options.vehicle.endurance_min"
    assert math.isfinite(plan(sc, VehicleProfile(endurance_min=30.0)).makespan_s)


def test_improved_cut_is_within_limits_and_not_slower_than_greedy():
    from gcs.planning.items import ItemModel
    from gcs.planning.planner import build_route
    from gcs.planning.sorties import SortieCutter

    sc = Scenario(
        6.0,
        (UAV("u1", (0.0, -10.0)),),
        (
            Region("A", ((10, 10), (200, 10), (200, 150), (10, 150))),
            Region("B", ((260, 40), (400, 60), (380, 200), (270, 180))),
        ),
    )
    _, _, route = build_route(sc)
    prof = VehicleProfile(endurance_min=5.0, max_items=120, speed=6.0)
    cutter = SortieCutter(route, np.array([[0.0, -10.0]]), prof, ItemModel(camera=True))
    greedy = cutter.greedy_cut(0, 0.0, route.length)
    better = cutter.cut(0, 0.0, route.length)
    assert len(greedy) >= 3
    assert better[0][0] == 0.0 and better[-1][1] == pytest.approx(route.length)
    for (_, e), (s, _) in itertools.pairwise(better):
        assert e == s

    def total(cuts):
        return sum(float(cutter.duration(0, s, e)) for s, e in cuts) + prof.swap_s * len(cuts)

    assert total(better) <= total(greedy) + 1e-9
    for s in cutter.sorties(0, 0.0, route.length):
        assert s.duration_s <= prof.usable_s + TOL and s.items <= prof.max_items


@given(st.integers(2, 40), st.integers(0, 2**31 - 1))
@settings(max_examples=200, deadline=None)
def test_the_heap_shortest_cut_equals_relaxing_every_edge(n, seed):
    """SortieCutter.improve's shortest path over cut candidates (a heap, O(n log n)) against
    the plain O(n^2) relaxation of every edge i -> j <= last[i], on random costs and reaches."""
    from gcs.planning.sorties import _shortest_cut

    rng = np.random.default_rng(seed)
    g, c = rng.uniform(0, 100, n), rng.uniform(0, 100, n)
    last = np.array([min(n - 1, i + int(rng.integers(0, 6))) for i in range(n)])
    best = np.full(n, np.inf)
    best[0] = 0.0
    for i in range(n - 1):
        for j in range(i + 1, last[i] + 1):
            best[j] = min(best[j], best[i] + g[i] + c[j])
    prev = _shortest_cut(g, c, last)
    for j in range(1, n):
        assert (prev[j] >= 0) == bool(np.isfinite(best[j]))
    # the path found costs the optimum
    if prev[-1] >= 0:
        cost, j = 0.0, n - 1
        while j > 0:
            i = prev[j]
            assert i < j <= last[i]
            cost, j = cost + g[i] + c[j], i
        assert cost == pytest.approx(best[-1], rel=1e-12)
