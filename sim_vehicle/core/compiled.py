"""The "compiled" backend: a group of ASMC vehicles stepped by the C loop of ``_kernel.c``.

Why: the per-step Python of the scalar backend (~26 us per vehicle and 2 ms step) bounds the
emulator to ~25x real time for 3 flying vehicles on a free core, and the numpy batch costs
~600 us per step whatever the fleet size, most of it per-call overhead (50 idle vehicles at
10x need 3 cores). The C loop does the same arithmetic in the same order with the same libm
functions, so a flight is bit for bit that of the scalar backend (the wind and battery, updated
every ``wind_every`` steps in Python by their numpy forms, agree with the scalar ones to
rounding); it costs well under a microsecond per vehicle and step. A vehicle resting on the
ground with its motors off skips the rigid-body step (which then provably returns the same
state): idle vehicles cost almost nothing.

The group keeps every component in persistent 2-D float64 arrays whose rows are what
:class:`~sim_vehicle.core.group.VehicleGroup` exposes (``s``, ``w``, ``ref``, ``wv``,
``enabled``, the controller's states and ``hold``), so :class:`~sim_vehicle.core.fleet.Fleet`
reads and writes them as for the vector backend. Only the ASMC is compiled; PID vehicles stay
on the Python backends. Without the extension (no C compiler at install) ``AVAILABLE`` is False
and the fleet falls back to the Python backends.
"""

from __future__ import annotations

import math

import numpy as np

from .backend import VECTOR, _clip
from .battery import ocv_scalar
from .group import VehicleGroup

try:  # built by setuptools from _kernel.c (pyproject.toml: optional extension)
    from . import _kernel
except ImportError:  # pragma: no cover - depends on the install
    _kernel = None

AVAILABLE = _kernel is not None
SCALAR_BATTERY_MAX = 8  # vehicles up to which the battery updates in plain floats
CTRL_STATE = ("xi_x", "xi_y", "xi_z", "xi_p", "xi_t", "xi_s", "fp", "fdp", "ft", "fdt")


def kernel_constants(c, p, dt: float, alpha: float) -> np.ndarray:
    """The K vector of ``_kernel.c`` (order of its enum) from :func:`.dynamics.constants`."""
    return np.array(
        [c.g, c.inv_m, c.kdm, c.a1, c.a2, c.a3, c.b1, c.b2, c.c1, c.c2, c.c3, c.b, c.d,
         c.w2max, dt, p.m, p.ix / p.l, p.iy / p.l, p.iz, alpha],
        dtype=float,
    )  # fmt: skip


class CompiledGroup(VehicleGroup):
    """ASMC vehicles ``ids`` advanced by the C loop (same constructor as VehicleGroup)."""

    def __init__(self, ids, params, winds, seed, dt, battery, gains, wind_every=10):
        if not AVAILABLE:
            raise RuntimeError("the compiled flight core (sim_vehicle.core._kernel) is not built")
        super().__init__(ids, params, "asmc", winds, seed, dt, VECTOR, battery, gains, wind_every)
        n = self.n
        self.S = np.zeros((12, n))
        self.W = np.zeros((4, n))
        self.REF = np.zeros((11, n))
        self.CT = np.zeros((10, n))
        self.WV = np.array([np.broadcast_to(np.asarray(v, float), (n,)) for v in self.wv])
        self.EN = np.zeros(n)
        self.H = np.ones(n)
        self.PACC = np.zeros(n)
        self.s, self.w, self.ref, self.wv = (
            list(self.S),
            list(self.W),
            list(self.REF),
            list(self.WV),
        )
        self.enabled, self.p_acc = self.EN, self.PACC
        ctrl = self.ctrl
        for k, name in enumerate(CTRL_STATE):
            self.CT[k] = getattr(ctrl, name)
            setattr(ctrl, name, self.CT[k])  # the controller's in-place writes land here
        ctrl.hold = self.H
        self.K = kernel_constants(self.c, params, dt, self.alpha)
        self._gains_seen = -1
        self.G = np.zeros((n, 37))

    # one numpy call instead of one per component (the runner reads and writes every vehicle
    # at 100 Hz sim)
    def state_of(self, j, lo: int, hi: int) -> tuple[float, ...]:
        return tuple(self.S[lo:hi, j].tolist())

    def set_reference(self, j, values) -> None:
        self.REF[:, j] = values

    def _battery_scalar(self, shaft: list[float], dt: float) -> None:
        """Battery.update for a few vehicles, one at a time in plain floats: the scalar
        backend's arithmetic (ocv_scalar), and for 3 vehicles at 60x a third of the cost of
        the numpy form, whose per-call overhead made it the emulator's largest single cost."""
        b = self.battery
        p = b.p
        r, cells, eff, avi = p.r_internal, p.cells, p.efficiency, p.avionics_w
        cur, volt, cons = [], [], []
        for c, cap, sp in zip(b.consumed_mah.tolist(), b.capacity.tolist(), shaft, strict=True):
            e = ocv_scalar(_clip(1.0 - c / cap, 0.0, 1.0)) * cells
            pe = sp / eff + avi
            disc = max(e * e - 4.0 * r * pe, 0.0)
            i = (e - math.sqrt(disc)) / (2.0 * r)
            cur.append(i)
            volt.append(e - i * r)
            cons.append(c + i * dt / 3.6)
        # new arrays, as Battery.update makes
        b.current, b.voltage, b.consumed_mah = np.array(cur), np.array(volt), np.array(cons)

    def _gains(self) -> np.ndarray:
        ctrl = self.ctrl
        if ctrl.version != self._gains_seen:
            self.G = np.array([ctrl._row(g) for g in ctrl._per], dtype=float).reshape(self.n, 37)
            self._gains_seen = ctrl.version
        return self.G

    def run(self, n_steps: int) -> None:
        """Advance every vehicle of the group by ``n_steps`` physics steps."""
        G = self._gains()
        h, every, n = self.dt, self.wind_every, self.n
        S, WV, PACC = self.S, self.WV, self.PACC
        args = (S, self.W, self.REF, self.CT, G, self.EN, self.H, PACC, WV, self.K, None, n)
        k, steps = self.k, self.steps
        pull = bool(self.followers)
        while n_steps > 0:
            if pull:  # the reference at the start of each step, as the Python backends
                m = 1
                self._pull_references(self.ref, steps * h)
            else:
                m = min(n_steps, every - k)
            _kernel.run(*args, m)
            n_steps -= m
            k += m
            steps += m
            if k == every:
                wx, wy, wz = self.wind.update(steps * h, S[2], S[3], S[4], S[5])
                WV[0], WV[1], WV[2] = wx, wy, wz
                shaft = self.c.d * PACC / k
                if n <= SCALAR_BATTERY_MAX:
                    self._battery_scalar(shaft.tolist(), k * h)
                else:
                    self.battery.update(shaft, k * h)
                PACC[:] = 0.0
                k = 0
        self.k, self.steps = k, steps
        self.grounded = self.H > 0.5
