"""Cascaded PID baseline, structured like ArduPilot's / PX4's multicopter controllers.

position (P) -> velocity (PI, + reference velocity and acceleration feed-forward) ->
acceleration -> tilt set-point -> attitude (P) -> angular rate (PI) -> torque.
Thrust: vertical acceleration command plus gravity, divided by the tilt (c_phi c_theta).
Works on the 12-component ENU state of :mod:`.dynamics`; the "rates" are the Euler-angle
rates of the model (equal to body rates at small tilt). Integrators are clamped
(anti-windup) and kept at zero while the vehicle rests on the ground (see ``hold``).
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields
from types import SimpleNamespace

from .backend import wrap_pi
from .controller import check_finite, per_vehicle, set_component, tilt_from_accel, zeros
from .params import QuadParams


@dataclass(frozen=True)
class PIDGains:
    """Gains in acceleration units (1/s, 1/s²); limits in m/s, m/s², rad."""

    pos_xy_p: float = 1.0
    vel_xy_p: float = 2.0
    vel_xy_i: float = 0.5
    pos_z_p: float = 1.0
    vel_z_p: float = 4.0
    vel_z_i: float = 2.0
    att_p: float = 6.0
    rate_p: float = 25.0
    rate_i: float = 5.0
    yaw_p: float = 3.0
    yaw_rate_p: float = 10.0
    yaw_rate_i: float = 1.0
    max_speed_xy: float = 12.0
    max_speed_z: float = 5.0
    max_accel_xy: float = 8.0
    max_tilt: float = 0.45
    i_limit_vel: float = 3.0
    i_limit_rate: float = 5.0


class CascadedPID:
    """Cascaded PID for ``n`` vehicles on one backend (see :mod:`.controller`)."""

    name = "pid"
    gains_type = PIDGains
    _STATE = ("ivx", "ivy", "ivz", "ip", "iq", "ir")
    _FIELDS = tuple(f.name for f in fields(PIDGains))

    def __init__(self, n: int, params: QuadParams, backend, dt: float, gains=None):
        self.n, self.p, self.B, self.dt = n, params, backend, dt
        self.gains = gains or PIDGains()  # construction gains; per vehicle: gains_of(j)
        self._per = [self.gains] * n
        self._load()
        for name in self._STATE:
            setattr(self, name, zeros(n, backend))
        self.hold = zeros(n, backend)  # 1.0 where integrators must stay frozen (on ground)

    def _load(self) -> None:
        """Effective gains (PIDGains names): floats where all vehicles agree, else arrays."""
        cols = zip(*map(astuple, self._per), strict=True)
        self._k = SimpleNamespace(
            **{name: per_vehicle(col, self.B) for name, col in zip(self._FIELDS, cols, strict=True)}
        )

    def gains_of(self, j) -> PIDGains:
        """Gains of vehicle ``j`` (None: scalar backend)."""
        return self._per[0 if j is None else j]

    def set_gains(self, j, gains: PIDGains) -> None:
        """New gains for vehicle ``j`` from the next compute() on; its state is kept.

        CHOICE: the integrators keep their value, clipped to the new ``i_limit_vel`` /
        ``i_limit_rate``.
        """
        check_finite(gains)
        if j is None:
            self._per = [gains]
            self.gains = gains
        else:
            self._per = list(self._per)
            self._per[j] = gains
        self._load()
        for name in self._STATE:
            lim = gains.i_limit_vel if name.startswith("iv") else gains.i_limit_rate
            v = getattr(self, name)
            v = float(v if j is None else v[j])
            set_component(self, name, j, min(max(v, -lim), lim))

    def reset(self, j) -> None:
        for name in self._STATE:
            set_component(self, name, j, 0.0)

    def compute(self, s, ref):
        B, k, p, h = self.B, self._k, self.p, self.dt
        clip = B.clip
        x, y, z, vx, vy, vz, ph, th, ps, dph, dth, dps = s
        xd, yd, zd, vxd, vyd, vzd, axd, ayd, azd, psd, dpsd = ref
        live = 1.0 - self.hold

        # position -> velocity command
        vsx = clip(vxd + k.pos_xy_p * (xd - x), -k.max_speed_xy, k.max_speed_xy)
        vsy = clip(vyd + k.pos_xy_p * (yd - y), -k.max_speed_xy, k.max_speed_xy)
        vsz = clip(vzd + k.pos_z_p * (zd - z), -k.max_speed_z, k.max_speed_z)
        # velocity PI -> acceleration command
        ex, ey, ez = vsx - vx, vsy - vy, vsz - vz
        lv = k.i_limit_vel
        self.ivx = clip(self.ivx + live * k.vel_xy_i * ex * h, -lv, lv)
        self.ivy = clip(self.ivy + live * k.vel_xy_i * ey * h, -lv, lv)
        self.ivz = clip(self.ivz + live * k.vel_z_i * ez * h, -lv, lv)
        amax = k.max_accel_xy
        ax = clip(axd + k.vel_xy_p * ex + self.ivx, -amax, amax)
        ay = clip(ayd + k.vel_xy_p * ey + self.ivy, -amax, amax)
        az = azd + k.vel_z_p * ez + self.ivz
        # acceleration -> attitude set-point and thrust
        phd, thd, _ = tilt_from_accel(ax, ay, az, ps, p.g, k.max_tilt, B)
        u1 = p.m * B.maximum(az + p.g, 0.0) / B.maximum(B.cos(ph) * B.cos(th), 0.5)
        # attitude P -> rate PI -> angular acceleration -> torque
        rp = k.att_p * (phd - ph)
        rq = k.att_p * (thd - th)
        rr = dpsd + k.yaw_p * wrap_pi(psd - ps)
        epr, eqr, err = rp - dph, rq - dth, rr - dps
        lr = k.i_limit_rate
        self.ip = clip(self.ip + live * k.rate_i * epr * h, -lr, lr)
        self.iq = clip(self.iq + live * k.rate_i * eqr * h, -lr, lr)
        self.ir = clip(self.ir + live * k.yaw_rate_i * err * h, -lr, lr)
        u2 = (p.ix / p.l) * (k.rate_p * epr + self.ip)
        u3 = (p.iy / p.l) * (k.rate_p * eqr + self.iq)
        u4 = p.iz * (k.yaw_rate_p * err + self.ir)
        return u1, u2, u3, u4
