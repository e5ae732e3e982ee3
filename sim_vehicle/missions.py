"""Mission items as stored on the vehicle, the three stores (mission, fence, rally), validation.

Items are kept exactly as MISSION_ITEM_INT carries them (lat/lon in degE7, z in metres), so a
download returns what was uploaded. Validation decides what the upload accepts: unknown
commands and frames are refused with the MAV_MISSION_RESULT the spec names.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import astuple, dataclass

from pymavlink.dialects.v20 import common as mav

M = mav  # short alias for the long enum names below

NAV_WAYPOINT = M.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_TIME = M.MAV_CMD_NAV_LOITER_TIME
NAV_RETURN_TO_LAUNCH = M.MAV_CMD_NAV_RETURN_TO_LAUNCH
NAV_LAND = M.MAV_CMD_NAV_LAND
NAV_TAKEOFF = M.MAV_CMD_NAV_TAKEOFF
DO_JUMP = M.MAV_CMD_DO_JUMP
DO_CHANGE_SPEED = M.MAV_CMD_DO_CHANGE_SPEED
DO_SET_CAM_TRIGG_DIST = M.MAV_CMD_DO_SET_CAM_TRIGG_DIST
# camera and gimbal items: executed by the camera component when one is attached
CAMERA_ITEMS = frozenset(
    {
        M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        M.MAV_CMD_DO_MOUNT_CONTROL,
        M.MAV_CMD_IMAGE_START_CAPTURE,
        M.MAV_CMD_IMAGE_STOP_CAPTURE,
    }
)

NAV_COMMANDS = frozenset(
    {NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF}
)
DO_COMMANDS = frozenset({DO_JUMP, DO_CHANGE_SPEED, DO_SET_CAM_TRIGG_DIST}) | CAMERA_ITEMS
MISSION_COMMANDS = NAV_COMMANDS | DO_COMMANDS
FENCE_COMMANDS = frozenset(
    {
        M.MAV_CMD_NAV_FENCE_RETURN_POINT,
        M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    }
)
RALLY_COMMANDS = frozenset({M.MAV_CMD_NAV_RALLY_POINT})
COMMANDS_BY_TYPE = {
    M.MAV_MISSION_TYPE_MISSION: MISSION_COMMANDS,
    M.MAV_MISSION_TYPE_FENCE: FENCE_COMMANDS,
    M.MAV_MISSION_TYPE_RALLY: RALLY_COMMANDS,
}
GLOBAL_FRAMES = frozenset(
    {
        M.MAV_FRAME_GLOBAL,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        M.MAV_FRAME_GLOBAL_INT,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
)
RELATIVE_FRAMES = frozenset({M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
ACCEPTED_FRAMES = GLOBAL_FRAMES | {M.MAV_FRAME_MISSION}

# ArduPilot's flash holds ~700 items, PX4's SD card far more; one limit keeps NO_SPACE testable.
DEFAULT_CAPACITY = 700


@dataclass(frozen=True)
class MissionItem:
    """One item in MISSION_ITEM_INT form: x/y are lat/lon degE7 (or raw for local frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0

    @classmethod
    def from_msg(cls, m, legacy: bool = False) -> MissionItem:
        """From a decoded MISSION_ITEM_INT (or, legacy=True, a float MISSION_ITEM)."""
        if legacy:
            x, y = _deg_to_e7(m.x), _deg_to_e7(m.y)
        else:
            x, y = int(m.x), int(m.y)
        return cls(
            int(m.seq),
            int(m.frame),
            int(m.command),
            int(m.current),
            int(m.autocontinue),
            float(m.param1),
            float(m.param2),
            float(m.param3),
            float(m.param4),
            x,
            y,
            float(m.z),
            int(getattr(m, "mission_type", 0)),
        )

    @property
    def lat(self) -> float:
        return self.x / 1e7

    @property
    def lon(self) -> float:
        return self.y / 1e7

    def with_seq(self, seq: int) -> MissionItem:
        return MissionItem(seq, *astuple(self)[1:])


def _deg_to_e7(v: float) -> int:
    if not math.isfinite(v):
        return 0
    return round(v * 1e7)


def validate(item: MissionItem, mission_type: int) -> int:
    """MAV_MISSION_RESULT for one uploaded item: ACCEPTED or the reason it is refused."""
    if item.command not in COMMANDS_BY_TYPE.get(mission_type, ()):
        return M.MAV_MISSION_UNSUPPORTED
    if item.frame not in ACCEPTED_FRAMES:
        return M.MAV_MISSION_UNSUPPORTED_FRAME
    positional = item.command in NAV_COMMANDS and item.command != NAV_RETURN_TO_LAUNCH
    if mission_type != M.MAV_MISSION_TYPE_MISSION:
        positional = True  # every fence and rally item carries a position
    if positional and item.frame in GLOBAL_FRAMES:
        if not -900_000_000 <= item.x <= 900_000_000:
            return M.MAV_MISSION_INVALID_PARAM5_X
        if not -1_800_000_000 <= item.y <= 1_800_000_000:
            return M.MAV_MISSION_INVALID_PARAM6_Y
        if not math.isfinite(item.z):
            return M.MAV_MISSION_INVALID_PARAM7
    if item.command in (NAV_WAYPOINT, NAV_LOITER_TIME) and not (
        math.isfinite(item.param1) and item.param1 >= 0
    ):
        return M.MAV_MISSION_INVALID_PARAM1
    if item.command == DO_JUMP:
        if not (math.isfinite(item.param1) and item.param1 >= 0):
            return M.MAV_MISSION_INVALID_PARAM1
        if not (math.isfinite(item.param2) and item.param2 >= -1):
            return M.MAV_MISSION_INVALID_PARAM2
    if item.command == DO_SET_CAM_TRIGG_DIST and not (
        math.isfinite(item.param1) and item.param1 >= 0
    ):
        return M.MAV_MISSION_INVALID_PARAM1
    return M.MAV_MISSION_ACCEPTED


def validate_all(items: list[MissionItem], mission_type: int) -> int:
    """Whole-list checks once every item is in: DO_JUMP targets must exist."""
    for it in items:
        is_jump = it.command == DO_JUMP and mission_type == M.MAV_MISSION_TYPE_MISSION
        if is_jump and int(it.param1) >= len(items):
            return M.MAV_MISSION_INVALID_PARAM1
    return M.MAV_MISSION_ACCEPTED


class MissionStore:
    """Mission, fence and rally lists, each replaced atomically; ids change on every change."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        self.capacity = capacity
        self.lists: dict[int, list[MissionItem]] = {
            M.MAV_MISSION_TYPE_MISSION: [],
            M.MAV_MISSION_TYPE_FENCE: [],
            M.MAV_MISSION_TYPE_RALLY: [],
        }
        self.ids: dict[int, int] = dict.fromkeys(self.lists, 0)
        self.listeners: list = []  # callables(mission_type) run after a replace

    def items(self, mission_type: int) -> list[MissionItem]:
        return self.lists.get(mission_type, [])

    def replace(self, mission_type: int, items: list[MissionItem]) -> None:
        self.lists[mission_type] = [it.with_seq(i) for i, it in enumerate(items)]
        self.ids[mission_type] = opaque_id(self.lists[mission_type], mission_type)
        for fn in self.listeners:
            fn(mission_type)

    def clear(self, mission_type: int) -> None:
        types = list(self.lists) if mission_type == M.MAV_MISSION_TYPE_ALL else [mission_type]
        for t in types:
            self.replace(t, [])


def opaque_id(items: list[MissionItem], mission_type: int) -> int:
    """Non-zero 32-bit id of a list's content (0 means 'no list', as the spec wants)."""
    if not items:
        return 0
    crc = zlib.crc32(repr([astuple(it) for it in items]).encode())
    crc = zlib.crc32(bytes([mission_type]), crc)
    return crc or 1
