"""``plan(scenario) -> Plan``: order the regions, cover each, split the route among the UAVs.

Steps (PAPER_NOTES 2): UAV centroid -> visit order (Christofides) -> a coverage path per region
(spiral or back-and-forth; each starts from where the previous one left off) -> the global route
(region paths joined by straight transit legs, densified to ``wp_spacing`` so cuts can fall inside
lanes) -> the assigner's split -> per-UAV waypoints, costs (Eqs. 10-12), bounds and the measured
coverage.
"""

from __future__ import annotations

import time
from functools import partial

import numpy as np
import shapely

from gcs.errors import PlanningError
from gcs.planning import caps
from gcs.planning.assign.costs import cv as coefficient_of_variation
from gcs.planning.assign.costs import share_costs
from gcs.planning.assign.exact import exact_split
from gcs.planning.assign.makespan import makespan_split
from gcs.planning.assign.registry import get_assigner
from gcs.planning.bounds import lower_bound
from gcs.planning.breakdown import makespan_breakdown
from gcs.planning.coverage import coverage_fractions
from gcs.planning.geometry import dedupe, uav_centroid
from gcs.planning.keepout import KeepOut, cover, default_fence
from gcs.planning.lanes import fastest_lanes
from gcs.planning.order import visit_order
from gcs.planning.patterns import PATTERNS
from gcs.planning.patterns.boustrophedon import boustrophedon
from gcs.planning.route import Route, densify, polyline_length
from gcs.planning.route_bound import route_makespan_bound
from gcs.planning.simplify import COVERAGE_FLOOR, simplify_region_path
from gcs.planning.sorties import within_limits
from gcs.planning.split_bound import split_makespan_bound
from gcs.planning.sweep import sweep_orders
from gcs.planning.timing import sortie_timing
from gcs.planning.types import Plan, PlanOptions, Scenario, UAVPlan
from gcs.planning.vehicle import VehicleProfile

# The sweep orders (gcs.planning.sweep) plan the route twice more: tried only for scenarios
# whose estimated planning time (gcs.planning.caps, quiet machine) is at most this, so a plan
# near the deadline is not tripled; a size rule, not a clock, so the plan is the same anywhere.
SWEEP_MAX_ESTIMATE_S = 3.0  # the bundled plants: 0.05-1.0


def build_route(
    scenario: Scenario,
    simplify: bool = False,
    raw: list[np.ndarray] | None = None,
    order: list[int] | None = None,
    lanes: dict | None = None,
    keep: frozenset = frozenset(),
) -> tuple[list[int], list[np.ndarray], Route]:
    """Visit order (region indices), the coverage path of each region in that order, and the
    densified global route. ``simplify``: each region path loses the vertices that do not
    change it beyond a tolerance (:mod:`gcs.planning.simplify`, coverage kept; its end points
    stay, so the next region's path starts as without it). ``raw``: the paths a call without
    ``simplify`` returned for this scenario, reused instead of being computed again.
    ``order``: the visit order to use instead of the options' (region indices). ``lanes``:
    region index -> the back-and-forth lane direction to use (:mod:`gcs.planning.lanes`;
    missing or None: the minimum width). ``keep``: region indices not simplified."""
    opts = scenario.options
    l = scenario.lane_width
    starts = np.array([u.start for u in scenario.uavs], dtype=float)
    c_u = uav_centroid(starts)
    polys = [r.shape for r in scenario.regions]
    centroids = np.array([p.centroid.coords[0] for p in polys])
    if order is None:
        order = visit_order(c_u, centroids, opts.order)
    try:
        pattern = PATTERNS[opts.pattern]
    except KeyError:
        raise PlanningError(f"unknown pattern {opts.pattern!r}", field="options.pattern") from None
    prev_centroid, prev_point = c_u, c_u
    paths = []
    ko = KeepOut.of(scenario)  # keep-out zones / fence: coverage stays out, transits go around
    for idx in order:
        if raw is not None:
            path = np.asarray(raw[len(paths)])
        else:
            args = (polys[idx], l, prev_centroid, prev_point, opts.spiral_finish)
            fn = pattern
            if lanes and lanes.get(idx) is not None and opts.pattern == "boustrophedon":
                fn = partial(_lanes_along, lanes=lanes[idx])
            path = np.asarray(fn(*args) if ko is None else cover(fn, *args, ko))
        if simplify and idx not in keep:
            path, _ = simplify_region_path(polys[idx], path, l)
            path = path if ko is None else ko.avoid(path)
        paths.append(path)
        prev_centroid, prev_point = centroids[idx], path[-1]

    pts, labels = [], []
    for idx, path in zip(order, paths, strict=True):
        if pts:
            detour = [] if ko is None else ko.route(pts[-1], path[0])[1:-1]
            pts.extend(detour)
            labels.extend([-1] * (len(detour) + 1))  # transit from the previous region's end
        pts.extend(path)
        labels.extend([idx] * (len(path) - 1))
    coarse = np.asarray(pts)
    seg_label = np.asarray(labels, dtype=int)
    spacing = opts.wp_spacing or l
    dense, origin = densify(coarse, spacing)
    # Each dense segment inherits the label of the coarse segment it lies on.
    if len(coarse) > 1:
        coarse_of_dense = np.maximum.accumulate(np.where(origin >= 0, origin, 0))[:-1]
        dense_labels = seg_label[np.minimum(coarse_of_dense, len(seg_label) - 1)]
    else:
        dense_labels = np.zeros(0, dtype=int)
    return order, paths, Route.from_points(dense, dense_labels, corner=origin >= 0)


