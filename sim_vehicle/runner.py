"""The simulation loop: one Fleet, N vehicle links, their sockets, one asyncio loop.

Sim time advances `speedup` times faster than the wall clock. Each wall tick the runner steps
the core in guidance chunks (`GUIDANCE_STEPS` physics steps of 2 ms, so the autopilot runs at
100 Hz sim) until sim time catches up with the wall clock, then lets every link poll (events,
protocol retries, telemetry) and flushes the sockets. If the machine cannot keep up, sim time
falls behind instead of bursting: the lag is dropped beyond MAX_LAG wall seconds.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from dataclasses import dataclass, field

from sim_vehicle.autopilot import VehicleState
from sim_vehicle.core import Fleet
from sim_vehicle.core.gps import GpsNoise, bias_params
from sim_vehicle.geo import LocalFrame
from sim_vehicle.mavlink.link import VehicleLink
from sim_vehicle.operations import VehicleOps
from sim_vehicle.parameters import bind_gains, pack_capacity_mah
from sim_vehicle.personas import PERSONAS
from sim_vehicle.trajlog import TrajectoryLog
from sim_vehicle.transport import Endpoint, TransportError, Url

log = logging.getLogger(__name__)
GUIDANCE_STEPS = 5
TICK = 0.01  # wall s between polls
MAX_LAG = 0.5  # wall s of sim lag tolerated before re-anchoring the clock
SLICE = 0.03  # wall s of physics per tick at most, so sockets stay responsive
# ... and while a ground station is transferring a mission (one request, one answer, per
# item): at a high speed-up the physics otherwise fills every 30 ms slice and each item waits
# for the next one (46 items: 3.5 s at speed-up 20 against 0.65 s at 1)
SLICE_TALKING = 0.003
TALKING_S = 0.5  # wall s after the last mission message
LOG_EVERY = 10  # guidance ticks between trajectory log rows (10 Hz sim)
BATTERY_EVERY = 10  # guidance ticks between battery readings (10 Hz sim, as a power monitor)
# A parked vehicle (disarmed, at rest on the ground, nothing queued, no swap or fault to time,
# no camera) gets its full guidance tick only every PARK_EVERY ticks (2 Hz sim: its battery
# reading, pre-arm state and failsafes refresh then), on the trajectory log's ticks, and
# whenever a message reached it: in between its autopilot would only hold it where it stands
# and its physics are a fixed point (sim_vehicle/core/_kernel.c), so 50 idle vehicles cost
# almost nothing. Its clock still advances every tick.
PARK_EVERY = 50


@dataclass
class SimConfig:
    count: int = 1
    sysid_start: int = 1
    autopilot: str = "ardupilot"
    home: LocalFrame = field(default_factory=lambda: LocalFrame(40.4168, -3.7038, 650.0))
    spacing: float = 5.0
    url: Url = field(default_factory=lambda: Url("udpout", "127.0.0.1", 14550))
    speedup: float = 1.0
    wind: str | list[str] = "none"  # one preset, or one per vehicle
    seed: int = 0
    log_dir: str | None = None
    port_per_vehicle: bool = False
    controller: str = "asmc"
    params: dict[str, float] = field(default_factory=dict)
    gps_noise: bool = False
    gps_bias: float | None = None  # --gps-bias: 1-sigma horizontal bias (m), implies noise
    clutter: bool = False  # --clutter: glints, cloud shadows, warm ground in the images
    camera: object = None  # sim_vehicle.camera.spec.CameraSpec: a camera on every vehicle
    plant_regions: list | None = None  # [(region number, [(lon, lat), ...])] of the plant
    defects: int = 0
    truth_path: str | None = None  # write the ground truth GeoJSON here
    image_port: int = 0  # HTTP image server port on 127.0.0.1 (0: a free one)
    image_dir: str | None = None  # also write every image here
    signing_key: bytes | None = field(default=None, repr=False)  # MAVLink 2 signing, enforced
    swap_after: float | None = None  # automatic battery swap, sim s after disarming at home
    faults: list = field(default_factory=list)  # [(sysid, operations.Fault, s after arming)]
    control_port: int | None = None  # loopback control interface (0: a free port)
    # flight core backend ("auto": the compiled loop where built) and the parking of idle
    # vehicles: bench/bench_sim_fleet.py runs the Python backends without parking beside them
    backend: str = "auto"
    park: bool = True


class Simulation:
    def __init__(self, cfg: SimConfig) -> None:
        self.cfg = cfg
        persona = PERSONAS[cfg.autopilot]
        self.fleet = Fleet(
            n=cfg.count, controller=cfg.controller, wind=cfg.wind, seed=cfg.seed,
            backend=cfg.backend,
        )  # fmt: skip
        self._park_every = PARK_EVERY if cfg.park else 1
        wall = time.monotonic()
        self.links: list[VehicleLink] = []
        for i in range(cfg.count):
            home = (i * cfg.spacing, 0.0, 0.0)
            self.fleet.reset(i, position=home, yaw=math.pi / 2)  # facing north
            link = VehicleLink(cfg.sysid_start + i, persona, cfg.home, home, wall, cfg.params)
            bind_gains(link.params, self.fleet, i)  # gain parameters -> this vehicle's controller
            # stagger telemetry so N vehicles do not send in one burst
            for k in link.telemetry.due_at:
                link.telemetry.due_at[k] = wall + (i % 50) * 0.002
            if cfg.gps_bias is not None:
                link.gps = GpsNoise(cfg.seed, i, bias_params(cfg.gps_bias))
            elif cfg.gps_noise:
                link.gps = GpsNoise(cfg.seed, i)
            # the pack the vehicle carries is the one its autopilot is configured for at start
            self.fleet.set_battery(i, 1.0, pack_capacity_mah(link.params))
            self.links.append(link)
        sysids = {lk.sysid for lk in self.links}
        for sysid, fault, _ in cfg.faults:
            if sysid not in sysids:
                raise ValueError(f"--fault {sysid}:{fault}: no vehicle has system id {sysid}")
        self.ops = [
            VehicleOps(
                lk, self.fleet, i, cfg.swap_after,
                [(at, fault) for sysid, fault, at in cfg.faults if sysid == lk.sysid],
            )
            for i, lk in enumerate(self.links)
        ]  # fmt: skip
        self.control = None
        if cfg.control_port is not None:
            from sim_vehicle.control import ControlServer

            self.control = ControlServer(
                {lk.sysid: op for lk, op in zip(self.links, self.ops, strict=True)},
                lambda: self.fleet.t,
                cfg.control_port,
            )
        if cfg.port_per_vehicle:
            self.endpoints = [Endpoint(self.url_of(i), [lk]) for i, lk in enumerate(self.links)]
        else:
            self.endpoints = [Endpoint(cfg.url, self.links)]
        self.log = (
            TrajectoryLog(cfg.log_dir, [lk.sysid for lk in self.links]) if cfg.log_dir else None
        )
        self._ticks = 0
        self._failed: set[int] = set()
        self._rates = [lambda i=i: self.fleet.angular_rates(i) for i in range(cfg.count)]
        self.stop_event = asyncio.Event()
        self.lag_dropped = 0.0
        self.images = self.image_server = None
        if cfg.camera is not None:
            self._cameras()

    def _cameras(self) -> None:
        """A camera component on every vehicle, the plant's truth and the image store."""
        from sim_vehicle.camera.setup import attach_cameras

        self.images, self.image_server = attach_cameras(self.cfg, self.links, time.time())

    def url_of(self, i: int) -> Url:
        u = self.cfg.url
        return u.with_port(u.port + i) if self.cfg.port_per_vehicle else u

    async def start(self) -> None:
        opened = []
        try:
            for ep in self.endpoints:
                await ep.start()
                opened.append(ep)
            if self.control is not None:
                try:
                    await self.control.start()
                except OSError as e:
                    raise TransportError(
                        f"cannot open the control interface on 127.0.0.1:{self.cfg.control_port}"
                        f": {e.strerror or e}"
                    ) from None
            if self.image_server is not None:
                try:
                    await self.image_server.start()
                except OSError as e:
                    raise TransportError(
                        f"cannot open the image server on 127.0.0.1:{self.cfg.image_port}: "
                        f"{e.strerror or e}"
                    ) from None
        except Exception:
            for ep in opened:
                ep.close()
            if self.control is not None:
                self.control.close()
            raise

    def control_lines(self) -> list[str]:
        """The CONTROL line once the control interface listens (empty without one)."""
        return [] if self.control is None else [f"CONTROL url={self.control.url}"]

    def camera_lines(self) -> list[str]:
        """One CAMERA line per vehicle once the image server listens (empty without one)."""
        if self.image_server is None:
            return []
        base = f"http://127.0.0.1:{self.image_server.port}"
        return [
            f"CAMERA sysid={lk.sysid} compid=100 images={base}/sys{lk.sysid}/ "
            f"truth={base}/truth.geojson"
            for lk in self.links
        ]

    def ready_lines(self) -> list[str]:
        out = []
        for i, lk in enumerate(self.links):
            lat, lon, alt = lk.frame.to_global(*lk.ap.home)
            out.append(
                f"READY sysid={lk.sysid} autopilot={lk.persona.name} url={self.url_of(i)} "
                f"home={lat:.7f},{lon:.7f},{alt:.2f}"
            )
        return out

    # ------------------------------------------------------------------ stepping
    def guidance_tick(self, wall: float) -> None:
        f = self.fleet
        write_log = self.log is not None and self._ticks % LOG_EVERY == 0
        battery = self._ticks % BATTERY_EVERY == 0
        full = write_log or self._ticks % self._park_every == 0
        t = f.t
        for i, lk in enumerate(self.links):
            if lk.parked and not full:
                lk.ap.t = t  # its clock (telemetry time stamps, commands) stays current
                continue
            ops = self.ops[i]
            fresh = ops.tick()  # swaps and faults due now
            b = f.battery(i) if battery or fresh else None
            s = VehicleState(f.t, f.position(i), f.velocity(i), f.attitude(i), f.on_ground(i), b)
            try:
                ref, motors = lk.step(s, self._rates[i], wall)
            except Exception:  # an autopilot bug must not stop the other vehicles
                if i not in self._failed:
                    log.exception(
                        "vehicle %d: autopilot step failed; it keeps its set-point", lk.sysid
                    )
                    self._failed.add(i)
                continue
            f.set_reference(i, ref)
            f.set_motors_enabled(i, motors)
            lk.parked = not motors and lk.camera is None and lk.ap.parked and ops.idle()
            if write_log:
                self.log.write(i, s, ref, f.wind_velocity(i), lk.ap)
        f.step(GUIDANCE_STEPS)
        self._ticks += 1

    async def run(self) -> None:
        """Run until `stop_event` is set."""
        chunk = GUIDANCE_STEPS * self.fleet.dt
        speed = self.cfg.speedup
        wall0, sim0 = time.monotonic(), self.fleet.t
        try:
            while not self.stop_event.is_set():
                now = time.monotonic()
                target = sim0 + (now - wall0) * speed
                talking = any(now - lk.mission.active_at < TALKING_S for lk in self.links)
                deadline = now + (SLICE_TALKING if talking else SLICE)
                while self.fleet.t + chunk <= target + 1e-9 and time.monotonic() < deadline:
                    self.guidance_tick(now)
                lag = (target - self.fleet.t) / speed
                if lag > MAX_LAG:
                    self.lag_dropped += lag
                    wall0, sim0 = time.monotonic(), self.fleet.t
                now = time.monotonic()
                for lk in self.links:
                    lk.poll(now)
                for ep in self.endpoints:
                    ep.flush()
                behind = self.fleet.t + chunk <= sim0 + (time.monotonic() - wall0) * speed
                # still behind: only yield to the sockets; caught up: wait for the next tick
                await asyncio.sleep(0.0 if behind else max(0.0, TICK - (time.monotonic() - now)))
        finally:
            self.close()

    def close(self) -> None:
        for ep in self.endpoints:
            ep.close()
        if self.control is not None:
            self.control.close()
        if self.image_server is not None:
            self.image_server.close()
        if self.log is not None:
            self.log.close()
            self.log = None
