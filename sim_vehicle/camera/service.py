"""The camera component (MAV_COMP_ID_CAMERA = 100) of one vehicle, sans-IO.

It sends its own HEARTBEAT (MAV_TYPE_CAMERA, 1 Hz wall) and answers, with COMMAND_ACKs from
component 100: MAV_CMD_REQUEST_MESSAGE (259 CAMERA_INFORMATION, 262 CAMERA_CAPTURE_STATUS,
263 CAMERA_IMAGE_CAPTURED with param2 = index, -1 the last; FAILED for an unknown index),
MAV_CMD_REQUEST_CAMERA_INFORMATION, MAV_CMD_IMAGE_START_CAPTURE (param2 interval s, param3
count, 0 = until stopped), MAV_CMD_IMAGE_STOP_CAPTURE, MAV_CMD_DO_SET_CAM_TRIGG_DIST (param1
metres, 0 = off; param3 = 1 one image now) and the gimbal commands
MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW / MAV_CMD_DO_MOUNT_CONTROL; the same commands arrive as
mission items through `mission_item`.

Distance triggering counts the true horizontal path flown while airborne; a capture falls at
exactly every `trigger_dist` metres (position and time interpolated inside the guidance step).
Each capture sends CAMERA_IMAGE_CAPTURED and CAMERA_FEEDBACK with the vehicle's reported
position (its GPS, noisy with --gps-noise) and the camera attitude, and hands the true pose to
the image store, which renders lazily. Clocks: captures on sim time, heartbeats on wall time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.camera.render import euler_to_matrix, matrix_to_quaternion
from sim_vehicle.camera.spec import CameraSpec
from sim_vehicle.core.frames import attitude_enu_to_ned
from sim_vehicle.geo import LocalFrame
from sim_vehicle.mavlink.commands import Command, CommandServer
from sim_vehicle.mavlink.dialect import Encoder

M = mav
COMPID = M.MAV_COMP_ID_CAMERA
COMMANDS = frozenset(
    {
        M.MAV_CMD_REQUEST_CAMERA_INFORMATION,
        M.MAV_CMD_IMAGE_START_CAPTURE,
        M.MAV_CMD_IMAGE_STOP_CAPTURE,
        M.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
        M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        M.MAV_CMD_DO_MOUNT_CONTROL,
    }
)
MESSAGES = frozenset(
    {
        M.MAVLINK_MSG_ID_CAMERA_INFORMATION,
        M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS,
        M.MAVLINK_MSG_ID_CAMERA_IMAGE_CAPTURED,
    }
)
MAX_PER_STEP = 20  # captures one guidance step may produce (a tiny trigger distance)
RESIDUAL_DEG = (0.2, 0.2, 0.3)  # gimbal stabilisation error, 1 sigma (roll, pitch, yaw)
HARD_MOUNT = euler_to_matrix(0.0, -math.pi / 2, 0.0)  # camera in the body frame: looks down


def _i(v: float, default: int = 0) -> int:
    return round(v) if math.isfinite(v) else default


@dataclass(frozen=True)
class Capture:
    """One image: what was reported (MAVLink units) and the true pose it is rendered from."""

    system: int
    index: int
    time_boot_ms: int
    time_utc_us: int
    lat: float  # deg
    lon: float
    alt_amsl: float  # m
    relative_alt: float  # m above home
    q: tuple[float, float, float, float]  # camera attitude in NED (w, x, y, z)
    file_url: str
    true_pos: tuple[float, float, float]  # sim-frame ENU m
    true_r: np.ndarray  # camera FRD -> NED
    t: float  # sim s
    vehicle_att_deg: tuple[float, float, float]  # roll, pitch, yaw (NED)

    def meta(self, spec: CameraSpec) -> dict:
        """The PNG `capture` chunk (docs/CONTRACTS.md section 4)."""
        return {
            "system": self.system, "index": self.index, "time_boot_ms": self.time_boot_ms,
            "time_utc_us": self.time_utc_us, "lat": self.lat, "lon": self.lon,
            "alt_amsl": self.alt_amsl, "relative_alt": self.relative_alt, "q": list(self.q),
            "file_url": self.file_url, "camera": spec.as_dict(),
        }  # fmt: skip


class CameraService:
    """The camera of vehicle `sysid`. `out` is the link's list of encoded frames; `sink`
    receives every Capture (the image store's `add`); `url` maps (system, index) to file_url."""

    def __init__(
        self,
        sysid: int,
        spec: CameraSpec,
        frame: LocalFrame,
        home,
        out: list[bytes],
        sink=None,
        url=None,
        gps=None,
        utc0: float = 0.0,
        seed: int = 0,
    ) -> None:
        self.sysid, self.spec, self.frame, self.home = sysid, spec, frame, home
        self.out, self.sink, self.gps, self.utc0 = out, sink, gps, utc0
        self.url = url or (lambda s, i: "")
        self.encoder = Encoder(sysid, COMPID)
        self.cmds = CommandServer(self._handlers())
        self.rng = np.random.default_rng([seed, sysid, 100])
        self.captures: list[Capture] = []
        self.trigger_dist = 0.0
        self.travel = 0.0  # m flown since the last distance capture
        self.gimbal: tuple[float, float, bool] | None = None  # (pitch, yaw rad, yaw locked)
        self.interval: float | None = None  # s between interval captures
        self.remaining = 0  # interval captures left (-1: until stopped)
        self.next_at: float | None = None  # sim time of the next interval capture
        self.pending_now = 0  # captures to take at the next step
        self._last: tuple[float, float, float, float] | None = None  # t, x, y, z
        self._hb_due = 0.0
        self.t = 0.0
        self.state = None

    # ------------------------------------------------------------------ wire
    def send(self, msg) -> None:
        self.out.append(self.encoder.encode(msg))

    def wants(self, msg) -> bool:
        """A message for the camera: addressed to component 100, or a broadcast camera command."""
        t = msg.get_type()
        if t not in ("COMMAND_LONG", "COMMAND_INT"):
            return False
        tc = msg.target_component
        if tc == COMPID:
            return True
        if tc != 0:
            return False
        if msg.command == M.MAV_CMD_REQUEST_MESSAGE:
            return _i(msg.param1, -1) in MESSAGES
        return msg.command in COMMANDS

    def handle(self, msg, wall: float) -> None:
        for m in self.cmds.handle(msg, wall):
            self.send(m)

    def poll(self, wall: float) -> None:
        if wall >= self._hb_due:
            self._hb_due = max(self._hb_due + 1.0, wall + 0.5)
            self.send(
                M.MAVLink_heartbeat_message(
                    M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3
                )
            )

    # ------------------------------------------------------------------ flight
    def mission_item(self, item) -> None:
        """A DO item the mission just executed (sim_vehicle.missions.MissionItem)."""
        if item.command in COMMANDS:
            p = (item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z)
            self.execute(Command(item.command, *map(float, p), frame=item.frame))

    def step(self, state, airborne: bool) -> None:
        """Guidance tick with the true state (sim_vehicle.autopilot.VehicleState)."""
        self.state, self.t = state, state.t
        x, y, z = state.pos
        last = self._last
        self._last = (state.t, x, y, z)
        while self.pending_now > 0:
            self.pending_now -= 1
            self._capture(state.t, (x, y, z), state.att)
        if self.interval is not None and self.next_at is not None and state.t >= self.next_at:
            self._capture(state.t, (x, y, z), state.att)
            self.remaining -= 1 if self.remaining > 0 else 0
            if self.remaining == 0:
                self.interval = self.next_at = None
            else:
                self.next_at = max(self.next_at + self.interval, state.t)
        d = self.trigger_dist
        if d <= 0 or not airborne or last is None:
            return
        t0, x0, y0, z0 = last
        seg = math.hypot(x - x0, y - y0)
        done, n = 0.0, 0
        while self.travel + (seg - done) >= d and n < MAX_PER_STEP:
            done += d - self.travel
            self.travel = 0.0
            f = done / seg if seg > 0 else 1.0
            p = (x0 + f * (x - x0), y0 + f * (y - y0), z0 + f * (z - z0))
            self._capture(t0 + f * (state.t - t0), p, state.att)
            n += 1
        self.travel = min(self.travel + (seg - done), d)

    # ------------------------------------------------------------------ captures
    def camera_matrix(self, att_enu) -> np.ndarray:
        """Camera FRD -> NED for the vehicle attitude (core ENU/FLU roll, pitch, yaw)."""
        roll, pitch, yaw = attitude_enu_to_ned(*att_enu)
        if self.gimbal is None:
            return euler_to_matrix(roll, pitch, yaw) @ HARD_MOUNT
        g_pitch, g_yaw, locked = self.gimbal
        er, ep, ey = (math.radians(s) * self.rng.standard_normal() for s in RESIDUAL_DEG)
        return euler_to_matrix(er, g_pitch + ep, (g_yaw if locked else yaw + g_yaw) + ey)

    def _capture(self, t: float, pos, att) -> None:
        index = len(self.captures)
        r = self.camera_matrix(att)
        rep = self.gps.position(pos, t) if self.gps is not None else tuple(pos)
        lat, lon, alt = self.frame.to_global(*rep)
        roll, pitch, yaw = attitude_enu_to_ned(*att)
        cap = Capture(
            self.sysid, index, int(t * 1000) & 0xFFFFFFFF, int((self.utc0 + t) * 1e6),
            lat, lon, alt, rep[2] - self.home[2], matrix_to_quaternion(r),
            self.url(self.sysid, index), tuple(float(v) for v in pos), r, t,
            (math.degrees(roll), math.degrees(pitch), math.degrees(yaw) % 360.0),
        )  # fmt: skip
        self.captures.append(cap)
        if self.sink is not None:
            self.sink(cap)
        self.send(self._captured_msg(cap))
        self.send(self._feedback_msg(cap))

    def _captured_msg(self, c: Capture):
        return M.MAVLink_camera_image_captured_message(
            c.time_boot_ms, c.time_utc_us, 0, round(c.lat * 1e7), round(c.lon * 1e7),
            round(c.alt_amsl * 1000), round(c.relative_alt * 1000), list(c.q), c.index, 1,
            c.file_url.encode()[:205],
        )  # fmt: skip

    def _feedback_msg(self, c: Capture):
        r, p, y = c.vehicle_att_deg
        return M.MAVLink_camera_feedback_message(
            c.time_utc_us, self.sysid, 0, c.index & 0xFFFF, round(c.lat * 1e7),
            round(c.lon * 1e7), c.alt_amsl, c.relative_alt, r, p, y, self.spec.focal_mm,
            M.CAMERA_FEEDBACK_PHOTO, (c.index + 1) & 0xFFFF,
        )  # fmt: skip

    def information_msg(self):
        s = self.spec
        vendor = list(b"sim_vehicle".ljust(32, b"\0"))
        model = list(s.name.encode()[:32].ljust(32, b"\0"))
        return M.MAVLink_camera_information_message(
            int(self.t * 1000) & 0xFFFFFFFF, vendor, model, 0x01000000, s.focal_mm,
            s.sensor_w_mm, s.sensor_h_mm, s.width, s.height, 0,
            M.CAMERA_CAP_FLAGS_CAPTURE_IMAGE, 0, b"", 0, 0,
        )  # fmt: skip

    def capture_status_msg(self):
        interval = self.interval or 0.0
        return M.MAVLink_camera_capture_status_message(
            int(self.t * 1000) & 0xFFFFFFFF, 3 if self.interval else 0, 0, interval, 0,
            1e6, len(self.captures), 0,
        )  # fmt: skip

    # ------------------------------------------------------------------ commands
    def execute(self, c: Command) -> int:
        """Run one camera command (from either component or a mission item); a MAV_RESULT."""
        ok = M.MAV_RESULT_ACCEPTED
        if c.command == M.MAV_CMD_DO_SET_CAM_TRIGG_DIST:
            if not (math.isfinite(c.p1) and c.p1 >= 0):
                return M.MAV_RESULT_DENIED
            self.trigger_dist, self.travel = c.p1, 0.0
            if _i(c.p3) == 1:
                self.pending_now += 1
            return ok
        if c.command == M.MAV_CMD_IMAGE_START_CAPTURE:
            interval = c.p2 if math.isfinite(c.p2) else 0.0
            count = _i(c.p3)
            if interval < 0 or count < 0 or (interval == 0 and count != 1):
                return M.MAV_RESULT_DENIED
            if count == 1:
                self.pending_now += 1
                return ok
            self.interval, self.remaining = interval, count if count > 0 else -1
            self.next_at = self.t
            return ok
        if c.command == M.MAV_CMD_IMAGE_STOP_CAPTURE:
            self.interval = self.next_at = None
            return ok
        if c.command == M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW:  # NaN: keep that axis
            old = self.gimbal or (-math.pi / 2, 0.0, False)
            pitch = math.radians(c.p1) if math.isfinite(c.p1) else old[0]
            yaw = math.radians(c.p2) if math.isfinite(c.p2) else old[1]
            self.gimbal = (pitch, yaw, bool(_i(c.p5) & M.GIMBAL_MANAGER_FLAGS_YAW_LOCK))
            return ok
        if c.command == M.MAV_CMD_DO_MOUNT_CONTROL:
            mode = _i(c.p7, M.MAV_MOUNT_MODE_MAVLINK_TARGETING)
            if mode in (M.MAV_MOUNT_MODE_RETRACT, M.MAV_MOUNT_MODE_NEUTRAL):
                self.gimbal = None
            else:
                pitch = c.p1 if math.isfinite(c.p1) else -90.0
                yaw = c.p3 if math.isfinite(c.p3) else 0.0
                self.gimbal = (math.radians(pitch), math.radians(yaw), False)
            return ok
        if c.command == M.MAV_CMD_REQUEST_CAMERA_INFORMATION:
            return ok
        return M.MAV_RESULT_UNSUPPORTED

    def _handlers(self) -> dict:
        def run(c: Command):
            return self.execute(c), []

        def info(c: Command):
            return M.MAV_RESULT_ACCEPTED, [self.information_msg()]

        def request(c: Command):
            mid = _i(c.p1, -1)
            if mid == M.MAVLINK_MSG_ID_CAMERA_INFORMATION:
                return M.MAV_RESULT_ACCEPTED, [self.information_msg()]
            if mid == M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS:
                return M.MAV_RESULT_ACCEPTED, [self.capture_status_msg()]
            if mid == M.MAVLINK_MSG_ID_CAMERA_IMAGE_CAPTURED:
                idx = _i(c.p2, -2)
                if idx == -1 and self.captures:
                    idx = len(self.captures) - 1
                if not 0 <= idx < len(self.captures):
                    return M.MAV_RESULT_FAILED, []
                return M.MAV_RESULT_ACCEPTED, [self._captured_msg(self.captures[idx])]
            return M.MAV_RESULT_UNSUPPORTED, []

        handlers = {cmd: run for cmd in COMMANDS}
        handlers[M.MAV_CMD_REQUEST_CAMERA_INFORMATION] = info
        handlers[M.MAV_CMD_REQUEST_MESSAGE] = request
        return handlers