def _lanes_along(region, lane_width, prev_centroid, prev_point, spiral_finish, lanes):
    """The back-and-forth pattern with its lanes along ``lanes`` (a hull edge)."""
    return boustrophedon(region, lane_width, prev_point, lanes=lanes)


def plan(scenario: Scenario, vehicle: VehicleProfile | None = None) -> Plan:
    """Plan a mission. Raises PlanningError for options the planner does not know.

    ``vehicle`` (default: ``scenario.vehicle``): the paper's plan is made first, one sortie
    per UAV; where one of those breaks the profile's endurance or item capacity, the region
    paths are simplified, each UAV's share is cut into sorties within the limits and the
    ``exact`` assigner minimises the makespan (BINPAT + Nelder-Mead splits as without limits,
    its shares cut after). With an endurance the objective is the makespan even where the
    paper's one sortie each keeps to the limits: the back-and-forth lanes run where they fly
    fastest (:mod:`gcs.planning.lanes`) and ``exact`` keeps the makespan split of the route
    when it lands earlier. A profile without an endurance whose item capacity does not bind
    leaves the plan exactly as without one (the paper's tables); without a profile the
    sorties are timed at the default profile's speed."""
    t0 = time.perf_counter()
    opts: PlanOptions = scenario.options
    profile = vehicle if vehicle is not None else scenario.vehicle
    starts = np.array([u.start for u in scenario.uavs], dtype=float)
    lanes = None
    if profile is not None and profile.limited and opts.pattern == "boustrophedon":
        # with an endurance the lanes run where the flight is fastest, turns counted
        l = scenario.lane_width
        lanes = {i: fastest_lanes(r.shape, l, profile) for i, r in enumerate(scenario.regions)}
    order, paths, route = build_route(scenario, lanes=lanes)
    timing = sortie_timing(scenario, route, starts, profile, cut=False)
    assignment = get_assigner(opts.assigner)(route, starts)
    cut = profile is not None and not all(
        within_limits(s, profile)
        for u, sh in enumerate(assignment.shares)
        if sh is not None
        for s in timing.sorties(u, *sh)
    )
    if cut:
        order, paths, route = _simplified_route(scenario, order, lanes, raw=paths)
        timing = sortie_timing(scenario, route, starts, profile, cut=True)
        if opts.assigner == "exact":
            assignment = makespan_split(timing.cutter, timing.lower_bound)
            swept = _sweep_route(scenario, starts, profile, order, timing, assignment, lanes)
            if swept is not None:
                order, paths, route, timing, assignment = swept
        else:
            assignment = get_assigner(opts.assigner)(route, starts)
    elif profile is not None and profile.limited and opts.assigner == "exact":
        timing, assignment = _makespan_split_if_better(
            scenario, route, starts, profile, timing, assignment
        )
    costs = share_costs(route, starts, assignment.shares)
    ko = KeepOut.of(scenario)
    uavs = []
    for u, (uav, share) in enumerate(zip(scenario.uavs, assignment.shares, strict=True)):
        if share is None:
            uavs.append(UAVPlan(uav.id, tuple(uav.start), 0.0, 0.0, 0.0, [], None))
            continue
        a, b = share
        sorties = timing.sorties(u, a, b, uav.id)
        wps = route.cut(a, b, corners_only=True)
        if len(sorties) > 1:  # the cut points join in (on the path: same length)
            wps = dedupe(np.vstack([np.asarray(s.waypoints) for s in sorties]))
        if ko is not None and profile is None:  # the start leg goes around the zones too
            wps = ko.lead_in(uav.start, wps)
            costs[u] = np.linalg.norm(np.asarray(uav.start) - wps[0]) + polyline_length(wps)
        transit = float(np.linalg.norm(np.asarray(uav.start) - wps[0]))
        uavs.append(
            UAVPlan(
                id=uav.id,
                start=tuple(uav.start),
                cost=float(costs[u]),
                transit=transit,
                length=polyline_length(wps),
                waypoints=[(float(x), float(y)) for x, y in wps],
                share=(float(a), float(b)),
                sorties=sorties,
            )
        )
    elapsed_ms = (time.perf_counter() - t0) * 1e3

    polys = {r.id: r.shape for r in scenario.regions}
    flown = [np.asarray(u.waypoints) for u in uavs if u.waypoints]
    if scenario.keep_out:  # what can be inspected: outside the zones (the clearance counts)
        zones = shapely.union_all([k.shape for k in scenario.keep_out])
        polys = {rid: p.difference(zones) for rid, p in polys.items()}
    coverage = coverage_fractions(polys, flown, scenario.lane_width)
    free = (
        list(polys.values()) if ko is None else [p.difference(ko.obstacle) for p in polys.values()]
    )
    bounds = lower_bound(free, starts, scenario.lane_width)
    # C*_split: the best contiguous split of this very route (exact for up to 14 UAVs; above,
    # a beam search whose value is an upper bound on it, flagged in info).
    same = opts.assigner == "exact" and "cost" in assignment.info
    split = assignment if same else exact_split(route, starts)
    split_lb = float(split.info["cost"])
    info = {k: _jsonable(v) for k, v in assignment.info.items()}
    info.update(
        lower_bound_total=bounds["total"],
        coverage_lower_bound=bounds["coverage"],
        transit_lower_bound=bounds["transit"],
        route_points=len(route.points),
        split_exact=bool(split.info.get("exact", True)),
        analysis_ms=(time.perf_counter() - t0) * 1e3 - elapsed_ms,
        sorties=sum(len(u.sorties) for u in uavs),
        sorties_cut=cut,
        makespan_bound=timing.bound,
        makespan_route_bound_s=route_makespan_bound(route, starts, timing.cutter.profile),
        clearance=opts.clearance,
        makespan_breakdown=makespan_breakdown(
            route, [u.sorties for u in uavs], timing.cutter.profile
        ),
    )
    ids = [r.id for r in scenario.regions]
    makespan = max((u.sorties[-1].end_s for u in uavs if u.sorties), default=0.0)
    info["makespan_route_bound_s"] = max(
        info["makespan_route_bound_s"],
        split_makespan_bound(route, starts, timing.cutter.profile, makespan),
    )
    return Plan(
        pattern=opts.pattern,
        assigner=opts.assigner,
        spiral_finish=opts.spiral_finish,
        lane_width=scenario.lane_width,
        order=[ids[i] for i in order],
        uavs=uavs,
        cost=float(costs.max()) if len(costs) else 0.0,
        cv=float(coefficient_of_variation(costs)),
        lower_bound=float(bounds["lower_bound"]),
        split_lower_bound=split_lb,
        total_length=route.length,
        coverage=coverage,
        elapsed_ms=elapsed_ms,
        region_paths={
            ids[i]: [(float(x), float(y)) for x, y in p] for i, p in zip(order, paths, strict=True)
        },
        info=info,
        origin=scenario.origin,
        camera=scenario.camera,
        makespan_s=makespan,
        makespan_lower_bound_s=timing.lower_bound,
        vehicle=profile,
        fence=scenario.fence or tuple(default_fence([r.shape for r in scenario.regions], starts)),
        keep_out=scenario.keep_out,
    )


