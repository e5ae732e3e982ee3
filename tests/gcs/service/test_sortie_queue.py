"""The sans-IO sortie queues (issue 11): the chain of sorties, early returns, swaps, a lost
vehicle's work, and the mission status they add up to."""

from __future__ import annotations

import pytest

from gcs.service.sortie_queue import (
    HOME_RADIUS_M,
    Telemetry,
    UAVQueue,
    mission_status,
    reached_waypoints,
    remaining_s,
    rest_of,
)

S1 = [(0.0, 20.0), (10.0, 20.0), (10.0, 30.0), (0.0, 30.0)]
S2 = [(0.0, 40.0), (10.0, 40.0)]
SEQS = [3, 4, 5, 6]  # ArduPilot: home, takeoff, speed, then the waypoints; RTL at 7


def tel(armed=True, item=3, home=0.0, pct=80.0, alive=True, state="ACTIVE") -> Telemetry:
    return Telemetry(alive, armed, home, pct, item, state)


def fly(q: UAVQueue, items: list[int], land_at: float = 0.0, state: str = "ACTIVE") -> str | None:
    q.started(SEQS)
    for i in items:
        assert q.observe(tel(item=i), 1.0) is None
    return q.observe(tel(armed=False, item=items[-1], home=land_at, state=state), 2.0)


def test_reached_and_rest():
    assert reached_waypoints(SEQS, 0) == 0
    assert reached_waypoints(SEQS, 5) == 2  # flying to the third: two reached
    assert reached_waypoints(SEQS, 7) == 4  # at the RTL
    assert reached_waypoints(SEQS, 4, complete=True) == 4
    assert rest_of(S1, 0) == S1
    assert rest_of(S1, 2) == S1[1:]  # from the last reached: the unfinished leg again
    assert rest_of(S1, 4) == []


def test_a_chain_of_sorties_with_swaps():
    q = UAVQueue("uav1", (0.0, 0.0), [S1, S2])
    assert (q.k, q.n) == (0, 2)
    assert q.begin() == S1 and q.state == "uploading" and q.k == 1
    assert fly(q, [3, 4, 5, 6, 7]) == "complete"
    assert q.state == "waiting" and q.needs_swap()
    assert mission_status([q])[0] == "waiting"
    assert not q.swap_seen(tel(armed=False, pct=40.0))  # not swapped yet
    assert not q.swap_seen(tel(armed=False, pct=100.0, home=HOME_RADIUS_M + 5))  # not at home
    assert q.swap_seen(tel(armed=False, pct=100.0))
    assert q.state == "ready" and mission_status([q])[0] == "flying"
    assert q.begin() == S2 and q.k == 2
    assert fly(q, [3, 4, 5]) == "complete"
    assert q.finished() and not q.needs_swap()
    assert mission_status([q]) == ("completed", None)
    assert q.begin() is None and q.state == "done"


def test_early_return_queues_the_rest_first():
    q = UAVQueue("uav1", (0.0, 0.0), [S1, S2])
    q.begin()
    assert fly(q, [3, 4, 5]) == "early"  # battery failsafe RTL while flying to the third
    assert q.n == 3 and q.pending[0] == S1[1:] and q.pending[1] == S2
    assert "early" in q.reason
    q.swapped()  # the operator's confirmation
    assert q.begin() == S1[1:] and q.k == 2
    assert fly(q, [3, 4, 5, 6]) == "complete"


def test_complete_from_mission_state_even_if_the_rtl_item_was_not_seen():
    q = UAVQueue("uav1", (0.0, 0.0), [S1])
    q.begin()
    assert fly(q, [3, 4, 5, 6], state="COMPLETE") == "complete"


def test_disarmed_away_from_home_is_lost_with_the_rest_and_the_queue():
    q = UAVQueue("uav2", (0.0, 0.0), [S1, S2])
    q.begin()
    assert fly(q, [3, 4], land_at=120.0) == "lost"
    assert q.state == "lost" and "120 m" in q.reason
    assert q.lost_work == [S1, S2]  # nothing reached beyond the first waypoint: all of S1
    assert mission_status([q])[0] == "failed"
    q.lost_work = []  # re-split to others
    assert mission_status([q])[0] == "completed"


def test_a_silent_link_is_lost_after_the_grace_period_only():
    q = UAVQueue("uav1", (0.0, 0.0), [S1], grace_s=5.0)
    q.begin()
    q.started(SEQS)
    q.observe(tel(item=5), 0.0)
    assert q.observe(tel(alive=False), 10.0) is None
    assert q.observe(tel(alive=False), 14.0) is None
    assert q.observe(tel(item=5), 14.5) is None  # heard again: the clock restarts
    assert q.observe(tel(alive=False), 20.0) is None
    assert q.observe(tel(alive=False), 25.0) == "lost"
    assert q.lost_work == [S1[1:]]


def test_not_off_the_ground_yet_is_not_a_landing():
    q = UAVQueue("uav1", (0.0, 0.0), [S1])
    q.begin()
    q.started(SEQS)
    assert q.observe(tel(armed=False, item=0), 0.0) is None
    assert q.state == "flying"


def test_a_refused_start_waits_for_the_operator():
    q = UAVQueue("uav1", (0.0, 0.0), [S1, S2])
    q.begin()
    q.refused("sortie 1 could not start: PreArm: Battery critical")
    assert q.k == 0 and q.pending[0] == S1 and q.hold
    assert not q.swap_seen(tel(armed=False, pct=100.0))  # telemetry does not release it
    status, reason = mission_status([q])
    assert status == "waiting" and "Battery critical" in reason
    q.swapped()
    assert q.begin() == S1


