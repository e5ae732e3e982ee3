"""The autopilot of one simulated vehicle: modes, arming, takeoff, missions, RTL, land, failsafes.

Sans-IO and clock-free: `update(state, wall)` takes a snapshot of the flight core (ENU, sim time
`state.t`) and the wall clock (only link timing - the GCS heartbeat - uses it), and returns the
reference and motor switch for the core. Commands return a MAV_RESULT. Things the ground station
should hear about are appended to `events`: ("text", severity, text), ("reached", seq),
("current",) when the mission item or state changes, ("camera", n) on each distance trigger
(unless a camera component is attached: then `do_hooks` get each executed DO item and the camera
triggers itself).
Mission flow, failsafes and what can break (an empty pack, a crash, GPS loss) live in the
mixins `autopilot_mission.MissionFlow`, `failsafes.Failsafes` and `health.Health`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mav

from sim_vehicle.activities import Activity, GoTo, Hold, Land, Takeoff
from sim_vehicle.autopilot_mission import MissionFlow
from sim_vehicle.core import Reference
from sim_vehicle.failsafes import Failsafes
from sim_vehicle.geo import LocalFrame
from sim_vehicle.guidance import Vec, YawTracker
from sim_vehicle.health import Health
from sim_vehicle.mission_run import ACTIVE, COMPLETE, PAUSED, MissionRun
from sim_vehicle.missions import (
    RELATIVE_FRAMES,
    MissionItem,
    MissionStore,
)
from sim_vehicle.parameters import ParamTable
from sim_vehicle.personas import Persona

R = mav  # MAV_RESULT_* and friends
FORCE_MAGIC = 21196  # COMPONENT_ARM_DISARM param2 that skips checks
READY_AFTER = 2.0  # sim s after boot before the position estimate is good (pre-arm check)


class VehicleState(NamedTuple):
    """Snapshot of the flight core for one vehicle: ENU metres, m/s, rad; battery may be None."""

    t: float
    pos: Vec
    vel: Vec
    att: Vec
    on_ground: bool
    battery: object = None


class Autopilot(MissionFlow, Failsafes, Health):
    """One vehicle's flight logic. `home` is ENU metres in the fleet's shared `frame`."""

    def __init__(
        self,
        persona: Persona,
        params: ParamTable,
        frame: LocalFrame,
        home: Vec,
        store: MissionStore,
    ) -> None:
        self.persona, self.params, self.frame, self.store = persona, params, frame, store
        self.home: Vec = home
        self.mode = persona.default_mode
        self.armed = False
        self.events: list[tuple] = []
        self.run = MissionRun(first=1 if persona.home_is_item0 else 0)
        self.queue: list[tuple[Activity, object]] = []  # (activity, on_done callback or None)
        self.pos: Vec = home
        self.vel: Vec = (0.0, 0.0, 0.0)
        self.on_ground = True
        self.t = 0.0
        self.ref_pos: Vec = home
        self.ref_vel: Vec = (0.0, 0.0, 0.0)
        self.yaw = YawTracker(0.0)
        self.failsafes: set[str] = set()
        self.last_gcs_heartbeat: float | None = None
        self.batt_frac = 1.0
        self.batt_mah_left = self.setting("batt_capacity", 0.0)
        self._volt_low_since: float | None = None
        self._idle_since: float | None = None
        self._cam_travel = 0.0
        self.cam_count = 0
        self.do_hooks: list = []  # callables(MissionItem) run when the mission executes a DO item
        self.camera_attached = False  # a camera component triggers instead of `_camera`
        self._started = False
        store.listeners.append(self._store_changed)

    # ------------------------------------------------------------------ helpers
    def setting(self, key: str, default: float = 0.0) -> float:
        v = self.params.get(key)
        return default if v is None else v

    def text(self, severity: int, text: str) -> None:
        self.events.append(("text", severity, text))

    @property
    def internal_mode(self) -> str:
        return self.persona.internal(self.mode)

    @property
    def mode_name(self) -> str:
        return self.persona.mode_name(self.mode)

    @property
    def airborne(self) -> bool:
        return self.armed and (not self.on_ground or any(a.flying for a, _ in self.queue[:1]))

    @property
    def parked(self) -> bool:
        """Disarmed at rest on the ground with nothing to do: a guidance tick would only hold
        it where it stands (the runner then ticks it less often, see runner.PARK_EVERY)."""
        return (
            not self.armed
            and self.on_ground
            and not self.queue
            and not self.events
            and self.gps_lost_at is None
            and not self.do_hooks
        )

    def cruise_speed(self) -> float:
        return self.run.speed or self.setting("wp_speed", 5.0)

    def faces_waypoint(self) -> bool:
        if self.persona.name == "px4":
            return self.setting("wp_yaw_px4", 0.0) == 0.0
        return self.setting("wp_yaw_face", 2.0) != 0.0

    def item_target(self, item: MissionItem) -> Vec:
        """ENU point of a positional item; lat = lon = 0 means 'here'."""
        if item.x == 0 and item.y == 0:
            x, y = self.pos[0], self.pos[1]
        else:
            x, y, _ = self.frame.to_local(item.lat, item.lon)
        z = item.z if item.frame in RELATIVE_FRAMES else item.z - self.frame.alt0
        if item.frame == mav.MAV_FRAME_MISSION:
            z = item.z
        return x, y, z

    # ------------------------------------------------------------------ inputs
    def gcs_heartbeat(self, sysid: int, mav_type: int, wall: float) -> None:
        """A HEARTBEAT from a ground station; only SYSID_MYGCS counts (PX4: any GCS)."""
        mygcs = self.params.get("sysid_mygcs")
        if mygcs is not None and int(mygcs) != sysid:
            return
        if mygcs is None and mav_type != mav.MAV_TYPE_GCS:
            return
        self.last_gcs_heartbeat = wall

    def update(self, s: VehicleState, wall: float) -> tuple[Reference, bool]:
        """One guidance tick: returns the core's reference and whether the motors run."""
        dt = max(s.t - self.t, 0.0)
        self.t, self.pos, self.vel, self.on_ground = s.t, s.pos, s.vel, s.on_ground
        if not self._started:
            self._started = True
            self.yaw.reset(s.att[2])
            self.ref_pos = s.pos
        if self._health(s):  # motors stopped (empty pack, crash): no guidance, no failsafes
            self.ref_pos, self.ref_vel = (s.pos[0], s.pos[1], 0.0), (0.0, 0.0, 0.0)
            self.yaw.reset(s.att[2])
            return Reference(self.ref_pos, self.ref_vel, (0.0, 0.0, 0.0), s.att[2], 0.0), False
        if s.battery is not None:
            self._battery(s.battery)
        self._gcs_failsafe(wall)
        self._fence_check()
        acc: Vec = (0.0, 0.0, 0.0)
        while self.queue:
            act, on_done = self.queue[0]
            if not act.done:
                self.ref_pos, self.ref_vel, acc = act.step(self, s.t)
                if not act.done:
                    break
            queue = self.queue
            queue.pop(0)
            if on_done is not None:
                on_done()
            if self.queue is not queue:
                continue  # the callback re-planned (and started) or cleared the queue
            if self.queue:
                self.queue[0][0].start(self, s.t)
            elif self.armed:
                self._queue_empty()
        flying = self.armed and bool(self.queue) and self.queue[0][0].flying
        if not flying:
            self.ref_pos, self.ref_vel, acc = (s.pos[0], s.pos[1], 0.0), (0.0, 0.0, 0.0), acc
            self.yaw.reset(s.att[2])
            self._idle_disarm(wall)
        else:
            self._idle_since = None
            if not self.camera_attached:
                self._camera(dt)
        yaw = self.yaw.update(dt)
        ref = Reference(
            self.ref_pos, self.ref_vel, acc if flying else (0.0, 0.0, 0.0), yaw, self.yaw.yaw_rate
        )
        return ref, flying

    # ------------------------------------------------------------------ activities
    def _do(self, *acts: Activity, then=None) -> None:
        """Replace what the vehicle is doing; `then` runs when the last activity is done."""
        self.queue = [(a, None) for a in acts]
        if self.queue:
            self.queue[-1] = (self.queue[-1][0], then)
            self.queue[0][0].start(self, self.t)

    def _queue_empty(self) -> None:
        internal = self.internal_mode
        if internal == "auto" and self.run.state == ACTIVE:
            self._next_item()
        elif self.airborne or not self.on_ground:
            self._do(Hold())

    def _rtl_acts(self) -> list[Activity]:
        if self.on_ground:
            return [Land()]
        alt = max(self.pos[2], self.setting("rtl_alt", 15.0))
        acts: list[Activity] = []
        if self.pos[2] < alt - 0.5:
            acts.append(GoTo((self.pos[0], self.pos[1], alt)))
        acts.append(GoTo((self.home[0], self.home[1], alt)))
        loiter = self.setting("rtl_loiter_time", 0.0)
        if loiter > 0:
            acts.append(Hold(loiter))
        acts.append(Land())
        return acts

    def _landed(self) -> None:
        self.text(6, "Land complete")
        self.disarm(force=True, reason="landed")

    # ------------------------------------------------------------------ commands
    def prearm_failure(self) -> str | None:
        if self.setting("arming_check", 1.0) == 0:
            return None
        if self.t < READY_AFTER:
            return "PreArm: Waiting for position estimate"
        if health := self.health_prearm():
            return health
        if self.internal_mode not in self.persona.armable:
            return f"PreArm: Mode {self.mode_name} not armable"
        if "batt_crit" in self.failsafes or self.battery_levels(99.0)[1]:
            return "PreArm: Battery critical"
        if self.internal_mode == "auto" and not self.run.has_mission:
            return "PreArm: No mission"
        return None

    def arm(self, force: bool = False) -> int:
        if self.armed:
            return R.MAV_RESULT_ACCEPTED
        reason = self.arm_blocker() or (None if force else self.prearm_failure())
        if reason:
            self.text(mav.MAV_SEVERITY_CRITICAL, reason)
            return R.MAV_RESULT_DENIED
        self.armed = True
        self.failsafes.discard("gcs")
        self._idle_since = None  # the next tick starts the auto-disarm delay (wall s)
        self.text(6, "Arming motors")
        internal = self.internal_mode
        if internal == "auto":
            self._begin_mission()
        elif internal == "takeoff":
            self._do(Takeoff(self.setting("takeoff_alt", 2.5)), then=self._takeoff_done)
        return R.MAV_RESULT_ACCEPTED

    def disarm(self, force: bool = False, reason: str = "") -> int:
        if not self.armed:
            return R.MAV_RESULT_ACCEPTED
        if not force and not self.on_ground:
            self.text(mav.MAV_SEVERITY_WARNING, "Disarm denied: flying")
            return R.MAV_RESULT_DENIED
        self.armed = False
        self.queue = []
        if self.run.state == ACTIVE:
            self.run.state = PAUSED if self.run.state != COMPLETE else COMPLETE
        self.text(6, "Disarming motors" + (f" ({reason})" if reason else ""))
        return R.MAV_RESULT_ACCEPTED

    def set_mode(self, custom_mode: int, checks: bool = True) -> int:
        if custom_mode not in self.persona.modes:
            return R.MAV_RESULT_DENIED
        internal = self.persona.internal(custom_mode)
        instead = self.position_mode(internal, checks)
        if instead is None:
            return R.MAV_RESULT_DENIED
        if instead != internal:
            custom_mode, internal = self.persona.custom_mode(instead), instead
        if checks and internal == "auto" and not self.run.has_mission:
            self.text(mav.MAV_SEVERITY_WARNING, "Mode change to AUTO failed: no mission")
            return R.MAV_RESULT_DENIED
        if checks and self.t < READY_AFTER and internal not in ("manual",):
            return R.MAV_RESULT_TEMPORARILY_REJECTED
        was, old_mode = self.internal_mode, self.mode
        self.mode = custom_mode
        if was == "auto" and internal != "auto" and self.run.state == ACTIVE:
            self.run.state = PAUSED
            self.events.append(("current",))
        if custom_mode != old_mode:
            self.text(6, f"Mode {self.mode_name}")
        if internal == "auto":
            if self.armed:
                self._begin_mission()
        elif internal == "rtl":
            if self.armed:
                self._do(*self._rtl_acts(), then=self._landed)
        elif internal == "land":
            if self.armed:
                self._do(Land(), then=self._landed)
        elif internal == "takeoff":
            if self.armed:
                self._do(Takeoff(self.setting("takeoff_alt", 2.5)), then=self._takeoff_done)
        elif self.airborne:
            self._do(Hold())
        return R.MAV_RESULT_ACCEPTED

    def _takeoff_done(self) -> None:
        if self.internal_mode == "takeoff":
            self.mode = self.persona.custom_mode("hold", prefer="AUTO.LOITER")
        self._do(Hold())

    def takeoff(self, alt: float) -> int:
        """NAV_TAKEOFF command: `alt` metres above home (NaN: the default takeoff altitude)."""
        if not self.armed:
            return R.MAV_RESULT_DENIED
        if not math.isfinite(alt) or alt <= 0:
            alt = self.setting("takeoff_alt", 2.5)
        if self.persona.name == "px4":
            self.mode = self.persona.custom_mode("takeoff")
        elif self.internal_mode != "guided":
            self.text(mav.MAV_SEVERITY_WARNING, "Takeoff needs GUIDED mode")
            return R.MAV_RESULT_DENIED
        self._do(Takeoff(alt), then=self._takeoff_done)
        return R.MAV_RESULT_ACCEPTED

    def mission_start(self, first: int = 0) -> int:
        if not self.run.has_mission:
            return R.MAV_RESULT_DENIED
        if blocker := self.arm_blocker():  # crashed, or no power: it will not fly
            self.text(mav.MAV_SEVERITY_CRITICAL, blocker)
            return R.MAV_RESULT_DENIED
        if first > 0 and not self.run.set_current(first):
            return R.MAV_RESULT_DENIED
        if self.run.state == COMPLETE:
            self.run.restart()
        if self.internal_mode != "auto":
            return self.set_mode(self.persona.custom_mode("auto"))
        if self.armed:
            self._begin_mission()
        return R.MAV_RESULT_ACCEPTED

    def set_current(self, seq: int) -> bool:
        if not self.run.set_current(seq):
            return False
        if self.internal_mode == "auto" and self.airborne:
            self.run.state = ACTIVE
            self._next_item()
        self.events.append(("current",))
        return True

    def reposition(self, target: Vec, speed: float | None) -> int:
        """DO_REPOSITION: fly to `target` (ENU) and hold there (GUIDED / PX4 Hold)."""
        if not self.airborne or self.gps_lost_at is not None:
            return R.MAV_RESULT_DENIED
        internal = "guided" if self.persona.name == "ardupilot" else "hold"
        self.mode = self.persona.custom_mode(
            internal, prefer="AUTO.LOITER" if internal == "hold" else None
        )
        self._do(GoTo(target, speed=speed if speed and speed > 0 else None), Hold())
        return R.MAV_RESULT_ACCEPTED

    def change_speed(self, speed: float) -> int:
        if not math.isfinite(speed) or speed <= 0:
            return R.MAV_RESULT_DENIED
        self.run.speed = speed
        return R.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ reads
    @property
    def system_status(self) -> int:
        if self.crashed:
            return mav.MAV_STATE_EMERGENCY
        if self.failsafes - {"batt_low"}:
            return mav.MAV_STATE_CRITICAL
        return mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY

    @property
    def landed_state(self) -> int:
        if self.on_ground and not (
            self.armed and self.queue and isinstance(self.queue[0][0], Takeoff)
        ):
            return mav.MAV_LANDED_STATE_ON_GROUND
        head = self.queue[0][0] if self.queue else None
        if isinstance(head, Takeoff):
            return mav.MAV_LANDED_STATE_TAKEOFF
        if isinstance(head, Land):
            return mav.MAV_LANDED_STATE_LANDING
        return mav.MAV_LANDED_STATE_IN_AIR

    @property
    def mission_mode(self) -> int:
        return 1 if self.internal_mode == "auto" else 2