def _makespan_split_if_better(scenario, route, starts, profile, timing, assignment):
    """(timing, assignment): where the paper's split already keeps to the limits, the split of
    the same route minimising the makespan (turns, the way back, climb and landing counted;
    :func:`makespan_split`) when it lands earlier, else the paper's. Only for a profile with
    an endurance: without limits the plan stays the paper's."""
    today = max(
        (timing.sorties(u, *sh)[-1].end_s for u, sh in enumerate(assignment.shares) if sh),
        default=0.0,
    )
    timed = sortie_timing(scenario, route, starts, profile, cut=True)
    try:
        alt = makespan_split(timed.cutter, timed.lower_bound)
    except PlanningError:
        return timing, assignment
    if alt.info["makespan"] < today - 1e-6:
        alt.info["split"] = "makespan"
        return timed, alt
    return timing, assignment


def _simplified_route(scenario, order, lanes, raw=None):
    """``build_route(simplify=True)`` in ``order``; a region whose coverage by the whole route
    falls below the simplification floor (each path is checked alone, and the route joins it
    to its neighbours: the ends' footprints change) keeps its path unsimplified."""
    built = build_route(scenario, simplify=True, raw=raw, order=order, lanes=lanes)
    polys = {i: r.shape for i, r in enumerate(scenario.regions)}
    if scenario.keep_out:
        zones = shapely.union_all([k.shape for k in scenario.keep_out])
        polys = {i: p.difference(zones) for i, p in polys.items()}
    cov = coverage_fractions(polys, [built[2].points], scenario.lane_width)
    low = frozenset(i for i, c in cov.items() if c < COVERAGE_FLOOR)
    if not low:
        return built
    return build_route(scenario, simplify=True, raw=raw, order=order, lanes=lanes, keep=low)