def test_received_work_wakes_a_done_vehicle_for_a_swap():
    q = UAVQueue("uav1", (0.0, 0.0), [S1])
    q.begin()
    fly(q, [3, 4, 5, 6, 7])
    assert q.begin() is None and q.state == "done"
    assert q.add([S2, [(1.0, 1.0)]]) == 1  # a one-point piece is nothing to fly
    assert q.state == "waiting" and q.n == 2 and q.needs_swap()


def test_status_flying_beats_waiting():
    a, b = UAVQueue("a", (0, 0), [S1, S2]), UAVQueue("b", (0, 0), [S1])
    a.begin(), b.begin()
    fly(a, [3, 4, 5, 6, 7])
    b.started(SEQS)
    assert mission_status([a, b])[0] == "flying"
    fly(b, [3, 4, 5, 6, 7])
    assert mission_status([a, b])[0] == "waiting"


def test_remaining_time():
    q = UAVQueue("uav1", (0.0, 0.0), [S2])
    # out 40 m, 10 m along, back sqrt(10^2 + 40^2) m, at 5 m/s, 60 s overhead, 100 s swap
    expect = 30.0 + 100.0 + 60.0 + (40.0 + 10.0 + 41.231056) / 5.0
    assert remaining_s(q, 5.0, 60.0, 100.0, current_eta_s=30.0) == pytest.approx(expect)


def test_a_queue_kept_across_a_restart_goes_on_where_it_was():
    q = UAVQueue("uav1", (0.0, 0.0), [S1, S2], grace_s=5.0)
    q.begin()
    q.launch = (1.5, -2.0)
    assert fly(q, [3, 4, 5]) == "early"  # the rest of S1 queued first
    q.swapped()
    q.begin()
    q.started([3, 4, 5])  # its three waypoints
    q.observe(tel(item=4), 1.0)
    d = q.to_dict()
    r = UAVQueue.from_dict(d, grace_s=5.0)
    assert (r.state, r.k, r.n, r.current, r.pending) == ("flying", 2, 3, S1[1:], [S2])
    assert (r.seqs, r.max_item, r.launch, r.grace_s) == ([3, 4, 5], 4, (1.5, -2.0), 5.0)
    assert r.to_dict() == d
    # it landed while the service was down, flying to its third waypoint
    assert r.observe(tel(armed=False, item=5), 3.0) == "early"
    assert r.pending[0] == S1[2:] and r.n == 4


def test_a_restored_flying_sortie_counts_its_start_as_armed():
    q = UAVQueue("uav1", (0.0, 0.0), [S1])
    q.begin()
    q.started(SEQS)  # started, the armed state not seen before the service stopped
    r = UAVQueue.from_dict(q.to_dict())
    assert r.observe(tel(armed=False, item=7, state="COMPLETE"), 1.0) == "complete"
    assert mission_status([r]) == ("completed", None)
    with pytest.raises(ValueError, match="state"):
        UAVQueue.from_dict(q.to_dict() | {"state": "dancing"})


def test_a_landing_without_a_position_waits_for_one_within_the_grace():
    """After a restart the first look at a landed vehicle may come from its HEARTBEAT alone
    (no position yet): it is not lost for that; without a position for the grace period it is."""
    q = UAVQueue("uav1", (0.0, 0.0), [S1], grace_s=5.0)
    q.begin()
    q.started(SEQS)
    r = UAVQueue.from_dict(q.to_dict(), grace_s=5.0)
    assert r.observe(tel(armed=False, item=7, home=None, state="COMPLETE"), 10.0) is None
    assert r.observe(tel(armed=False, item=7, home=None, state="COMPLETE"), 14.0) is None
    assert r.observe(tel(armed=False, item=7, home=0.5, state="COMPLETE"), 14.5) == "complete"
    q2 = UAVQueue("uav1", (0.0, 0.0), [S1], grace_s=5.0)
    q2.begin()
    q2.started(SEQS)
    q2.observe(tel(item=4), 1.0)
    assert q2.observe(tel(armed=False, item=4, home=None), 2.0) is None
    assert q2.observe(tel(armed=False, item=4, home=None), 7.5) == "lost"
    assert "unknown place" in q2.reason


def test_a_landing_seen_after_a_restart_waits_for_the_mission_state():
    """After a restart the positions come before the vehicle's first MISSION_CURRENT (1 Hz):
    a sortie flown to its end while the service was down is judged by the vehicle's mission
    state, not by the defaults before it (item 0: "came back early, 0 waypoints reached",
    queued again, the mission waiting for a swap for ever: the soak's kill -9)."""
    q = UAVQueue("uav1", (0.0, 0.0), [S1], grace_s=5.0)
    q.begin()
    q.started(SEQS)
    r = UAVQueue.from_dict(q.to_dict(), grace_s=5.0)
    unknown = Telemetry(True, False, 0.5, 60.0, 0, "UNKNOWN", mission_known=False)
    assert r.observe(unknown, 10.0) is None and r.state == "flying"
    assert r.observe(unknown, 14.0) is None
    assert r.observe(tel(armed=False, item=7, home=0.5, state="COMPLETE"), 14.5) == "complete"
    assert r.pending == [] and mission_status([r]) == ("completed", None)
    # never heard within the grace: judged on what is known (the rest flown again)
    r2 = UAVQueue.from_dict(q.to_dict(), grace_s=5.0)
    assert r2.observe(unknown, 10.0) is None
    assert r2.observe(unknown, 15.5) == "early" and r2.pending == [S1]
    # a flight the service saw take off needs no MISSION_CURRENT to be judged
    q.observe(tel(item=4), 1.0)
    assert q.observe(Telemetry(True, False, 0.5, 60.0, 4, mission_known=False), 2.0) == "early"
