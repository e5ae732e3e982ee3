"""Quadrotor rigid-body dynamics (paper Eqs. 1-4 in Bouabdallah's form), rotor mixing and RK4.

Frame and state (PAPER_NOTES §3.2): world ENU, x east, y north, z up; ground is z = 0. The
state of one vehicle is ``X = [x, y, z, vx, vy, vz, phi, theta, psi, dphi, dtheta, dpsi]``:
position (m), velocity (m/s), Z-Y-X Euler angles roll/pitch/yaw (rad; yaw from +x east,
counter-clockwise) and their time derivatives (rad/s). Translational equations, with
``v_rel = v - v_wind``::

    ddx = (c_phi s_theta c_psi + s_phi s_psi) U1/m - Kd v_rel_x/m
    ddy = (c_phi s_theta s_psi - s_phi c_psi) U1/m - Kd v_rel_y/m
    ddz = c_phi c_theta U1/m - g - Kd v_rel_z/m

Rotational (sign-clean form; the paper's "+1" and "psi'' theta" terms are typesetting noise)::

    ddphi   = dtheta dpsi (Iy - Iz)/Ix - (Jr/Ix) dtheta Omega_r + (l/Ix) U2
    ddtheta = dphi dpsi (Iz - Ix)/Iy + (Jr/Iy) dphi Omega_r + (l/Iy) U3
    ddpsi   = dphi dtheta (Ix - Iy)/Iz + U4/Iz

Rotors 1..4 in the FLU body frame: 1 front (+x), 2 right (-y), 3 back (-x), 4 left (+y);
1 and 3 spin counter-clockwise seen from above, 2 and 4 clockwise (so faster 2/4 yaw the body
counter-clockwise, +psi)::

    U1 = b sum(Omega_i^2)            total thrust (N)
    U2 = b (Omega_4^2 - Omega_2^2)   roll force difference (N), torque = l U2
    U3 = b (Omega_3^2 - Omega_1^2)   pitch force difference (N), torque = l U3
    U4 = d (Omega_2^2 + Omega_4^2 - Omega_1^2 - Omega_3^2)   yaw torque (N m)
    Omega_r = -Omega_1 + Omega_2 - Omega_3 + Omega_4

All functions work per component (see :mod:`.backend`): each argument is a float for one
vehicle or an (N,) array for a batch. Rotor speeds and wind are held constant over a step.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .backend import SCALAR, VECTOR
from .params import QuadParams

STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "dphi", "dtheta", "dpsi")


def constants(p: QuadParams) -> SimpleNamespace:
    """Precomputed coefficients of the equations of motion (all SI)."""
    return SimpleNamespace(
        g=p.g,
        inv_m=1.0 / p.m,
        kdm=p.kd / p.m,
        a1=(p.iy - p.iz) / p.ix,
        a2=(p.iz - p.ix) / p.iy,
        a3=(p.ix - p.iy) / p.iz,
        b1=p.jr / p.ix,
        b2=p.jr / p.iy,
        c1=p.l / p.ix,
        c2=p.l / p.iy,
        c3=1.0 / p.iz,
        b=p.b,
        d=p.d,
        w2max=p.omega_max**2,
    )


def mix(u1, u2, u3, u4, c, B):
    """Inverse mixer with actuator priorities: (U1, U2, U3, U4) -> rotor speeds (rad/s).

    Squared speeds ``Omega_i^2 = t + roll/pitch part + yaw part`` must lie in
    ``[0, Omega_max^2]``. Like ArduPilot's and PX4's mixers this keeps roll/pitch first
    (scaled down only if they alone exceed the range), then moves the collective ``t``
    into the range that leaves them intact, and finally limits yaw to the headroom left, so
    saturation never costs attitude authority.
    """
    t = u1 * (0.25 / c.b)
    r = u2 * (0.5 / c.b)
    pt = u3 * (0.5 / c.b)
    y = u4 * (0.25 / c.d)
    w2max = c.w2max
    clip, sqrt, fabs, maximum = B.clip, B.sqrt, B.fabs, B.maximum
    ar, ap = fabs(r), fabs(pt)
    m = maximum(ar, ap)
    sc = B.minimum(0.5 * w2max / maximum(m, 1e-9), 1.0)
    r, pt, ar, ap, m = r * sc, pt * sc, ar * sc, ap * sc, m * sc
    t = clip(t, m, w2max - m)
    y = clip(y, -B.minimum(w2max - t - ap, t - ar), B.minimum(w2max - t - ar, t - ap))
    w1 = sqrt(clip(t - pt - y, 0.0, w2max))
    w2 = sqrt(clip(t - r + y, 0.0, w2max))
    w3 = sqrt(clip(t + pt - y, 0.0, w2max))
    w4 = sqrt(clip(t + r + y, 0.0, w2max))
    return w1, w2, w3, w4


def forces(w1, w2, w3, w4, c):
    """Rotor speeds (rad/s) -> (U1, U2, U3, U4, Omega_r)."""
    s1, s2, s3, s4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    b = c.b
    return (
        b * (s1 + s2 + s3 + s4),
        b * (s4 - s2),
        b * (s3 - s1),
        c.d * (s2 + s4 - s1 - s3),
        -w1 + w2 - w3 + w4,
    )


def rk4(s, u1, u2, u3, u4, omr, wx, wy, wz, c, B, h):
    """One classical RK4 step of length h (s) with inputs held; returns the new 12 components."""
    x, y, z, vx, vy, vz, ph, th, ps, p, q, r = s
    sin, cos = B.sin, B.cos
    t1 = u1 * c.inv_m
    tp, tq, tr = c.c1 * u2, c.c2 * u3, c.c3 * u4
    kdm, g, a1, a2, a3 = c.kdm, c.g, c.a1, c.a2, c.a3
    bo1, bo2 = c.b1 * omr, c.b2 * omr
    kwx, kwy, kwz = kdm * wx, kdm * wy, kdm * wz + g

    def f(vx, vy, vz, ph, th, ps, p, q, r):
        sph, cph, sth, cth, sps, cps = sin(ph), cos(ph), sin(th), cos(th), sin(ps), cos(ps)
        cs = cph * sth
        return (
            (cs * cps + sph * sps) * t1 - kdm * vx + kwx,
            (cs * sps - sph * cps) * t1 - kdm * vy + kwy,
            cph * cth * t1 - kdm * vz - kwz,
            q * (r * a1 - bo1) + tp,
            p * (r * a2 + bo2) + tq,
            p * q * a3 + tr,
        )

    h2 = 0.5 * h
    a_1, b_1, c_1, d_1, e_1, f_1 = f(vx, vy, vz, ph, th, ps, p, q, r)
    vx2, vy2, vz2 = vx + h2 * a_1, vy + h2 * b_1, vz + h2 * c_1
    p2, q2, r2 = p + h2 * d_1, q + h2 * e_1, r + h2 * f_1
    a_2, b_2, c_2, d_2, e_2, f_2 = f(
        vx2, vy2, vz2, ph + h2 * p, th + h2 * q, ps + h2 * r, p2, q2, r2
    )
    vx3, vy3, vz3 = vx + h2 * a_2, vy + h2 * b_2, vz + h2 * c_2
    p3, q3, r3 = p + h2 * d_2, q + h2 * e_2, r + h2 * f_2
    a_3, b_3, c_3, d_3, e_3, f_3 = f(
        vx3, vy3, vz3, ph + h2 * p2, th + h2 * q2, ps + h2 * r2, p3, q3, r3
    )
    vx4, vy4, vz4 = vx + h * a_3, vy + h * b_3, vz + h * c_3
    p4, q4, r4 = p + h * d_3, q + h * e_3, r + h * f_3
    a_4, b_4, c_4, d_4, e_4, f_4 = f(
        vx4, vy4, vz4, ph + h * p3, th + h * q3, ps + h * r3, p4, q4, r4
    )
    h6 = h / 6.0
    return [
        x + h6 * (vx + 2.0 * (vx2 + vx3) + vx4),
        y + h6 * (vy + 2.0 * (vy2 + vy3) + vy4),
        z + h6 * (vz + 2.0 * (vz2 + vz3) + vz4),
        vx + h6 * (a_1 + 2.0 * (a_2 + a_3) + a_4),
        vy + h6 * (b_1 + 2.0 * (b_2 + b_3) + b_4),
        vz + h6 * (c_1 + 2.0 * (c_2 + c_3) + c_4),
        ph + h6 * (p + 2.0 * (p2 + p3) + p4),
        th + h6 * (q + 2.0 * (q2 + q3) + q4),
        ps + h6 * (r + 2.0 * (r2 + r3) + r4),
        p + h6 * (d_1 + 2.0 * (d_2 + d_3) + d_4),
        q + h6 * (e_1 + 2.0 * (e_2 + e_3) + e_4),
        r + h6 * (f_1 + 2.0 * (f_2 + f_3) + f_4),
    ]


def ground_contact_scalar(old, new):
    """Ground at z = 0 for one vehicle: no sinking, no sliding; flat and still when resting.

    Returns ``(state, on_ground)``. A vehicle whose step ends at or below the ground is put
    back at its previous horizontal position and yaw, level, with all rates zero (an
    inelastic touchdown); a vehicle whose thrust exceeds its weight climbs out normally.
    """
    if new[2] > 0.0:
        return new, False
    return [old[0], old[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, old[8], 0.0, 0.0, 0.0], True


def ground_contact_vector(old, new):
    """Batch form of :func:`ground_contact_scalar`; components are (N,) arrays."""
    hit = new[2] <= 0.0
    if not hit.any():
        return new, hit
    out = [np.where(hit, 0.0, comp) for comp in new]
    out[0] = np.where(hit, old[0], new[0])
    out[1] = np.where(hit, old[1], new[1])
    out[8] = np.where(hit, old[8], new[8])
    return out, hit


def step(state, omega, wind, params: QuadParams | None = None, dt: float = 0.002):
    """Pure batch step: ``(state (N,12), omega (N,4) rad/s, wind (N,3) m/s) -> state (N,12)``.

    Rotor speeds and wind are held over ``dt``; ground contact at z = 0 is applied.
    """
    c = constants(params or QuadParams())
    st = np.asarray(state, dtype=float)
    om = np.asarray(omega, dtype=float)
    wi = np.asarray(wind, dtype=float)
    s = [st[:, k] for k in range(12)]
    u = forces(om[:, 0], om[:, 1], om[:, 2], om[:, 3], c)
    new = rk4(s, *u, wi[:, 0], wi[:, 1], wi[:, 2], c, VECTOR, dt)
    new, _ = ground_contact_vector(s, new)
    return np.column_stack(new)


def step_one(state, omega, wind, params: QuadParams | None = None, dt: float = 0.002):
    """Pure single-vehicle step on plain floats (the fast path); sequences of length 12/4/3."""
    c = constants(params or QuadParams())
    s = [float(v) for v in state]
    u = forces(*(float(w) for w in omega), c)
    new = rk4(s, *u, float(wind[0]), float(wind[1]), float(wind[2]), c, SCALAR, dt)
    return ground_contact_scalar(s, new)[0]
