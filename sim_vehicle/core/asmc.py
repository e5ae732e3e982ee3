"""Adaptive sliding-mode controller, paper Eq. 7 (sign-corrected, PAPER_NOTES §3.3).

Per channel q in (x, y, z, phi, theta, psi): ``e = q - q_d``, ``de = dq - dq_d``, sliding
variable ``s = de + lambda e`` (the paper's delta). Adaptive gain (the paper's xi_ad; its law
is unspecified, CHOICE: sigma-modified gradient law)::

    dxi/dt = gamma |s| - sigma (xi - xi_0),   xi clipped to [xi_0, (lambda/1.2)^2]

(the upper bound keeps the error dynamics' damping lambda / (2 sqrt xi) >= 0.6). Laws::

    a_q = dd_q_d - lambda de - xi e - mu tanh(s/Phi)                 q = x, y   (m/s²)
    U1  = m (dd_z_d - lambda de - xi e + g) / (c_phi c_theta) - mu tanh(s/Phi)   (N)
    U2  = (Ix/l) (dd_phi_d - lambda de - xi e) - mu tanh(s/Phi)     (N), U3 likewise (Iy)
    U4  = Iz (dd_psi_d - lambda de - xi e) - mu tanh(s/Phi)         (N m)

The x/y accelerations and the vertical one give the tilt set-points (clipped to
``max_tilt``), smoothed by a critically damped command filter (omega = 30 rad/s) that also
yields their first and second derivatives. Adaptation is frozen while the vehicle rests on
the ground (``hold``). Beyond Eq. 7 (CHOICE), position and yaw errors are clamped to a
"leash" so a far set-point cannot demand more than the rotors give; during tracking the
errors are far below it. State is ENU as in :mod:`.dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .backend import wrap_pi
from .controller import critically_damped, set_component, tilt_from_accel, zeros
from .params import QuadParams


@dataclass(frozen=True)
class Channel:
    """Gains of one channel: lambda (1/s), xi_0 (1/s²), gamma, sigma (1/s), mu, Phi."""

    lam: float
    xi0: float
    gamma: float
    sigma: float
    mu: float
    phi: float

    @property
    def xi_max(self) -> float:
        return (self.lam / 1.2) ** 2


@dataclass(frozen=True)
class ASMCGains:
    """Defaults from PAPER_NOTES §3.3 (mu: m/s² for x/y, N for z, phi/theta, N m for psi)."""

    xy: Channel = Channel(3.0, 2.25, 2.0, 0.2, 1.0, 0.5)
    z: Channel = Channel(4.0, 4.0, 1.0, 0.5, 0.5, 0.5)
    att: Channel = Channel(16.0, 64.0, 5.0, 0.5, 0.05, 0.5)
    yaw: Channel = Channel(6.0, 9.0, 1.0, 0.5, 0.005, 0.5)
    max_tilt: float = 0.45
    filter_omega: float = 30.0
    # CHOICE beyond Eq. 7 (robustness for far set-points, inactive while tracking):
    # position / yaw errors are clamped like a "leash" (m, m, rad).
    max_error_xy: float = 3.0
    max_error_z: float = 2.0
    max_error_yaw: float = 0.6


class ASMC:
    """Eq. 7 ASMC for ``n`` vehicles on one backend (see :mod:`.controller`)."""

    name = "asmc"
    _XI = (
        ("xi_x", "xy"),
        ("xi_y", "xy"),
        ("xi_z", "z"),
        ("xi_p", "att"),
        ("xi_t", "att"),
        ("xi_s", "yaw"),
    )
    _FILT = ("fp", "fdp", "ft", "fdt")

    def __init__(self, n: int, params: QuadParams, backend, dt: float, gains=None):
        self.n, self.p, self.B, self.dt = n, params, backend, dt
        self.gains = g = gains or ASMCGains()
        self.phi_f = critically_damped(g.filter_omega, dt)
        for name, _ in self._XI:
            setattr(self, name, zeros(n, backend))
        for name in self._FILT:
            setattr(self, name, zeros(n, backend))
        self.hold = zeros(n, backend)
        self.reset(None if backend.name == "scalar" else slice(None))

    def reset(self, j) -> None:
        for name, ch in self._XI:
            set_component(self, name, j, getattr(self.gains, ch).xi0)
        for name in self._FILT:
            set_component(self, name, j, 0.0)

    def _adapt(self, xi, s, c: Channel, live):
        B = self.B
        xi = xi + self.dt * (live * c.gamma * B.fabs(s) - c.sigma * (xi - c.xi0))
        return B.clip(xi, c.xi0, c.xi_max)

    def _filter(self, f, df, cmd):
        """Critically damped command filter: returns (value, rate, acceleration)."""
        m00, m01, m10, m11 = self.phi_f
        w = self.gains.filter_omega
        e = f - cmd
        e, df = m00 * e + m01 * df, m10 * e + m11 * df
        return cmd + e, df, -2.0 * w * df - w * w * e

    def compute(self, s, ref):
        B, g, p = self.B, self.gains, self.p
        tanh = B.tanh
        x, y, z, vx, vy, vz, ph, th, ps, dph, dth, dps = s
        xd, yd, zd, vxd, vyd, vzd, axd, ayd, azd, psd, dpsd = ref
        live = 1.0 - self.hold

        cx, cz, ca, cy = g.xy, g.z, g.att, g.yaw
        # x, y: acceleration commands
        clip = B.clip
        exy, ezm, eym = g.max_error_xy, g.max_error_z, g.max_error_yaw
        ex, dex = clip(x - xd, -exy, exy), vx - vxd
        sx = dex + cx.lam * ex
        self.xi_x = xi = self._adapt(self.xi_x, sx, cx, live)
        ax = axd - cx.lam * dex - xi * ex - cx.mu * tanh(sx / cx.phi)
        ey, dey = clip(y - yd, -exy, exy), vy - vyd
        sy = dey + cx.lam * ey
        self.xi_y = xi = self._adapt(self.xi_y, sy, cx, live)
        ay = ayd - cx.lam * dey - xi * ey - cx.mu * tanh(sy / cx.phi)
        # z: thrust
        ez, dez = clip(z - zd, -ezm, ezm), vz - vzd
        sz = dez + cz.lam * ez
        self.xi_z = xi = self._adapt(self.xi_z, sz, cz, live)
        azc = azd - cz.lam * dez - xi * ez
        rob = cz.mu * tanh(sz / cz.phi)
        tilt = B.maximum(B.cos(ph) * B.cos(th), 0.5)
        u1 = B.maximum(p.m * (azc + p.g) / tilt - rob, 0.0)
        # tilt set-points through the command filter
        phc, thc, _ = tilt_from_accel(ax, ay, azc - rob / p.m, ps, p.g, g.max_tilt, B)
        self.fp, self.fdp, ddp = self._filter(self.fp, self.fdp, phc)
        self.ft, self.fdt, ddt = self._filter(self.ft, self.fdt, thc)
        # attitude
        e, de = ph - self.fp, dph - self.fdp
        sp = de + ca.lam * e
        self.xi_p = xi = self._adapt(self.xi_p, sp, ca, live)
        u2 = (p.ix / p.l) * (ddp - ca.lam * de - xi * e) - ca.mu * tanh(sp / ca.phi)
        e, de = th - self.ft, dth - self.fdt
        st = de + ca.lam * e
        self.xi_t = xi = self._adapt(self.xi_t, st, ca, live)
        u3 = (p.iy / p.l) * (ddt - ca.lam * de - xi * e) - ca.mu * tanh(st / ca.phi)
        e, de = clip(wrap_pi(ps - psd), -eym, eym), dps - dpsd
        sps = de + cy.lam * e
        self.xi_s = xi = self._adapt(self.xi_s, sps, cy, live)
        u4 = p.iz * (-cy.lam * de - xi * e) - cy.mu * tanh(sps / cy.phi)
        return u1, u2, u3, u4
