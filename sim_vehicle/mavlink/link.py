"""One vehicle on the wire: routes decoded messages to its services, gathers what to send.

`VehicleLink` owns the vehicle's autopilot, parameter table and mission store, and the MAVLink
services over them. The runner feeds it the core's state (`step`) and the wall clock (`poll`);
the transport feeds it decoded messages (`handle`) and takes the encoded bytes from `out`.
With a signing key (`set_signing`, or SETUP_SIGNING) it drops every frame for it that does not
verify and signs what it sends (`sim_vehicle.mavlink.signing`).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.autopilot import Autopilot, VehicleState
from sim_vehicle.core.frames import rates_flu_to_frd
from sim_vehicle.geo import LocalFrame
from sim_vehicle.guidance import Vec
from sim_vehicle.mavlink import messages
from sim_vehicle.mavlink.commands import Command, CommandServer
from sim_vehicle.mavlink.dialect import Encoder
from sim_vehicle.mavlink.mission import MissionServer
from sim_vehicle.mavlink.params import ParamServer
from sim_vehicle.mavlink.signing import Signer
from sim_vehicle.mavlink.telemetry import TelemetrySchedule
from sim_vehicle.missions import MissionItem, MissionStore
from sim_vehicle.parameters import ParamTable
from sim_vehicle.personas import Persona

M = mav
OUR_COMPONENTS = (0, M.MAV_COMP_ID_AUTOPILOT1)
READY_CHECK_S = 0.1  # wall s between looks at the pre-arm state
MISSION_MSGS = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_ACK",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_CLEAR_ALL",
        "MISSION_SET_CURRENT",
    }
)


def _i(v: float, default: int = 0) -> int:
    """A float command parameter as an int; NaN or inf ("unused") -> default."""
    return round(v) if math.isfinite(v) else default


class VehicleLink:
    def __init__(
        self,
        sysid: int,
        persona: Persona,
        frame: LocalFrame,
        home: Vec,
        wall: float = 0.0,
        param_overrides: dict[str, float] | None = None,
    ) -> None:
        self.sysid, self.persona, self.frame = sysid, persona, frame
        self.params = ParamTable(persona.name, param_overrides)
        self.params.set_readonly(
            "SYSID_THISMAV" if persona.name == "ardupilot" else "MAV_SYS_ID", sysid
        )
        self.store = MissionStore()
        self.ap = Autopilot(persona, self.params, frame, home, self.store)
        self.mission = MissionServer(self.store, self._home_item, self.ap.set_current)
        self.param_srv = ParamServer(self.params, bytewise=persona.name == "px4")
        self.cmds = CommandServer(self._handlers())
        self.telemetry = TelemetrySchedule(start=wall)
        self.encoder = Encoder(sysid)
        self.state = VehicleState(0.0, home, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, None)
        self.rates = (0.0, 0.0, 0.0)  # body FLU rad/s, or a callable returning them
        self.motors = False
        self.gps = None  # optional sim_vehicle.core.gps.GpsNoise for GPS_RAW_INT
        self.out: list[bytes] = []
        self.camera = None  # optional sim_vehicle.camera.service.CameraService (component 100)
        self._shown = (self.ap.mode, self.ap.armed)
        self._ready: bool | None = None  # pre-arm state last shown in SYS_STATUS
        self._ready_at = 0.0  # wall time it was last judged
        self.signer: Signer | None = None
        self.signing_dropped = 0  # frames for us refused by the signing check
        self.silent = False  # a link_loss fault: nothing goes out, nothing is heard
        self.parked = False  # runner: ticked less often until a message reaches it

    def set_signing(self, key: bytes | None, timestamp: int = 0) -> None:
        """Enforce signing with ``key`` (None: off) on what comes in and what goes out."""
        self.signer = Signer(key, timestamp) if key is not None else None
        self.encoder.signer = self.signer
        if self.camera is not None:
            self.camera.encoder.signer = self.signer

    def _setup_signing(self, msg) -> None:
        """SETUP_SIGNING: a new key (all zero with timestamp 0: signing off)."""
        if msg.target_component not in OUR_COMPONENTS:
            return
        key = bytes(msg.secret_key)
        off = key == bytes(32) and msg.initial_timestamp == 0
        self.set_signing(None if off else key, int(msg.initial_timestamp))
        self.send(messages.statustext(M.MAV_SEVERITY_INFO, "Signing off" if off else "Signing on"))

    def attach_camera(self, camera) -> None:
        """Give the vehicle a camera component: it shares `out`, follows every guidance step,
        gets the mission's DO items, and the autopilot forwards camera commands to it."""
        self.camera = camera
        camera.out = self.out
        camera.encoder.signer = self.signer
        self.ap.camera_attached = True
        self.ap.do_hooks.append(camera.mission_item)
        from sim_vehicle.camera.service import COMMANDS

        for cmd in COMMANDS - {M.MAV_CMD_REQUEST_CAMERA_INFORMATION}:
            self.cmds.handlers[cmd] = lambda c: (camera.execute(c), [])

    # ------------------------------------------------------------------ plumbing
    def send(self, msg) -> None:
        self.out.append(self.encoder.encode(msg))

    def rates_frd(self) -> Vec:
        rates = self.rates() if callable(self.rates) else self.rates
        return rates_flu_to_frd(*rates)

    def step(self, state: VehicleState, rates, wall: float):
        """Guidance tick: store the core's state, run the autopilot, return (reference, motors).

        `rates` are the body FLU rates, or a callable returning them (read only when ATTITUDE
        is sent). A state whose battery is None keeps the previous battery reading.
        """
        if state.battery is None and self.state.battery is not None:
            state = state._replace(battery=self.state.battery)
        self.state, self.rates = state, rates
        ref, self.motors = self.ap.update(state, wall)
        if self.camera is not None:
            self.camera.step(state, self.ap.airborne)
        return ref, self.motors

    def accepts(self, msg) -> bool:
        """Is this message for us? Other targets and our own echoes are ignored."""
        if msg.get_srcSystem() == self.sysid:
            return False
        ts = getattr(msg, "target_system", 0)
        if ts not in (0, self.sysid):
            return False
        tc = getattr(msg, "target_component", 0)
        return tc in OUR_COMPONENTS or (
            msg.get_type() in MISSION_MSGS and tc == M.MAV_COMP_ID_MISSIONPLANNER
        )

    def handle(self, msg, wall: float) -> None:
        if self.silent:
            return
        target = getattr(msg, "target_system", 0)
        if msg.get_srcSystem() == self.sysid or target not in (0, self.sysid):
            return  # our own echo, or for another vehicle
        signer = self.signer
        if signer is not None and not signer.verify(
            msg.get_msgbuf(), msg.get_srcSystem(), msg.get_srcComponent()
        ):
            self.signing_dropped += 1
            return
        if msg.get_type() == "SETUP_SIGNING":
            self._setup_signing(msg)
            return
        cam = self.camera
        if cam is not None and cam.wants(msg) and msg.get_srcSystem() != self.sysid:
            if getattr(msg, "target_system", 0) in (0, self.sysid):
                cam.handle(msg, wall)
            return
        if not self.accepts(msg):
            return
        self.parked = False  # whatever it asks, the next guidance tick sees it
        self._wall = wall
        t = msg.get_type()
        out: list = []
        if t == "HEARTBEAT":
            self.ap.gcs_heartbeat(msg.get_srcSystem(), msg.type, wall)
        elif t in ("COMMAND_LONG", "COMMAND_INT"):
            out = self.cmds.handle(msg, wall)
        elif t in ("MISSION_ITEM_INT", "MISSION_ITEM") and msg.current == 2:
            out = [self._guided_goto(msg)]  # ArduPilot's "fly here" (MAVProxy `guided`)
        elif t in MISSION_MSGS:
            out = self.mission.handle(msg, wall)
        elif t == "SET_POSITION_TARGET_GLOBAL_INT":
            self._position_target(msg)
        elif t.startswith("PARAM_"):
            out = self.param_srv.handle(msg)
        elif t == "SET_MODE":
            out = [self._set_mode_msg(msg)]
        elif t == "REQUEST_DATA_STREAM":
            self.telemetry.request_stream(
                msg.req_stream_id, msg.req_message_rate, bool(msg.start_stop), wall
            )
        elif t == "TIMESYNC" and msg.tc1 == 0:
            out = [M.MAVLink_timesync_message(int(wall * 1e9), msg.ts1)]
        for m in out:
            if isinstance(m, tuple):  # MISSION_SET_CURRENT outcome
                if not m[1]:
                    self.send(
                        messages.statustext(
                            M.MAV_SEVERITY_ERROR, "Mission set current: invalid item"
                        )
                    )
                self.send(messages.mission_current(self))
            else:
                self.send(m)

    def poll(self, wall: float) -> None:
        """Autopilot events, protocol retries and the telemetry that is due, into `out`."""
        current = False
        for ev in self.ap.events:
            kind = ev[0]
            if kind == "text":
                self.send(messages.statustext(ev[1], ev[2]))
            elif kind == "reached":
                self.send(M.MAVLink_mission_item_reached_message(ev[1]))
            elif kind == "current":
                current = True
            elif kind == "camera":
                self.send(M.MAVLink_camera_trigger_message(int(self.state.t * 1e6), ev[1]))
        self.ap.events.clear()
        if current:
            self.send(messages.mission_current(self))
        shown = (self.ap.mode, self.ap.armed)
        if shown != self._shown:
            self._shown = shown
            self.send(messages.heartbeat(self))
        if wall - self._ready_at >= READY_CHECK_S:  # a changed pre-arm state is told at once,
            self._ready_at = wall  # not up to a second later (a GCS's checklist waits for it)
            ready = self.ap.prearm_failure() is None
            if ready != self._ready:
                if self._ready is not None:
                    self.send(messages.sys_status(self))
                self._ready = ready
        for m in self.mission.poll(wall):
            self.send(m)
        if self.camera is not None:
            self.camera.poll(wall)
        for m in self.param_srv.poll():
            self.send(m)
        for msg_id in self.telemetry.due(wall):
            if msg_id == M.MAVLINK_MSG_ID_MISSION_CURRENT and current:
                continue
            self.send(messages.BUILDERS[msg_id](self))
        if self.silent:
            self.out.clear()  # the radio is dead: the vehicle (and its camera) fly on unheard

    def _home_item(self) -> MissionItem | None:
        if not self.persona.home_is_item0:
            return None
        lat, lon, alt = self.frame.to_global(*self.ap.home)
        return MissionItem(
            0, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
            round(lat * 1e7), round(lon * 1e7), alt,
        )  # fmt: skip

    # ------------------------------------------------------------------ commands
    def _set_mode_msg(self, msg):
        cm = int(msg.custom_mode)
        if self.persona.name == "px4":
            custom = self.persona.decode_mode(msg.base_mode, (cm >> 16) & 0xFF, (cm >> 24) & 0xFF)
        else:
            custom = self.persona.decode_mode(msg.base_mode, cm)
        result = M.MAV_RESULT_DENIED if custom is None else self.ap.set_mode(custom)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        return M.MAVLink_command_ack_message(
            M.MAVLINK_MSG_ID_SET_MODE, result, 0, 0, src[0], src[1]
        )

    def _guided_goto(self, msg):
        """MISSION_ITEM(_INT) with current = 2: fly to the point and hold (answered by an ACK)."""
        legacy = msg.get_type() == "MISSION_ITEM"
        item = MissionItem.from_msg(msg, legacy=legacy)
        target = self.ap.item_target(item)
        ok = self.ap.reposition(target, None) == M.MAV_RESULT_ACCEPTED
        result = M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        return M.MAVLink_mission_ack_message(src[0], src[1], result, 0)

    def _position_target(self, msg) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT: position set-points only (velocity-only is ignored)."""
        ignore_pos = M.POSITION_TARGET_TYPEMASK_X_IGNORE | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
        if msg.type_mask & ignore_pos:
            return
        x, y, _ = self.frame.to_local(msg.lat_int / 1e7, msg.lon_int / 1e7)
        if msg.type_mask & M.POSITION_TARGET_TYPEMASK_Z_IGNORE:
            z = self.state.pos[2]
        elif msg.coordinate_frame in (
            M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        ):
            z = msg.alt
        else:
            z = msg.alt - self.frame.alt0
        self.ap.reposition((x, y, z), None)

    def _target(self, c: Command, alt_default: float) -> Vec | None:
        """ENU point of a positional command (NaN / 0 lat-lon: here; NaN alt: current)."""
        here = self.state.pos
        if any(math.isnan(v) for v in (c.p5, c.p6)) or (c.p5 == 0 and c.p6 == 0):
            x, y = here[0], here[1]
        else:
            x, y, _ = self.frame.to_local(c.p5, c.p6)
        if math.isnan(c.p7):
            z = alt_default
        elif c.frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            z = c.p7
        else:
            z = c.p7 - self.frame.alt0
        return x, y, z

    def _handlers(self) -> dict:
        ap, ok = self.ap, M.MAV_RESULT_ACCEPTED

        def arm(c: Command):
            force = _i(c.p2) == 21196
            return (ap.arm(force) if _i(c.p1) == 1 else ap.disarm(force)), []

        def takeoff(c: Command):
            alt = c.p7
            if self.persona.name == "px4" and math.isfinite(alt):
                alt -= self.frame.alt0  # PX4's takeoff altitude is AMSL
            return ap.takeoff(alt), []

        def set_mode(c: Command):
            custom = self.persona.decode_mode(_i(c.p1), _i(c.p2), _i(c.p3))
            return (M.MAV_RESULT_DENIED if custom is None else ap.set_mode(custom)), []

        def rtl(c: Command):
            return ap.set_mode(self.persona.custom_mode("rtl")), []

        def land(c: Command):
            return ap.set_mode(self.persona.custom_mode("land")), []

        def mission_start(c: Command):
            return ap.mission_start(_i(c.p1)), []

        def reposition(c: Command):
            target = self._target(c, self.state.pos[2])
            return ap.reposition(target, c.p1 if math.isfinite(c.p1) and c.p1 > 0 else None), []

        def set_current(c: Command):
            if _i(c.p2) == 1:
                ap.run.restart()
                ap.events.append(("current",))
            if _i(c.p1, -1) >= 0 and not ap.set_current(_i(c.p1)):
                return M.MAV_RESULT_DENIED, []
            return ok, []

        def change_speed(c: Command):
            return ap.change_speed(c.p2), []

        def pause_continue(c: Command):
            if _i(c.p1) == 0:
                prefer = "AUTO.LOITER" if self.persona.name == "px4" else "BRAKE"
                return ap.set_mode(self.persona.custom_mode("hold", prefer=prefer)), []
            return ap.set_mode(self.persona.custom_mode("auto")), []

        def message(msg_id: int):
            build = messages.BUILDERS.get(msg_id)
            return (ok, [build(self)]) if build else (M.MAV_RESULT_UNSUPPORTED, [])

        def set_interval(c: Command):
            now = self._wall
            return (
                ok
                if self.telemetry.set_interval(
                    _i(c.p1, -1), c.p2 if math.isfinite(c.p2) else 0, now
                )
                else M.MAV_RESULT_UNSUPPORTED
            ), []

        def get_interval(c: Command):
            mid = _i(c.p1, -1)
            return ok, [M.MAVLink_message_interval_message(mid, self.telemetry.interval_us(mid))]

        return {
            M.MAV_CMD_COMPONENT_ARM_DISARM: arm,
            M.MAV_CMD_NAV_TAKEOFF: takeoff,
            M.MAV_CMD_DO_SET_MODE: set_mode,
            M.MAV_CMD_NAV_RETURN_TO_LAUNCH: rtl,
            M.MAV_CMD_NAV_LAND: land,
            M.MAV_CMD_MISSION_START: mission_start,
            M.MAV_CMD_DO_REPOSITION: reposition,
            M.MAV_CMD_DO_SET_MISSION_CURRENT: set_current,
            M.MAV_CMD_DO_CHANGE_SPEED: change_speed,
            M.MAV_CMD_DO_PAUSE_CONTINUE: pause_continue,
            M.MAV_CMD_SET_MESSAGE_INTERVAL: set_interval,
            M.MAV_CMD_GET_MESSAGE_INTERVAL: get_interval,
            M.MAV_CMD_REQUEST_MESSAGE: lambda c: message(_i(c.p1, -1)),
            M.MAV_CMD_GET_HOME_POSITION: lambda c: message(M.MAVLINK_MSG_ID_HOME_POSITION),
            M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda c: message(
                M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            ),
        }

    _wall = 0.0
