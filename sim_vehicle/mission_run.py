"""Executing the stored mission: which item is current, DO items, DO_JUMP counters, progress.

Sans-IO and clock-free: the autopilot asks for the next navigation item, reports when it is
done, and reads `current` / `state` for MISSION_CURRENT. ArduPilot's item 0 is home and is
never executed (`first` = 1).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from sim_vehicle.missions import (
    DO_CHANGE_SPEED,
    DO_JUMP,
    DO_SET_CAM_TRIGG_DIST,
    NAV_COMMANDS,
    MissionItem,
)

NOT_STARTED, ACTIVE, PAUSED, COMPLETE = (
    mav.MISSION_STATE_NOT_STARTED,
    mav.MISSION_STATE_ACTIVE,
    mav.MISSION_STATE_PAUSED,
    mav.MISSION_STATE_COMPLETE,
)
MAX_DO_CHAIN = 256  # DO items run per call at most, so a DO_JUMP loop cannot hang the sim


class MissionRun:
    """Progress through one mission list."""

    def __init__(self, first: int = 0) -> None:
        self.first = first
        self.items: list[MissionItem] = []
        self.current = first
        self.state = mav.MISSION_STATE_NO_MISSION
        self.jumps: dict[int, int] = {}
        self.speed: float | None = None  # DO_CHANGE_SPEED override (m/s)
        self.cam_trigger_dist = 0.0  # DO_SET_CAM_TRIGG_DIST (m), 0 = off

    @property
    def has_mission(self) -> bool:
        return len(self.items) > self.first

    def load(self, items: list[MissionItem]) -> None:
        """A new list was uploaded: keep the current index if it still exists (as ArduPilot)."""
        was_active = self.state in (ACTIVE, PAUSED)
        self.items = items
        self.jumps = {}
        if not self.has_mission:
            self.current, self.state = self.first, mav.MISSION_STATE_NO_MISSION
            return
        if not was_active or self.current >= len(items):
            self.current = self.first
            self.state = NOT_STARTED
        else:
            self.state = PAUSED

    def restart(self) -> None:
        self.current = self.first
        self.jumps = {}
        self.speed = None
        self.state = NOT_STARTED if self.has_mission else mav.MISSION_STATE_NO_MISSION

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT; False if seq is not an item."""
        if not self.first <= seq < len(self.items):
            return False
        self.current = seq
        if self.state == COMPLETE:
            self.state = PAUSED
        return True

    def total(self) -> int:
        """MISSION_CURRENT.total: items excluding home, UINT16_MAX when there is no mission."""
        return len(self.items) - self.first if self.has_mission else 0xFFFF

    def next_nav(self, events: list) -> MissionItem | None:
        """Run DO items from `current` up to the next NAV item and return it (None: finished).

        `events` receives ("reached", seq) for every DO item done and ("do", item) for the
        autopilot to act on (speed, camera).
        """
        for _ in range(MAX_DO_CHAIN):
            if self.current >= len(self.items):
                return None
            item = self.items[self.current]
            if item.command in NAV_COMMANDS:
                return item
            if item.command == DO_JUMP:
                seq = self.current
                left = self.jumps.get(seq, int(item.param2))
                if left != 0 and int(item.param1) < len(self.items):
                    self.jumps[seq] = left - 1 if left > 0 else left
                    self.current = max(int(item.param1), self.first)
                    continue
                self.jumps[seq] = 0
            elif item.command == DO_CHANGE_SPEED:
                if item.param2 > 0:
                    self.speed = item.param2
            elif item.command == DO_SET_CAM_TRIGG_DIST:
                self.cam_trigger_dist = max(item.param1, 0.0)
            events.append(("do", item))
            events.append(("reached", self.current))
            self.current += 1
        return None

    def peek_nav_after(self, seq: int) -> MissionItem | None:
        """The next NAV item after `seq` if only speed/camera DO items lie between (no jumps)."""
        for item in self.items[seq + 1 :]:
            if item.command in NAV_COMMANDS:
                return item
            if item.command == DO_JUMP:
                return None
        return None

    def advance(self) -> None:
        self.current += 1
        if self.current >= len(self.items):
            self.current = len(self.items) - 1
            self.state = COMPLETE

    def finish(self) -> None:
        self.current = max(len(self.items) - 1, self.first)
        self.state = COMPLETE
