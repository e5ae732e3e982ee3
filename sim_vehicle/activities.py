"""What the vehicle is doing right now: take off, fly to a point, hold, land.

An activity turns the autopilot's intent into a reference (position, velocity, acceleration,
ENU) for the flight core, one guidance tick at a time, and says when it is done. Modes and
mission items are sequences of activities (RTL = climb, go home, hold, land).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from sim_vehicle.guidance import Leg, Vec, leg_speed_limit

if TYPE_CHECKING:
    from sim_vehicle.autopilot import Autopilot

ZERO: Vec = (0.0, 0.0, 0.0)
LAND_SLOW_ALT = 10.0  # m: below it the final descent runs at land_speed (ArduCopter's LAND_ALT_LOW)
LANDED_CONFIRM = 1.0  # s on the ground before the landing counts as complete


def _dist(a: Vec, b: Vec) -> float:
    return math.dist(a, b)


class Activity:
    """Base: `start` once, then `step` every guidance tick until `done`."""

    done = False
    flying = True  # needs the motors and an airborne reference

    def start(self, ap: Autopilot, t: float) -> None:  # pragma: no cover - interface
        pass

    def step(self, ap: Autopilot, t: float) -> tuple[Vec, Vec, Vec]:  # pragma: no cover
        raise NotImplementedError


class GoTo(Activity):
    """Fly a straight leg from the current setpoint to `target`.

    Done when the setpoint has arrived and the vehicle is within `radius` of the target.
    `v_end` > 0 flies through the point (the next leg starts at that speed).
    """

    def __init__(
        self,
        target: Vec,
        speed: float | None = None,
        radius: float | None = None,
        v_end: float = 0.0,
        yaw: float | None = None,
        climb_first: bool = False,
    ) -> None:
        self.target, self.speed, self.radius, self.v_end = target, speed, radius, v_end
        self.yaw = yaw
        self.leg: Leg | None = None

    def start(self, ap: Autopilot, t: float) -> None:
        p0 = ap.ref_pos
        d = (self.target[0] - p0[0], self.target[1] - p0[1], self.target[2] - p0[2])
        length = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        u = (d[0] / length, d[1] / length, d[2] / length) if length > 1e-9 else (0.0, 0.0, 0.0)
        v_xy = self.speed if self.speed else ap.cruise_speed()
        vmax = leg_speed_limit(
            u, v_xy, ap.setting("wp_speed_up", 2.5), ap.setting("wp_speed_dn", 1.5)
        )
        vmax = min(vmax, 50.0)
        # carry the current setpoint speed only along the new direction
        v = ap.ref_vel
        v_start = max(0.0, v[0] * u[0] + v[1] * u[1] + v[2] * u[2])
        self.leg = Leg(p0, self.target, t, vmax, ap.setting("wp_accel", 2.5), v_start, self.v_end)
        yaw = self.yaw if self.yaw is not None else self.leg.bearing()
        if self.yaw is not None or ap.faces_waypoint():
            ap.yaw.set_target(yaw)

    def step(self, ap: Autopilot, t: float) -> tuple[Vec, Vec, Vec]:
        assert self.leg is not None
        pos, vel, acc = self.leg.sample(t)
        if self.leg.finished(t):
            radius = (
                self.radius if self.radius and self.radius > 0 else ap.setting("wp_radius", 2.0)
            )
            if self.v_end > 0.0 or _dist(ap.pos, self.target) <= max(radius, 0.3):
                self.done = True
            else:
                vel = acc = ZERO  # the vehicle lags: wait at the point for it
        return pos, vel, acc


class Hold(Activity):
    """Brake to a stop, then hold the point; done after `duration` s (never if None)."""

    def __init__(self, duration: float | None = None) -> None:
        self.duration = duration
        self.leg: Leg | None = None
        self.point: Vec = ZERO
        self.t_stop = 0.0

    def start(self, ap: Autopilot, t: float) -> None:
        p, v = ap.ref_pos, ap.ref_vel
        speed = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
        self.t_stop = t
        if speed > 0.05:
            a = ap.setting("wp_accel", 2.5)
            k = speed / (2.0 * a)
            stop = (p[0] + v[0] * k, p[1] + v[1] * k, p[2] + v[2] * k)
            self.leg = Leg(p, stop, t, speed, a, speed, 0.0)
            self.point = stop
            self.t_stop = t + self.leg.duration
        else:
            self.point = p

    def step(self, ap: Autopilot, t: float) -> tuple[Vec, Vec, Vec]:
        if self.duration is not None and t - self.t_stop >= self.duration:
            self.done = True
        if self.leg is not None and not self.leg.finished(t):
            return self.leg.sample(t)
        return self.point, ZERO, ZERO


class Takeoff(Activity):
    """Climb vertically from where the vehicle is to `alt` metres above home."""

    def __init__(self, alt: float) -> None:
        self.alt = alt
        self.leg: Leg | None = None

    def start(self, ap: Autopilot, t: float) -> None:
        x, y, z = ap.pos
        z0 = max(z, 0.0)
        ap.ref_pos, ap.ref_vel = (x, y, z0), ZERO
        self.leg = Leg(
            (x, y, z0), (x, y, max(self.alt, z0)), t, ap.setting("wp_speed_up", 2.5), 2.0
        )
        ap.text(6, f"Takeoff to {self.alt:.1f} m")

    def step(self, ap: Autopilot, t: float) -> tuple[Vec, Vec, Vec]:
        assert self.leg is not None
        if self.leg.finished(t) and ap.pos[2] >= self.leg.end[2] - 1.0:
            self.done = True
        return self.leg.sample(t)


class Land(Activity):
    """Descend where the vehicle is; done once it has rested on the ground LANDED_CONFIRM s."""

    def __init__(self) -> None:
        self.z = 0.0
        self.xy = (0.0, 0.0)
        self.t_last = 0.0
        self.ground_since: float | None = None

    def start(self, ap: Autopilot, t: float) -> None:
        hold = Hold()
        hold.start(ap, t)  # brake first: land at the stopping point
        self.xy = (hold.point[0], hold.point[1])
        self.z = ap.ref_pos[2]
        self.t_last = t
        ap.text(6, "Landing")

    def step(self, ap: Autopilot, t: float) -> tuple[Vec, Vec, Vec]:
        dt, self.t_last = t - self.t_last, t
        above = ap.pos[2] > LAND_SLOW_ALT
        v = ap.setting("wp_speed_dn", 1.5) if above else ap.setting("land_speed", 0.5)
        self.z = max(self.z - v * dt, -0.5)
        if ap.on_ground:
            self.ground_since = t if self.ground_since is None else self.ground_since
            if t - self.ground_since >= LANDED_CONFIRM:
                self.done = True
        else:
            self.ground_since = None
        vz = -v if self.z > -0.5 else 0.0
        return (self.xy[0], self.xy[1], self.z), (0.0, 0.0, vz), ZERO
