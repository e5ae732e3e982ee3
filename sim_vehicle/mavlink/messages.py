"""Telemetry message builders: the flight core's ENU/FLU state as MAVLink's NED/FRD, WGS84.

Each builder takes a `VehicleLink` (sysid, persona, frame, autopilot `ap`, core snapshot
`state`) and returns one pymavlink message object. Time stamps are sim time since boot.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.core.frames import attitude_enu_to_ned, enu_to_ned
from sim_vehicle.mavlink.dialect import MissionCurrent
from sim_vehicle.personas import base_mode

M = mav
SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | M.MAV_SYS_STATUS_AHRS
    | M.MAV_SYS_STATUS_SENSOR_BATTERY
    | M.MAV_SYS_STATUS_PREARM_CHECK
)
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
PARAM_ENCODING = {
    "ardupilot": M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
    "px4": M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
}


def _ms(v) -> int:
    return int(v.ap.t * 1000.0) & 0xFFFFFFFF


def _estimate(v):
    """(position, velocity) ENU the autopilot reports: the truth, or without a GPS fix the
    last fix's x, y (the barometer keeps the height) and no horizontal speed."""
    lost = v.ap.gps_lost_at
    if lost is None:
        return v.state.pos, v.state.vel
    return (lost[0], lost[1], v.state.pos[2]), (0.0, 0.0, v.state.vel[2])


def _global(v):
    x, y, z = _estimate(v)[0]
    lat, lon, alt = v.frame.to_global(x, y, z)
    return round(lat * 1e7), round(lon * 1e7), alt


def _clamp16(x: float) -> int:
    return max(-32768, min(32767, round(x)))


def heartbeat(v):
    ap = v.ap
    return M.MAVLink_heartbeat_message(
        M.MAV_TYPE_QUADROTOR,
        v.persona.autopilot,
        base_mode(v.persona, ap.mode, ap.armed),
        ap.mode,
        ap.system_status,
        3,
    )


def sys_status(v):
    b = v.state.battery
    health = SENSORS if v.ap.prearm_failure() is None else SENSORS & ~M.MAV_SYS_STATUS_PREARM_CHECK
    if v.ap.gps_lost_at is not None:
        health &= ~M.MAV_SYS_STATUS_SENSOR_GPS
    volt = round(b.voltage * 1000) if b else 0xFFFF
    cur = _clamp16(b.current * 100) if b else -1
    rem = round(v.ap.batt_frac * 100) if b else -1
    return M.MAVLink_sys_status_message(
        SENSORS, SENSORS, health, 100, volt, cur, rem, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )


def global_position_int(v):
    lat, lon, alt = _global(v)
    vn, ve, vd = enu_to_ned(_estimate(v)[1])
    hdg = round(math.degrees(attitude_enu_to_ned(*v.state.att)[2]) % 360.0 * 100) % 36000
    rel = v.state.pos[2] - v.ap.home[2]
    return M.MAVLink_global_position_int_message(
        _ms(v), lat, lon, round(alt * 1000), round(rel * 1000),
        _clamp16(vn * 100), _clamp16(ve * 100), _clamp16(vd * 100), hdg,
    )  # fmt: skip


def local_position_ned(v):
    h = v.ap.home
    p, vel = _estimate(v)
    n, e, d = enu_to_ned((p[0] - h[0], p[1] - h[1], p[2] - h[2]))
    vn, ve, vd = enu_to_ned(vel)
    return M.MAVLink_local_position_ned_message(_ms(v), n, e, d, vn, ve, vd)


def attitude(v):
    roll, pitch, yaw = attitude_enu_to_ned(*v.state.att)
    p, q, r = v.rates_frd()
    return M.MAVLink_attitude_message(_ms(v), roll, pitch, yaw, p, q, r)


