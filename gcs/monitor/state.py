"""Live state of one vehicle, folded from its telemetry messages. Units: degrees, metres
(altitude relative to home), m/s, radians, volts, percent."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any

from gcs.comms.dialect import mavlink
from gcs.comms.heartbeat import is_armed, is_vehicle_heartbeat

ARDUCOPTER_MODES = {
    0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    9: "LAND", 16: "POSHOLD", 17: "BRAKE", 21: "SMART_RTL",
}  # fmt: skip
PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD"}
PX4_AUTO = {2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}
LANDED = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}


def mode_name(flavour: str, custom_mode: int) -> str:
    """Flight mode by name: ArduCopter mode numbers; PX4 main<<16 | sub<<24, named as
    QGroundControl does (POSCTL, AUTO.MISSION, AUTO.RTL, ...)."""
    if flavour == "ardupilot":
        return ARDUCOPTER_MODES.get(custom_mode, f"MODE_{custom_mode}")
    if flavour == "px4":
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        if main == 4:
            return f"AUTO.{PX4_AUTO.get(sub, sub)}"
        return PX4_MAIN.get(main, f"MODE_{main}")
    return f"MODE_{custom_mode}"


@dataclass
class VehicleState:
    system: int
    flavour: str = "generic"
    lat: float | None = None
    lon: float | None = None
    alt: float | None = None  # m above home
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # north, east, down, m/s
    attitude: tuple[float, float, float] = (0.0, 0.0, 0.0)  # roll, pitch, yaw, rad
    battery_v: float | None = None
    battery_pct: int | None = None
    mode: str = "UNKNOWN"
    armed: bool = False
    landed: str = "UNDEFINED"
    gps_fix: int = 0
    satellites: int = 0
    current_item: int = 0
    total_items: int = 0
    mission_state: str = "UNKNOWN"
    mission_seen: bool = False  # a MISSION_CURRENT came: current_item, mission_state are its
    items_reached: list[int] = field(default_factory=list)
    statustext: list[str] = field(default_factory=list)  # the last few, e.g. pre-arm reasons
    last_update: float = 0.0

    def update(self, msg: Any) -> list[tuple[str, Any]]:
        """Fold ``msg`` in; returns (kind, detail) alerts the change raises."""
        kind = msg.get_type()
        alerts: list[tuple[str, Any]] = []
        self.last_update = time.time()
        if kind == "HEARTBEAT" and is_vehicle_heartbeat(msg):
            # the autopilot's only: a camera or companion (same system, other component)
            # heartbeats too, with custom_mode 0, and flipped the mode on every beat
            mode = mode_name(self.flavour, msg.custom_mode)
            if mode != self.mode and self.mode != "UNKNOWN":
                alerts.append(("mode_changed", {"from": self.mode, "to": mode}))
                if mode.endswith(("RTL", "LAND")):
                    alerts.append(("failsafe_or_return", {"mode": mode}))
            self.mode, self.armed = mode, is_armed(msg)
        elif kind == "GLOBAL_POSITION_INT":
            self.lat, self.lon, self.alt = msg.lat / 1e7, msg.lon / 1e7, msg.relative_alt / 1e3
            self.velocity = (msg.vx / 100, msg.vy / 100, msg.vz / 100)
        elif kind == "ATTITUDE":
            self.attitude = (msg.roll, msg.pitch, msg.yaw)
        elif kind == "SYS_STATUS":
            self.battery_v = msg.voltage_battery / 1000 if msg.voltage_battery != 65535 else None
            pct = msg.battery_remaining
            if pct >= 0:
                if self.battery_pct is not None and self.battery_pct > 20 >= pct:
                    alerts.append(("low_battery", {"percent": pct}))
                self.battery_pct = pct
        elif kind == "GPS_RAW_INT":
            self.gps_fix, self.satellites = msg.fix_type, msg.satellites_visible
        elif kind == "EXTENDED_SYS_STATE":
            self.landed = LANDED.get(msg.landed_state, "UNDEFINED")
        elif kind == "MISSION_CURRENT":
            self.current_item, self.total_items = msg.seq, msg.total
            self.mission_seen = True
            state = mavlink.enums["MISSION_STATE"].get(msg.mission_state)
            name = state.name.removeprefix("MISSION_STATE_") if state else "UNKNOWN"
            if name == "COMPLETE" and self.mission_state not in ("COMPLETE", "UNKNOWN"):
                alerts.append(("mission_complete", {"items": msg.total}))
            self.mission_state = name
        elif kind == "MISSION_ITEM_REACHED":
            if msg.seq not in self.items_reached:
                self.items_reached.append(msg.seq)
        elif kind == "STATUSTEXT":
            self.statustext = [*self.statustext[-9:], msg.text]
        return alerts

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
