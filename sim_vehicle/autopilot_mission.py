"""Mission flow of the autopilot: starting, planning each item into activities, finishing.

A mixin of `sim_vehicle.autopilot.Autopilot` (kept apart for size); it uses the autopilot's
queue (`_do`), its mission run (`self.run`) and its events.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sim_vehicle.activities import Activity, GoTo, Hold, Land, Takeoff
from sim_vehicle.guidance import corner_speed
from sim_vehicle.mission_run import ACTIVE, COMPLETE, NOT_STARTED, PAUSED
from sim_vehicle.missions import (
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
)


class MissionFlow:
    def _store_changed(self, mission_type: int) -> None:
        if mission_type != mav.MAV_MISSION_TYPE_MISSION:
            return
        self.run.load(self.store.items(mission_type))
        if self.internal_mode == "auto" and self.run.state == PAUSED and self.airborne:
            self.run.state = ACTIVE
            self._do(Hold(0.0))
        self.events.append(("current",))

    def _begin_mission(self) -> None:
        if self.run.state == ACTIVE and self.queue:
            return  # already flying it (e.g. DO_SET_MODE AUTO followed by MISSION_START)
        if self.run.state in (NOT_STARTED, COMPLETE):
            self.run.restart()
        self.run.state = ACTIVE
        self.events.append(("current",))
        self._next_item()

    def _next_item(self) -> None:
        events: list = []
        item = self.run.next_nav(events)
        for ev in events:
            if ev[0] == "reached":
                self.events.append(ev)
            elif ev[0] == "do":
                for hook in self.do_hooks:
                    hook(ev[1])
        self.events.append(("current",))
        if item is None:
            self._mission_done()
            return
        seq = item.seq
        acts: list[Activity] = []
        cmd = item.command
        if cmd == NAV_TAKEOFF:
            acts = [Takeoff(self.item_target(item)[2])]
        elif cmd in (NAV_WAYPOINT, NAV_LOITER_TIME):
            target = self.item_target(item)
            if self.on_ground:
                acts.append(Takeoff(target[2]))
            v_end = 0.0
            hold = max(item.param1, 0.0)
            if cmd == NAV_WAYPOINT and hold == 0.0:
                nxt = self.run.peek_nav_after(seq)
                if nxt is not None and nxt.command == NAV_WAYPOINT:
                    start = self.ref_pos if not acts else (target[0], target[1], target[2])
                    n_t = self.item_target(nxt)
                    v_in = (target[0] - start[0], target[1] - start[1], target[2] - start[2])
                    v_out = (n_t[0] - target[0], n_t[1] - target[1], n_t[2] - target[2])
                    v_end = corner_speed(self.cruise_speed(), v_in, v_out)
            radius = item.param2 if cmd == NAV_WAYPOINT else 0.0
            acts.append(GoTo(target, radius=radius, v_end=v_end))
            if hold > 0:
                acts.append(Hold(hold))
        elif cmd == NAV_LAND:
            if item.x or item.y:
                t = self.item_target(item)
                acts.append(GoTo((t[0], t[1], max(self.pos[2], 1.0))))
            acts.append(Land())
        elif cmd == NAV_RETURN_TO_LAUNCH:
            acts = self._rtl_acts()

        lands = isinstance(acts[-1], Land)

        def done(seq: int = seq, lands: bool = lands) -> None:
            self.events.append(("reached", seq))
            self.run.advance()
            self.events.append(("current",))
            if lands:
                self._landed()
            if self.run.state == COMPLETE:
                self._mission_done()

        self._do(*acts, then=done)

    def _mission_done(self) -> None:
        if self.run.state != COMPLETE:
            self.run.finish()
            last = len(self.run.items) - 1
            self.events.append(("reached", last))
        self.events.append(("current",))
        self.text(6, "Mission complete")
        if self.persona.name == "px4":
            self.mode = self.persona.custom_mode("hold", prefer="AUTO.LOITER")
        if self.airborne:
            self._do(Hold())
        else:
            self.queue = []