def gps_raw_int(v):
    """The raw receiver fix: the true state, or with `v.gps` (core GpsNoise) its noisy reading;
    GLOBAL_POSITION_INT stays the (perfect) estimate the autopilot flies on. GPS lost: fix_type 0
    (GPS_FIX_TYPE_NO_GPS), no position, no satellites."""
    if v.ap.gps_lost_at is not None:
        return M.MAVLink_gps_raw_int_message(
            int(v.ap.t * 1e6), M.GPS_FIX_TYPE_NO_GPS, 0, 0, 0, 0xFFFF, 0xFFFF, 0, 0xFFFF, 0
        )
    pos, vel, eph, epv = v.state.pos, v.state.vel, 0.8, 1.2
    if v.gps is not None:
        pos, vel = v.gps.position(pos, v.ap.t), v.gps.velocity(vel)
        eph, epv = v.gps.eph, v.gps.epv
    lat, lon, alt = v.frame.to_global(*pos)
    vx, vy, _ = vel
    gs = math.hypot(vx, vy)
    cog = round(math.degrees(math.atan2(vx, vy)) % 360.0 * 100) % 36000 if gs > 0.2 else 0xFFFF
    return M.MAVLink_gps_raw_int_message(
        int(v.ap.t * 1e6), M.GPS_FIX_TYPE_3D_FIX, round(lat * 1e7), round(lon * 1e7),
        round(alt * 1000), round(eph * 100), round(epv * 100), round(gs * 100), cog, 14,
    )  # fmt: skip


def vfr_hud(v):
    vx, vy, vz = v.state.vel
    gs = math.hypot(vx, vy)
    heading = round(math.degrees(attitude_enu_to_ned(*v.state.att)[2]) % 360.0) % 360
    throttle = 50 if v.motors else 0
    alt = v.frame.alt0 + v.state.pos[2]
    return M.MAVLink_vfr_hud_message(gs, gs, heading, throttle, alt, vz)


def extended_sys_state(v):
    return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, v.ap.landed_state)


def battery_status(v):
    b = v.state.battery
    ap = v.ap
    volts = [min(round(b.voltage * 1000), 0xFFFE) if b else 0xFFFF] + [0xFFFF] * 9
    low, crit, emerg = ap.battery_levels(b.voltage) if b else (False, False, False)
    charge = (
        M.MAV_BATTERY_CHARGE_STATE_EMERGENCY
        if emerg
        else M.MAV_BATTERY_CHARGE_STATE_CRITICAL
        if crit
        else M.MAV_BATTERY_CHARGE_STATE_LOW
        if low
        else M.MAV_BATTERY_CHARGE_STATE_OK
    )
    return M.MAVLink_battery_status_message(
        0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 0x7FFF, volts,
        _clamp16(b.current * 100) if b else -1, round(b.consumed_mah) if b else -1, -1,
        round(ap.batt_frac * 100) if b else -1, 0, charge, [0, 0, 0, 0], 0, 0,
    )  # fmt: skip


def home_position(v):
    h = v.ap.home
    lat, lon, alt = v.frame.to_global(*h)
    return M.MAVLink_home_position_message(
        round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 0.0, 0.0, 0.0,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(v.ap.t * 1e6),
    )  # fmt: skip


def mission_current(v):
    run, store = v.ap.run, v.ap.store
    return MissionCurrent(
        run.current, run.total(), run.state, v.ap.mission_mode,
        store.ids[M.MAV_MISSION_TYPE_MISSION], store.ids[M.MAV_MISSION_TYPE_FENCE],
        store.ids[M.MAV_MISSION_TYPE_RALLY],
    )  # fmt: skip


def autopilot_version(v):
    uid = (0x53494D56 << 32) | v.sysid  # "SIMV" + system id: unique per vehicle, non-zero
    caps = CAPABILITIES | PARAM_ENCODING[v.persona.name]
    return M.MAVLink_autopilot_version_message(
        caps, v.persona.flight_sw_version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
        0x1209, 0x5356, uid, [0] * 18,
    )  # fmt: skip


BUILDERS = {
    M.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    M.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    M.MAVLINK_MSG_ID_ATTITUDE: attitude,
    M.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    M.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
}


def statustext(severity: int, text: str):
    return M.MAVLink_statustext_message(severity, text.encode()[:50], 0, 0)
