"""Telemetry scheduling: which message is due when (wall clock), and how GCSs change that.

Rates are in wall time - what the ground station sees - not sim time: at --speedup 50 a 4 Hz
position stream stays 4 Hz on the wire. SET_MESSAGE_INTERVAL sets one message (interval in
microseconds; -1 off, 0 default); REQUEST_DATA_STREAM sets ArduPilot's stream groups.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

M = mav
DEFAULT_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 4.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.2,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}
STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS,
        M.MAVLINK_MSG_ID_GPS_RAW_INT,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
    ),
    M.MAV_DATA_STREAM_POSITION: (
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE,),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (
        M.MAVLINK_MSG_ID_BATTERY_STATUS,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    ),
}
STREAMS[M.MAV_DATA_STREAM_ALL] = tuple(m for ids in STREAMS.values() for m in ids)
MAX_HZ = 50.0


class TelemetrySchedule:
    """Per-message periods (s, None = off) and next due times (wall seconds)."""

    def __init__(self, start: float = 0.0, defaults: dict[int, float] | None = None) -> None:
        self.defaults = dict(DEFAULT_HZ if defaults is None else defaults)
        self.period: dict[int, float | None] = {m: 1.0 / hz for m, hz in self.defaults.items()}
        # stagger first sends so many vehicles do not burst together
        self.due_at: dict[int, float] = {m: start for m in self.period}

    def supported(self, msg_id: int) -> bool:
        return msg_id in self.defaults

    def set_interval(self, msg_id: int, interval_us: float, now: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics; False if we do not produce that message."""
        if not self.supported(msg_id):
            return False
        if interval_us < 0:
            self.period[msg_id] = None
        elif interval_us == 0:
            self.period[msg_id] = 1.0 / self.defaults[msg_id]
        else:
            self.period[msg_id] = max(interval_us / 1e6, 1.0 / MAX_HZ)
        self.due_at[msg_id] = now
        return True

    def interval_us(self, msg_id: int) -> int:
        if not self.supported(msg_id):
            return 0
        p = self.period[msg_id]
        return -1 if p is None else round(p * 1e6)

    def request_stream(self, stream_id: int, rate_hz: float, start: bool, now: float) -> None:
        """REQUEST_DATA_STREAM: rate 0 or start_stop 0 stops the group."""
        for msg_id in STREAMS.get(stream_id, ()):
            if start and rate_hz > 0:
                self.set_interval(msg_id, 1e6 / rate_hz, now)
            else:
                self.period[msg_id] = None

    def due(self, now: float) -> list[int]:
        out = []
        for msg_id, p in self.period.items():
            if p is not None and now >= self.due_at[msg_id]:
                out.append(msg_id)
                nxt = self.due_at[msg_id] + p
                self.due_at[msg_id] = nxt if nxt > now else now + p
        return out
