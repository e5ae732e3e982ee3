"""Camera trigger items: on at the first waypoint of each coverage section, off after its last,
never on in transit; the gimbal to nadir once per mission, per autopilot flavour."""

from __future__ import annotations

import itertools
import math

import pytest
from shapely.geometry import LineString, Polygon

from gcs.comms.dialect import mavlink as M
from gcs.errors import PlanningError
from gcs.geo import LocalFrame
from gcs.mission.items import mission_for_route, plan_missions
from gcs.mission.scenario_io import plant_scenario
from gcs.payload.triggers import GIMBAL_FLAGS, coverage_legs, sections, trigger_hook, turns
from gcs.planning.planner import plan as make_plan
from gcs.planning.types import Origin, Plan

TRIG = M.MAV_CMD_DO_SET_CAM_TRIGG_DIST
NAV = M.MAV_CMD_NAV_WAYPOINT


@pytest.fixture(scope="module")
def planned():
    sc = plant_scenario("Binsted", n_uavs=3, camera="h20t", altitude=30, overlap=0.7)
    return sc, make_plan(sc)


def bare_plan(**fields):
    """A one-UAV plan with only the members a trigger hook reads."""
    return Plan.from_dict({"uavs": [{"id": "uav1", "waypoints": [[0, 0]]}], **fields})


def trigger_state_per_leg(mission):
    """Trigger distance in force while flying each leg wp k -> k+1, from the items alone (DO
    items run when the NAV item before them is reached), plus the state before wp 0 and after
    the last waypoint."""
    state, at_seq = 0.0, {}
    for seq, it in enumerate(mission.items):
        if it.command == TRIG:
            state = it.param1
        at_seq[seq] = state
    seqs = mission.waypoint_seqs
    before_first = at_seq[seqs[0] - 1]
    legs = [at_seq[b - 1] for b in seqs[1:]]  # all after wp k up to wp k+1 ran on leg k
    return before_first, legs, state


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_triggers_only_on_coverage_legs_of_a_real_plan(planned, flavour):
    sc, plan = planned
    cam = plan.camera
    hook = trigger_hook(plan, flavours=flavour)
    missions = plan_missions(plan, flavour, camera=hook)
    # independent of the region paths; the hull: the spiral flies over the pockets its chorded
    # outlines span (gcs.planning.patterns.spiral.POCKET_DEPTHS), camera on
    polys = [r.shape.convex_hull.buffer(0.05) for r in sc.regions]
    n_cover = n_transit = 0
    for m in missions:
        before, legs, end = trigger_state_per_leg(m)
        assert before == 0.0 and end == 0.0  # off in the climb to wp 0 and from the last one
        for k, on in enumerate(legs):
            a, b = m.waypoints[k], m.waypoints[k + 1]
            leg = LineString([(a.x, a.y), (b.x, b.y)])
            inside = any(p.covers(leg) for p in polys)
            assert (on > 0) == inside, (m.uav_id, k)
            if on:
                assert on == pytest.approx(cam["trigger_distance"])
            n_cover += inside
            n_transit += not inside
        ons = [it for it in m.items if it.command == TRIG and it.param1 > 0]
        offs = [it for it in m.items if it.command == TRIG and it.param1 == 0]
        n_sections = sum(1 for a, b in itertools.pairwise([0.0, *legs]) if b > 0 and a == 0)
        assert len(offs) == n_sections >= 1
        assert len(ons) > len(offs)  # the starts, and one image at every turn
        assert all(it.param3 == 1.0 and it.param2 == 0.0 for it in ons)  # one image at once
        assert all(it.param3 == 1.0 for it in offs)  # and a last one as it stops
        gimbal = M.MAV_CMD_DO_MOUNT_CONTROL if flavour == "ardupilot" else (
            M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW)  # fmt: skip
        g = [i for i, it in enumerate(m.items) if it.command == gimbal]
        first_on = next(i for i, it in enumerate(m.items) if it.command == TRIG)
        assert len(g) == 1 and g[0] < first_on
        item = m.items[g[0]]
        assert item.param1 == -90.0
        if flavour == "ardupilot":
            assert item.z == M.MAV_MOUNT_MODE_MAVLINK_TARGETING
        else:
            assert item.x == GIMBAL_FLAGS and not item.x & M.GIMBAL_MANAGER_FLAGS_YAW_LOCK
    assert n_cover > 100 and n_transit >= 3  # the plan has both kinds of legs


