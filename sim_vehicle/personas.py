"""Autopilot personas: what ArduCopter and PX4 look like on the wire.

A persona maps the emulator's internal flight modes to the custom_mode numbers, heartbeat
fields and mission conventions of one real autopilot. The behaviour behind a mode is the
autopilot's (sim_vehicle.autopilot); the persona only names it.

Internal modes: "hold" (position hold: LOITER, POSCTL, BRAKE, ...), "guided", "auto", "rtl",
"land", "takeoff" (PX4's AUTO.TAKEOFF), "manual" (STABILIZE/ALT_HOLD/MANUAL: with no RC in the
sim it behaves as a position hold, but it is a mode one may arm in).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

# PX4 main modes and AUTO sub modes (px4_custom_mode.h).
PX4_MANUAL, PX4_ALTCTL, PX4_POSCTL, PX4_AUTO, PX4_ACRO, PX4_OFFBOARD, PX4_STABILIZED = (
    1,
    2,
    3,
    4,
    5,
    6,
    7,
)
PX4_AUTO_READY, PX4_AUTO_TAKEOFF, PX4_AUTO_LOITER, PX4_AUTO_MISSION = 1, 2, 3, 4
PX4_AUTO_RTL, PX4_AUTO_LAND = 5, 6


def px4_mode(main: int, sub: int = 0) -> int:
    """PX4 custom_mode word: main mode in bits 16..23, sub mode in bits 24..31."""
    return (main << 16) | (sub << 24)


@dataclass(frozen=True)
class Persona:
    """Wire identity of one autopilot family.

    Attributes:
        name: "ardupilot" or "px4".
        autopilot: MAV_AUTOPILOT value of the heartbeat.
        modes: custom_mode -> (mode name on the wire, internal mode).
        home_is_item0: ArduPilot keeps home as mission item 0 (uploaded item 0 is replaced).
        flight_sw_version: AUTOPILOT_VERSION.flight_sw_version (major<<24|minor<<16|patch<<8|type).
        armable: internal modes the vehicle may be armed in.
    """

    name: str
    autopilot: int
    modes: dict[int, tuple[str, str]]
    default_mode: int
    home_is_item0: bool
    flight_sw_version: int
    armable: frozenset[str] = field(default_factory=frozenset)

    def custom_mode(self, internal: str, prefer: str | None = None) -> int:
        """First custom_mode whose internal mode is `internal` (or whose name is `prefer`)."""
        if prefer is not None:
            for num, (name, _) in self.modes.items():
                if name == prefer:
                    return num
        for num, (_, inner) in self.modes.items():
            if inner == internal:
                return num
        raise KeyError(internal)

    def decode_mode(self, base_mode: int, main: int, sub: int = 0) -> int | None:
        """custom_mode named by DO_SET_MODE params / SET_MODE fields, or None if unknown.

        ArduPilot: param2 (or SET_MODE.custom_mode) is the mode number. PX4: param2 is the main
        mode, param3 the sub mode; SET_MODE carries the packed word, which callers unpack.
        """
        if not base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return None
        if self.name == "px4":
            word = px4_mode(main, sub if main == PX4_AUTO else 0)
            if main == PX4_AUTO and sub == 0:
                word = px4_mode(PX4_AUTO, PX4_AUTO_LOITER)
            return word if word in self.modes else None
        return main if main in self.modes else None

    def mode_name(self, custom_mode: int) -> str:
        return self.modes.get(custom_mode, (f"MODE({custom_mode})", ""))[0]

    def internal(self, custom_mode: int) -> str:
        return self.modes[custom_mode][1]


ARDUPILOT = Persona(
    name="ardupilot",
    autopilot=mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
    modes={
        0: ("STABILIZE", "manual"),
        2: ("ALT_HOLD", "manual"),
        3: ("AUTO", "auto"),
        4: ("GUIDED", "guided"),
        5: ("LOITER", "hold"),
        6: ("RTL", "rtl"),
        9: ("LAND", "land"),
        16: ("POSHOLD", "hold"),
        17: ("BRAKE", "hold"),
    },
    default_mode=0,
    home_is_item0=True,
    flight_sw_version=(4 << 24) | (5 << 16) | (7 << 8) | 255,  # 4.5.7 official
    armable=frozenset({"manual", "hold", "guided"}),
)

PX4 = Persona(
    name="px4",
    autopilot=mav.MAV_AUTOPILOT_PX4,
    modes={
        px4_mode(PX4_MANUAL): ("MANUAL", "manual"),
        px4_mode(PX4_ALTCTL): ("ALTCTL", "manual"),
        px4_mode(PX4_POSCTL): ("POSCTL", "hold"),
        px4_mode(PX4_STABILIZED): ("STABILIZED", "manual"),
        px4_mode(PX4_AUTO, PX4_AUTO_READY): ("AUTO.READY", "hold"),
        px4_mode(PX4_AUTO, PX4_AUTO_TAKEOFF): ("AUTO.TAKEOFF", "takeoff"),
        px4_mode(PX4_AUTO, PX4_AUTO_LOITER): ("AUTO.LOITER", "hold"),
        px4_mode(PX4_AUTO, PX4_AUTO_MISSION): ("AUTO.MISSION", "auto"),
        px4_mode(PX4_AUTO, PX4_AUTO_RTL): ("AUTO.RTL", "rtl"),
        px4_mode(PX4_AUTO, PX4_AUTO_LAND): ("AUTO.LAND", "land"),
    },
    default_mode=px4_mode(PX4_AUTO, PX4_AUTO_LOITER),
    home_is_item0=False,
    flight_sw_version=(1 << 24) | (15 << 16) | (4 << 8) | 255,  # v1.15.4 release
    armable=frozenset({"manual", "hold", "auto", "takeoff", "guided"}),
)

PERSONAS = {"ardupilot": ARDUPILOT, "px4": PX4}


def base_mode(persona: Persona, custom_mode: int, armed: bool) -> int:
    """Heartbeat base_mode: custom mode enabled, the armed bit, and the usual capability bits."""
    flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
    internal = persona.modes.get(custom_mode, ("", "hold"))[1]
    if internal in ("auto", "guided", "rtl", "land", "takeoff"):
        flags |= mav.MAV_MODE_FLAG_GUIDED_ENABLED | mav.MAV_MODE_FLAG_AUTO_ENABLED
    if internal == "manual":
        flags |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if armed:
        flags |= mav.MAV_MODE_FLAG_SAFETY_ARMED
    return flags