def _sweep_route(scenario, starts, profile, order, timing, assignment, lanes=None):
    """(order, paths, route, timing, assignment) of the sweep visit order
    (:mod:`gcs.planning.sweep`) with the smallest makespan when it is below ``assignment``'s
    (the paper's order), else None."""
    if not any(len(timing.cutter.cut(u, *sh)) > 1 for u, sh in enumerate(assignment.shares) if sh):
        return None  # one sortie per UAV: its way out and back is paid once whatever the order
    polys = [r.shape for r in scenario.regions]
    sizes = caps.scenario_sizes(polys)
    if caps.estimate_s(sizes, len(scenario.uavs), scenario.lane_width) > SWEEP_MAX_ESTIMATE_S:
        return None  # each sweep plans the route again: only where that stays cheap
    cents = np.array([p.centroid.coords[0] for p in polys])
    areas = np.array([p.area for p in polys])
    best, best_t = None, assignment.info["makespan"] - 1e-6
    for sectors, cand in sweep_orders(uav_centroid(starts), cents, areas):
        if cand == list(order):
            continue
        order2, paths2, route2 = _simplified_route(scenario, cand, lanes)
        timing2 = sortie_timing(scenario, route2, starts, profile, cut=True)
        try:
            split2 = makespan_split(timing2.cutter, timing2.lower_bound)
        except PlanningError:
            continue
        if split2.info["makespan"] < best_t:
            split2.info["visit_order"] = f"sweep {sectors}"
            best, best_t = (order2, paths2, route2, timing2, split2), split2.info["makespan"]
    return best


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    return v
