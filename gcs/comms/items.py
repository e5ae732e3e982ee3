"""Mission items as plain values, their MISSION_ITEM_INT form, and the verify comparison."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, fields, replace
from typing import Any

from gcs.comms.dialect import mavlink

FRAME_REL_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MISSION, FENCE, RALLY = (
    mavlink.MAV_MISSION_TYPE_MISSION,
    mavlink.MAV_MISSION_TYPE_FENCE,
    mavlink.MAV_MISSION_TYPE_RALLY,
)
MISSION_TYPES = {"mission": MISSION, "fence": FENCE, "rally": RALLY}

# float-coordinate frames of legacy MISSION_ITEM and their *_INT twins
_INT_FRAME = {
    mavlink.MAV_FRAME_GLOBAL: mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}
_GLOBAL_FRAMES = set(_INT_FRAME) | set(_INT_FRAME.values())


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT. ``x``/``y`` are lat/lon in degE7 for global frames, ``z`` metres
    (relative to home for MAV_FRAME_GLOBAL_RELATIVE_ALT_INT). ``seq`` is set on upload."""

    command: int
    frame: int = FRAME_REL_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: int = 1
    current: int = 0
    seq: int = 0
    mission_type: int = MISSION

    def to_msg(
        self,
        target_system: int,
        target_component: int,
        seq: int | None = None,
        mission_type: int | None = None,
    ) -> Any:
        return mavlink.MAVLink_mission_item_int_message(
            target_system,
            target_component,
            self.seq if seq is None else seq,
            self.frame,
            self.command,
            self.current,
            self.autocontinue,
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.x,
            self.y,
            self.z,
            self.mission_type if mission_type is None else mission_type,
        )

    def to_legacy_msg(self, target_system: int, target_component: int) -> Any:
        """The deprecated float MISSION_ITEM, for vehicles that ask with MISSION_REQUEST."""
        x, y, frame = float(self.x), float(self.y), self.frame
        if frame in _GLOBAL_FRAMES:
            x, y = self.x / 1e7, self.y / 1e7
            frame = {v: k for k, v in _INT_FRAME.items()}.get(frame, frame)
        return mavlink.MAVLink_mission_item_message(
            target_system, target_component, self.seq, frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4, x, y, self.z,
            self.mission_type,
        )  # fmt: skip

    @classmethod
    def from_msg(cls, msg: Any) -> MissionItem:
        """From MISSION_ITEM_INT, or legacy MISSION_ITEM (normalised to the *_INT frame)."""
        x, y, frame = msg.x, msg.y, msg.frame
        if msg.get_type() == "MISSION_ITEM" and frame in _GLOBAL_FRAMES:
            x, y = round(msg.x * 1e7), round(msg.y * 1e7)
            frame = _INT_FRAME.get(frame, frame)
        return cls(
            command=msg.command, frame=frame, param1=msg.param1, param2=msg.param2,
            param3=msg.param3, param4=msg.param4, x=int(x), y=int(y), z=msg.z,
            autocontinue=msg.autocontinue, current=msg.current, seq=msg.seq,
            mission_type=msg.mission_type,
        )  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def numbered(items: list[MissionItem], mission_type: int) -> list[MissionItem]:
    """The items as sent: ``seq`` = position, the upload's mission type."""
    return [replace(it, seq=i, mission_type=mission_type) for i, it in enumerate(items)]


def f32(value: float) -> float:
    """``value`` as it survives a MAVLink float field."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _close(sent: float, got: float, abs_tol: float) -> bool:
    sent = f32(sent)
    if math.isnan(sent) or math.isnan(got):
        return math.isnan(sent) and math.isnan(got)
    return abs(sent - got) <= abs_tol + 1e-6 * abs(sent)


def compare_items(sent: list[MissionItem], got: list[MissionItem], flavour: str) -> list[str]:
    """Differences between what was uploaded and what was downloaded; empty means verified.

    ArduPilot re-encodes missions in its own storage: altitudes in cm, lat/lon exact to 1e-7
    deg, some parameters it does not store come back as 0, and item 0 is replaced by the
    vehicle's home (position and frame). Other autopilots must return what they were given
    (float32 exact)."""
    if len(sent) != len(got):
        return [f"item count: sent {len(sent)}, vehicle has {len(got)}"]
    ardupilot = flavour == "ardupilot"
    problems = []
    for a, b in zip(sent, got, strict=True):
        where = f"item {a.seq}"
        if ardupilot and a.seq == 0 and a.mission_type == MISSION:
            continue  # home: the vehicle keeps its own position, in its own (absolute) frame
        if (a.command, a.frame, a.autocontinue) != (b.command, b.frame, b.autocontinue):
            problems.append(
                f"{where}: command/frame/autocontinue {a.command}/{a.frame}/{a.autocontinue}"
                f" != {b.command}/{b.frame}/{b.autocontinue}"
            )
            continue
        pos_tol = 1 if ardupilot else 0
        if abs(a.x - b.x) > pos_tol or abs(a.y - b.y) > pos_tol:
            problems.append(f"{where}: position {a.x},{a.y} != {b.x},{b.y}")
        if not _close(a.z, b.z, 0.01 if ardupilot else 0.0):
            problems.append(f"{where}: z {a.z} != {b.z}")
        for name in ("param1", "param2", "param3", "param4"):
            pa, pb = getattr(a, name), getattr(b, name)
            if ardupilot and pb == 0.0 and name != "param1":
                continue  # not stored for this command
            if not _close(pa, pb, 0.01 if ardupilot else 0.0):
                problems.append(f"{where}: {name} {pa} != {pb}")
    return problems
