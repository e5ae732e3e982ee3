"""Telemetry rates the old way: ArduPilot's stream groups (REQUEST_DATA_STREAM, its SRx_*
parameters) for vehicles that refuse MAV_CMD_SET_MESSAGE_INTERVAL.

Each message the GCS wants is asked for through its group, at the fastest rate any message
of that group needs; a message of no known group is left at the vehicle's own rate. (One
MAV_DATA_STREAM_ALL at the fastest rate put every message at 5 Hz: 2.5 times the telemetry
of SET_MESSAGE_INTERVAL, and with 50 vehicles after a restart the uploads slowed down with
it.) Rates in Hz."""

from __future__ import annotations

from gcs.comms.dialect import mavlink

M = mavlink
# ArduPilot's groups (libraries/GCS_MAVLink, ap_message streams) for the messages we use
GROUP_OF: dict[int, int] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: M.MAV_DATA_STREAM_EXTENDED_STATUS,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: M.MAV_DATA_STREAM_EXTENDED_STATUS,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: M.MAV_DATA_STREAM_EXTENDED_STATUS,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: M.MAV_DATA_STREAM_POSITION,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: M.MAV_DATA_STREAM_POSITION,
    M.MAVLINK_MSG_ID_ATTITUDE: M.MAV_DATA_STREAM_EXTRA1,
    M.MAVLINK_MSG_ID_VFR_HUD: M.MAV_DATA_STREAM_EXTRA2,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: M.MAV_DATA_STREAM_EXTRA3,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: M.MAV_DATA_STREAM_EXTRA3,
}


def stream_rates(rates: dict[int, float]) -> dict[int, int]:
    """MAV_DATA_STREAM group -> rate (whole Hz, at least 1) for message rates ``rates``
    (message id -> Hz)."""
    out: dict[int, int] = {}
    for msg_id, hz in rates.items():
        group = GROUP_OF.get(msg_id)
        if group is not None and hz > 0:
            out[group] = max(out.get(group, 1), max(1, round(hz)))
    return out


def stream_requests(system: int, component: int, rates: dict[int, float]) -> list:
    """The REQUEST_DATA_STREAM messages that ask vehicle ``system`` for ``rates``."""
    return [
        M.MAVLink_request_data_stream_message(system, component, group, hz, 1)
        for group, hz in sorted(stream_rates(rates).items())
    ]