def test_polygons_and_region_paths_agree(planned):
    sc, plan = planned
    by_path = trigger_hook(plan)
    # the hulls: the spiral's coverage legs also cross the pockets its chorded outlines span
    hulls = {r.id: list(r.shape.convex_hull.exterior.coords)[:-1] for r in sc.regions}
    by_poly = trigger_hook(plan, regions=hulls)
    for u in plan.uavs:
        pts = u.waypoints
        assert list(coverage_legs(pts, by_path.areas)) == list(coverage_legs(pts, by_poly.areas))


def test_hand_made_route_sections():
    # region: a 40 x 20 m block; the route enters it, flies two lanes, leaves, comes back
    region = [(0, 0), (40, 0), (40, 20), (0, 20)]
    route = [(-30, 5), (5, 5), (35, 5), (35, 15), (5, 15), (-20, 30), (20, 10), (30, 10)]
    flags = coverage_legs(route, [Polygon(region)])
    assert list(flags) == [False, True, True, True, False, False, True]
    assert sections(flags) == [(1, 4), (6, 7)]
    frame = LocalFrame(Origin(50.0, -1.0))
    hook = trigger_hook(None, {"trigger_distance": 4.0}, regions=[region], flavours="px4")
    m = mission_for_route("uav1", route, frame, "px4", 25.0, camera=hook)
    cmds = [(it.command, it.param1) for it in m.items]
    wp = m.waypoint_seqs
    pitchyaw = (M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -90.0)
    assert cmds[wp[1] - 1] == pitchyaw  # before wp 1: the gimbal, once
    assert cmds[wp[1] + 1] == (TRIG, 4.0)  # after wp 1: on
    assert cmds[wp[2] + 1] == (TRIG, 4.0)  # the turns at wp 2 and 3: an image each
    assert cmds[wp[3] + 1] == (TRIG, 4.0)
    assert cmds[wp[4] + 1] == (TRIG, 0.0)  # after wp 4: off (with a last image)
    assert cmds[wp[6] + 1] == (TRIG, 4.0)
    assert cmds[wp[7] + 1] == (TRIG, 0.0)
    assert cmds.count(pitchyaw) == 1
    assert sum(c == TRIG for c, _ in cmds) == 6
    assert all(it.command == NAV for it in (m.items[s] for s in wp))
    plain = trigger_hook(None, {"trigger_distance": 4.0}, regions=[region])
    plain.turn_images = False
    m = mission_for_route("uav1", route, frame, "ardupilot", 25.0, camera=plain)
    trig = [(it.param1, it.param3) for it in m.items if it.command == TRIG]
    assert trig == [(4.0, 1.0), (0.0, 0.0), (4.0, 1.0), (0.0, 0.0)]


def test_turns():
    pts = [(0, 0), (10, 0), (20, 0.1), (20, 10), (20, 10), (10, 20), (10, 30)]
    assert list(turns(pts)) == [2, 4, 5]  # 90 deg, 45 (over a repeated point), 45; not 0.6 deg
    assert list(turns(pts, min_deg=60)) == [2]
    assert list(turns([(0, 0), (1, 0)])) == []


def test_route_starting_inside_and_repeated_waypoints():
    square = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    flags = coverage_legs([(1, 1), (9, 1), (9, 1), (9, 9), (20, 20)], [square])
    assert list(flags) == [True, True, True, False]
    assert sections(flags) == [(0, 3)]
    assert sections([True]) == [(0, 1)] and sections([]) == []
    assert list(coverage_legs([(0, 0)], [square])) == []


def test_errors():
    with pytest.raises(PlanningError, match="no camera member"):
        trigger_hook(bare_plan(region_paths={"1": [[0, 0], [1, 0]]}))
    with pytest.raises(PlanningError, match="trigger distance must be > 0"):
        trigger_hook(
            bare_plan(camera={"trigger_distance": 0}, region_paths={"1": [[0, 0], [1, 1]]})
        )
    with pytest.raises(PlanningError, match="no regions"):
        trigger_hook(bare_plan(camera={"trigger_distance": 3.0}, region_paths={}))
    one = bare_plan(camera={"trigger_distance": 3.0}, region_paths={"1": [[0, 0], [9, 0]]})
    hook = trigger_hook(one, flavours={"uav1": "betaflight"})
    frame = LocalFrame(Origin(50.0, -1.0))
    with pytest.raises(PlanningError, match="unknown autopilot flavour"):
        mission_for_route("uav1", [(0, 0), (9, 0)], frame, "px4", 20.0, camera=hook)
    assert hook.gimbal_item("uav2").command == M.MAV_CMD_DO_MOUNT_CONTROL  # default: ardupilot
    assert math.isnan(trigger_hook(one, flavours="generic").gimbal_item("u").param3)
