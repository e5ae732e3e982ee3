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
from .controller import (
    check_finite,
    critically_damped,
    per_vehicle,
    set_component,
    tilt_from_accel,
    zeros,
)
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

    gains_type = ASMCGains

    def __init__(self, n: int, params: QuadParams, backend, dt: float, gains=None):
        self.n, self.p, self.B, self.dt = n, params, backend, dt
        self.gains = g = gains or ASMCGains()  # construction gains; per vehicle: gains_of(j)
        self._per = [g] * n
        self.version = 0  # bumped by set_gains (the compiled backend re-reads the gains)
        self._load()
        self._ixl, self._iyl = params.ix / params.l, params.iy / params.l
        for name, _ in self._XI:
            setattr(self, name, zeros(n, backend))
        for name in self._FILT:
            setattr(self, name, zeros(n, backend))
        self.hold = zeros(n, backend)
        self.reset(None if backend.name == "scalar" else slice(None))

    def _row(self, g: ASMCGains) -> tuple[float, ...]:
        """Every number compute() needs from one vehicle's gains, flat."""
        out: list[float] = []
        for c in (g.xy, g.z, g.att, g.yaw):
            out += (c.lam, c.xi0, c.gamma, c.sigma, c.mu, 1.0 / c.phi, c.xi_max)
        out += (g.max_error_xy, g.max_error_z, g.max_error_yaw, g.max_tilt, g.filter_omega)
        return (*out, *critically_damped(g.filter_omega, self.dt))

    def _load(self) -> None:
        """Effective gains: plain floats where all vehicles agree, else (n,) arrays."""
        cols = [per_vehicle(col, self.B) for col in zip(*map(self._row, self._per), strict=True)]
        self._kxy, self._kz, self._katt, self._kyaw = (
            tuple(cols[k : k + 7]) for k in range(0, 28, 7)
        )
        self._exy, self._ezm, self._eym, self._tilt, self._w = cols[28:33]
        self.phi_f = tuple(cols[33:37])

    def gains_of(self, j) -> ASMCGains:
        """Gains of vehicle ``j`` (None: scalar backend)."""
        return self._per[0 if j is None else j]

    def set_gains(self, j, gains: ASMCGains) -> None:
        """New gains for vehicle ``j`` from the next compute() on; its state is kept.

        CHOICE: the adaptive gains keep their current value, clipped to the new
        ``[xi_0, xi_max]`` of their channel; the command filter keeps its state.
        """
        for c in (gains.xy, gains.z, gains.att, gains.yaw):
            if not (c.lam > 0 and c.phi > 0 and 0 <= c.xi0 <= c.xi_max):
                raise ValueError(f"ASMC channel needs lam > 0, phi > 0, 0 <= xi0 <= xi_max: {c}")
        check_finite(gains)
        self.version += 1
        if j is None:
            self._per = [gains]
            self.gains = gains
        else:
            self._per = list(self._per)
            self._per[j] = gains
        self._load()
        for name, ch in self._XI:
            c = getattr(gains, ch)
            v = getattr(self, name)
            v = float(v if j is None else v[j])
            set_component(self, name, j, min(max(v, c.xi0), c.xi_max))

    def reset(self, j) -> None:
        g = self.gains if isinstance(j, slice) else self.gains_of(j)
        for name, ch in self._XI:
            set_component(self, name, j, getattr(g, ch).xi0)
        for name in self._FILT:
            set_component(self, name, j, 0.0)

    def _filter(self, f, df, cmd):
        """Critically damped command filter: returns (value, rate, acceleration)."""
        m00, m01, m10, m11 = self.phi_f
        w = self._w
        e = f - cmd
        e, df = m00 * e + m01 * df, m10 * e + m11 * df
        return cmd + e, df, -2.0 * w * df - w * w * e

    def compute(self, s, ref):
        B, p, h = self.B, self.p, self.dt
        tanh, clip, fabs = B.tanh, B.clip, B.fabs
        x, y, z, vx, vy, vz, ph, th, ps, dph, dth, dps = s
        xd, yd, zd, vxd, vyd, vzd, axd, ayd, azd, psd, dpsd = ref
        live = 1.0 - self.hold
        exy, ezm, eym = self._exy, self._ezm, self._eym
        # xi <- clip(xi + h (gamma |s| - sigma (xi - xi0)), xi0, xi_max), per channel below
        lam, xi0, gam, sig, mu, iphi, xim = self._kxy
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
        lam, xi0, gam, sig, mu, iphi, xim = self._kz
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
        phc, thc, _ = tilt_from_accel(ax, ay, azc - rob / p.m, ps, p.g, self._tilt, B)
        self.fp, self.fdp, ddp = self._filter(self.fp, self.fdp, phc)
        self.ft, self.fdt, ddt = self._filter(self.ft, self.fdt, thc)
        # attitude
        lam, xi0, gam, sig, mu, iphi, xim = self._katt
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
        lam, xi0, gam, sig, mu, iphi, xim = self._kyaw
        e, de = clip(wrap_pi(ps - psd), -eym, eym), dps - dpsd
        sps = de + lam * e
        self.xi_s = xi = clip(
            self.xi_s + h * (live * gam * fabs(sps) - sig * (self.xi_s - xi0)), xi0, xim
        )
        u4 = p.iz * (-lam * de - xi * e) - mu * tanh(sps * iphi)
        return u1, u2, u3, u4
