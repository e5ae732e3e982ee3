"""The controller interface shared by the ASMC and the cascaded PID, and their common parts.

A controller maps the vehicle state and the reference to the four virtual inputs
``(U1, U2, U3, U4)`` of :mod:`.dynamics` (thrust N, roll and pitch force differences N, yaw
torque N m). Its own state (adaptive gains, integrators, filters) lives inside it, per vehicle.

Interface (duck-typed, see :class:`Controller`):

* ``Ctrl(n, params, backend, dt)``: ``n`` vehicles; with the scalar backend ``n`` is 1 and
  every value is a float, with the vector backend values are (n,) arrays.
* ``compute(s, ref) -> (u1, u2, u3, u4)``: ``s`` is the 12-component state of
  :mod:`.dynamics`; ``ref`` the 11 reference components
  ``(x_d, y_d, z_d, vx_d, vy_d, vz_d, ax_d, ay_d, az_d, psi_d, dpsi_d)``, ENU, SI. Called once
  per physics step (dt), it also advances the controller's internal state by dt.
* ``reset(j)``: forget the internal state of vehicle ``j`` (index, or None for scalar).
* ``gains_type``, ``gains_of(j)``, ``set_gains(j, gains)``: the gains dataclass, the gains of
  vehicle ``j``, and new gains for vehicle ``j`` only, used from the next ``compute`` on
  without resetting its state. Per-vehicle gains are kept as plain floats while all vehicles
  of a group agree and as (n,) arrays once they differ, so ``compute`` does the same
  arithmetic either way (no per-step lookups or branches).
"""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass
from typing import Protocol

REF_NAMES = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "psi", "dpsi")


class Controller(Protocol):
    name: str

    def compute(self, s, ref): ...

    def reset(self, j) -> None: ...

    def gains_of(self, j): ...

    def set_gains(self, j, gains) -> None: ...


def set_component(obj, name: str, j, value) -> None:
    """Set attribute ``name`` of ``obj`` for vehicle ``j`` (None: scalar backend)."""
    if j is None:
        setattr(obj, name, value)
    else:
        getattr(obj, name)[j] = value


def zeros(n: int, backend):
    """A fresh zero component for ``n`` vehicles in ``backend``."""
    if backend.name == "scalar":
        return 0.0
    import numpy as np

    return np.zeros(n)


def per_vehicle(values, backend):
    """One gain value over the vehicles of a group: a float when they all agree (always with the
    scalar backend), else an (n,) array."""
    values = [float(v) for v in values]
    first = values[0]
    if backend.name == "scalar" or all(v == first for v in values):
        return first
    import numpy as np

    return np.array(values)


def check_finite(gains) -> None:
    """Raise ValueError if a number of ``gains`` (nested dataclasses included) is not finite."""
    for f in fields(gains):
        v = getattr(gains, f.name)
        if is_dataclass(v):
            check_finite(v)
        elif not math.isfinite(v):
            raise ValueError(f"gain {f.name} must be finite, got {v!r}")


def critically_damped(omega: float, h: float) -> tuple[float, float, float, float]:
    """Exact transition matrix over h of e'' + 2 omega e' + omega^2 e = 0 (row-major)."""
    ex = math.exp(-omega * h)
    return (ex * (1.0 + omega * h), ex * h, -ex * omega * omega * h, ex * (1.0 - omega * h))


def tilt_from_accel(ax, ay, azc, psi, g, max_tilt, B):
    """Roll/pitch set-points (rad) that point the thrust along (ax, ay, azc + g), world ENU.

    Returns ``(phi_d, theta_d, thrust_per_mass)``; the angles are clipped to ``max_tilt``.
    From ddx = (c_phi s_theta c_psi + s_phi s_psi) T and ddy = (c_phi s_theta s_psi -
    s_phi c_psi) T (PAPER_NOTES §3.3).
    """
    sps, cps = B.sin(psi), B.cos(psi)
    up = B.maximum(azc + g, 0.1 * g)
    tpm = B.sqrt(ax * ax + ay * ay + up * up)
    phi = B.asin(B.clip((ax * sps - ay * cps) / tpm, -1.0, 1.0))
    theta = B.atan2(ax * cps + ay * sps, up)
    return B.clip(phi, -max_tilt, max_tilt), B.clip(theta, -max_tilt, max_tilt), tpm


def make_controller(name: str, n: int, params, backend, dt: float, gains=None):
    """Build a registered controller by name ("asmc" or "pid")."""
    from .asmc import ASMC
    from .pid import CascadedPID

    registry = {"asmc": ASMC, "pid": CascadedPID}
    if name not in registry:
        raise ValueError(f"unknown controller {name!r}; choose one of {sorted(registry)}")
    return registry[name](n, params, backend, dt, gains)


CONTROLLER_NAMES = ("asmc", "pid")
