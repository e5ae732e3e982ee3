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
        self._k = {
            name: (c.lam, c.xi0, c.gamma, c.sigma, c.mu, 1.0 / c.phi, c.xi_max)
            for name, c in (("xy", g.xy), ("z", g.z), ("att", g.att), ("yaw", g.yaw))
        }
        self._ixl, self._iyl = params.ix / params.l, params.iy / params.l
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

    def _filter(self, f, df, cmd):
        """Critically damped command filter: returns (value, rate, acceleration)."""
        m00, m01, m10, m11 = self.phi_f
        w = self.gains.filter_omega
        e = f - cmd
        e, df = m00 * e + m01 * df, m10 * e + m11 * df
        return cmd + e, df, -2.0 * w * df - w * w * e

    def compute(self, s, ref):
        B, g, p, h = self.B, self.gains, self.p, self.dt
        tanh, clip, fabs = B.tanh, B.clip, B.fabs
        x, y, z, vx, vy, vz, ph, th, ps, dph, dth, dps = s
        xd, yd, zd, vxd, vyd, vzd, axd, ayd, azd, psd, dpsd = ref
        live = 1.0 - self.hold
        exy, ezm, eym = g.max_error_xy, g.max_error_z, g.max_error_yaw
        # xi <- clip(xi + h (gamma |s| - sigma (xi - xi0)), xi0, xi_max), per channel below
        lam, xi0, gam, sig, mu, iphi, xim = self._k["xy"]
        ex, dex = clip(x - xd, -exy, exy), vx - vxd
        sx = dex + lam * ex
        self.xi_x = xi = clip(
            self.xi_x + h * (live * gam * fabs(sx) - sig * (self.xi_x - xi0)), xi0, xim
        )
        ax = axd - lam * dex - xi * ex - mu * tanh(sx * iphi)
        ey, dey = clip(y - yd, -exy, exy), vy - vyd
        sy = dey + lam * ey
        self.xi_y = xi = clip(
            self.xi_y + h * (live * gam * fabs(sy) - sig * (self.xi_y - xi0)), xi0, xim
        )
        ay = ayd - lam * dey - xi * ey - mu * tanh(sy * iphi)
        # z: thrust
        lam, xi0, gam, sig, mu, iphi, xim = self._k["z"]
        ez, dez = clip(z - zd, -ezm, ezm), vz - vzd
        sz = dez + lam * ez
        self.xi_z = xi = clip(
            self.xi_z + h * (live * gam * fabs(sz) - sig * (self.xi_z - xi0)), xi0, xim
        )
        azc = azd - lam * dez - xi * ez
        rob = mu * tanh(sz * iphi)
        tilt = B.maximum(B.cos(ph) * B.cos(th), 0.5)
        u1 = B.maximum(p.m * (azc + p.g) / tilt - rob, 0.0)
        # tilt set-points through the command filter
        phc, thc, _ = tilt_from_accel(ax, ay, azc - rob / p.m, ps, p.g, g.max_tilt, B)
        self.fp, self.fdp, ddp = self._filter(self.fp, self.fdp, phc)
        self.ft, self.fdt, ddt = self._filter(self.ft, self.fdt, thc)
        # attitude
        lam, xi0, gam, sig, mu, iphi, xim = self._k["att"]
        e, de = ph - self.fp, dph - self.fdp
        sp = de + lam * e
        self.xi_p = xi = clip(
            self.xi_p + h * (live * gam * fabs(sp) - sig * (self.xi_p - xi0)), xi0, xim
        )
        u2 = self._ixl * (ddp - lam * de - xi * e) - mu * tanh(sp * iphi)
        e, de = th - self.ft, dth - self.fdt
        st = de + lam * e
        self.xi_t = xi = clip(
            self.xi_t + h * (live * gam * fabs(st) - sig * (self.xi_t - xi0)), xi0, xim
        )
        u3 = self._iyl * (ddt - lam * de - xi * e) - mu * tanh(st * iphi)
        lam, xi0, gam, sig, mu, iphi, xim = self._k["yaw"]
        e, de = clip(wrap_pi(ps - psd), -eym, eym), dps - dpsd
        sps = de + lam * e
        self.xi_s = xi = clip(
            self.xi_s + h * (live * gam * fabs(sps) - sig * (self.xi_s - xi0)), xi0, xim
        )
        u4 = p.iz * (-lam * de - xi * e) - mu * tanh(sps * iphi)
        return u1, u2, u3, u4
