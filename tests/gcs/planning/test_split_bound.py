"""The balanced route bound on the makespan: below every plan along the route, checked against
random plans cut by hand (random splits, random sortie cuts within endurance), and tight where
one sortie per UAV is the answer."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gcs.bench.generator import gen_scenario
from gcs.planning.assign.makespan import makespan_split
from gcs.planning.planner import build_route, plan
from gcs.planning.route_bound import route_makespan_bound
from gcs.planning.sorties import SortieCutter
from gcs.planning.split_bound import split_makespan_bound
from gcs.planning.vehicle import VehicleProfile

TOL = 1e-6


def _random_makespans(cutter: SortieCutter, rng, tries: int) -> list[float]:
    """Makespans of random plans along the route: a random UAV order and split, each part
    cut into sorties that end at random points short of the farthest end the limits allow."""
    k, L = len(cutter.homes), cutter.route.length
    prof = cutter.profile
    out = []
    for _ in range(tries):
        order = rng.permutation(k)[: rng.integers(1, k + 1)]
        bounds = np.concatenate([[0.0], np.sort(rng.uniform(0, L, len(order) - 1)), [L]])
        finish = []
        for u, a, b in zip(order, bounds[:-1], bounds[1:], strict=True):
            s, durs = a, []
            while s < b - 1e-9 and len(durs) < 50:
                far = float(np.asarray(cutter.sortie_end(u, s)).reshape(-1)[0])
                if far <= s + 1e-9:
                    durs = None
                    break
                e = (
                    b
                    if far >= b and rng.random() < 0.7
                    else s + rng.uniform(0.3, 1) * (min(far, b) - s)
                )
                durs.append(float(np.asarray(cutter.duration(u, s, e)).reshape(-1)[0]))
                s = e
            if durs is None or s < b - 1e-9:
                break
            assert max(durs, default=0.0) <= prof.usable_s + 1e-6
            finish.append(sum(durs) + prof.swap_s * max(len(durs) - 1, 0))
        else:
            out.append(max(finish))
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_no_random_plan_beats_the_bound(seed):
    sc = gen_scenario(seed, k=3, m=4, lane_width=10.0)
    _, _, route = build_route(sc)
    homes = np.array([u.start for u in sc.uavs])
    # endurance for about three sorties per UAV (cuts matter), enough to reach every point
    far = float(np.linalg.norm(route.points[:, None] - homes[None], axis=2).max())
    per = max(route.length / 9 / 5.0 + 150.0, 2 * far / 5.0 + 120.0)
    prof = VehicleProfile(endurance_min=per / 60 / 0.8, swap_min=2.0)
    cutter = SortieCutter(route, homes, prof)
    bound = split_makespan_bound(route, homes, prof, upper=1e7, grid_cells=60)
    spans = _random_makespans(cutter, np.random.default_rng(seed), 300)
    assert len(spans) > 50
    assert bound <= min(spans) + TOL
    best = makespan_split(cutter).info["makespan"]  # the planner's split of this route
    assert bound <= best + TOL
    old = route_makespan_bound(route, homes, prof)
    assert old <= min(spans) + TOL
    # and not vacuous: above the plan of a vehicle that (nearly) does not pay for turns, and
    # the turns the route forces count (a vehicle that brakes harder pays less for them)
    quick = replace(prof, accel=50.0)
    assert (
        max(bound, old) > 0.8 * makespan_split(SortieCutter(route, homes, quick)).info["makespan"]
    )
    assert best >= makespan_split(SortieCutter(route, homes, quick)).info["makespan"] - TOL
    assert bound > split_makespan_bound(route, homes, quick, upper=1e7, grid_cells=60) + 10.0
    assert old > route_makespan_bound(route, homes, quick) + 10.0


def test_one_sortie_each_is_bounded_by_the_balanced_split():
    """Without an endurance limit the plan is the min-max split: the bound sits just below
    it (grid cells of the route), above the unbalanced route bound."""
    sc = gen_scenario(4, k=3, m=5, lane_width=10.0)
    prof = VehicleProfile(endurance_min=None)
    p = plan(sc, prof)
    _, _, route = build_route(sc)
    homes = np.array([u.start for u in sc.uavs])
    bound = split_makespan_bound(route, homes, prof, upper=1e7)
    assert bound <= p.makespan_s + TOL
    assert bound >= route_makespan_bound(route, homes, prof) - TOL
    # the bound counts the route's turns: tight against the plan that pays them
    assert bound >= 0.97 * p.makespan_s
    assert bound > split_makespan_bound(route, homes, replace(prof, accel=50.0), upper=1e7) + 10


def test_beyond_fourteen_uavs_there_is_no_bound():
    sc = gen_scenario(1, k=15, m=3, lane_width=10.0)
    _, _, route = build_route(sc)
    homes = np.array([u.start for u in sc.uavs])
    assert split_makespan_bound(route, homes, VehicleProfile(), upper=1e7) == 0.0
