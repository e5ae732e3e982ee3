"""LiPo battery: capacity, drain from rotor power, voltage sag, remaining fraction.

Electrical power = shaft power / efficiency + avionics, with shaft power of rotor i equal to
its drag torque times speed, ``d Omega_i^3`` (W). The pack is an open-circuit voltage
E(state of charge) behind an internal resistance R: ``P = (E - I R) I`` gives the current
``I = (E - sqrt(E^2 - 4 R P)) / 2R`` and the terminal voltage ``V = E - I R`` (sag).
Charge is integrated exactly per update, so the consumed charge never decreases (except when
a pack is swapped: :meth:`Battery.set_charge`). With the defaults (3S 2200 mAh, 60 mOhm, 70 %
motor + ESC efficiency, 6 W of avionics and thermal payload) the OS4 hovers on about 55 W
(4.5 A at 12.2 V) and cruises at 8 m/s on about 59 W: some 25 minutes from full to empty
(tests/sim_vehicle/core/test_endurance.py, sim_vehicle/README.md); at the 5 m/s survey speed
57 W, 25.8 min, which the planner's vehicle profile (25 min at cruise, gcs/planning/vehicle.py)
agrees with (tests/sim_vehicle/test_planned_sortie_energy.py). Updated with the wind
(every 20 ms), from the mean shaft power since the last update.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

# Typical LiPo open-circuit voltage per cell (V) against state of charge.
OCV_SOC = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
OCV_CELL = (3.27, 3.61, 3.69, 3.71, 3.73, 3.75, 3.77, 3.79, 3.84, 3.91, 4.08, 4.20)


@dataclass(frozen=True)
class BatteryParams:
    """Pack parameters: cells in series, capacity (mAh), pack resistance (ohm), efficiency of
    motors + ESCs (shaft W / electrical W), avionics and payload load (W: flight controller,
    GNSS, radio ~3 W; thermal camera core, gimbal and companion computer ~3 W)."""

    cells: int = 3
    capacity_mah: float = 2200.0
    r_internal: float = 0.06
    efficiency: float = 0.7
    avionics_w: float = 6.0


@dataclass(frozen=True)
class BatteryState:
    """Snapshot for one vehicle: terminal voltage (V), current (A), remaining (0..1), mAh used."""

    voltage: float
    current: float
    remaining: float
    consumed_mah: float


def ocv_scalar(soc: float) -> float:
    """Open-circuit voltage of one cell at state of charge ``soc`` (0..1)."""
    if soc <= 0.0:
        return OCV_CELL[0]
    if soc >= 1.0:
        return OCV_CELL[-1]
    k = bisect.bisect_right(OCV_SOC, soc) - 1
    f = (soc - OCV_SOC[k]) / (OCV_SOC[k + 1] - OCV_SOC[k])
    return OCV_CELL[k] + f * (OCV_CELL[k + 1] - OCV_CELL[k])


class Battery:
    """Battery state of ``n`` vehicles on one backend (floats or (n,) arrays)."""

    def __init__(self, n: int, backend, params: BatteryParams | None = None):
        self.p = params or BatteryParams()
        self.B = backend
        self.scalar = backend.name == "scalar"
        # two arrays, not one: set_charge writes both, and until the first update a charge
        # set before it was zeroed again by its current (a BATTERY_RESET right after boot
        # left the pack full)
        self.consumed_mah = 0.0 if self.scalar else np.zeros(n)
        self.current = 0.0 if self.scalar else np.zeros(n)
        # per-vehicle pack size (mAh): a vehicle may carry another pack than the default
        self.capacity = self.p.capacity_mah if self.scalar else np.full(n, self.p.capacity_mah)
        full = ocv_scalar(1.0) * self.p.cells
        self.voltage = full if self.scalar else np.full(n, full)

    def _ocv(self, soc):
        if self.scalar:
            return ocv_scalar(soc)
        return np.interp(soc, OCV_SOC, OCV_CELL)

    def remaining(self):
        r = 1.0 - self.consumed_mah / self.capacity
        return self.B.clip(r, 0.0, 1.0)

    def update(self, shaft_power, dt: float) -> None:
        """Drain for ``dt`` seconds at mean shaft power ``shaft_power`` (W)."""
        p, B = self.p, self.B
        e = self._ocv(self.remaining()) * p.cells
        pe = shaft_power / p.efficiency + p.avionics_w
        r = p.r_internal
        disc = B.maximum(e * e - 4.0 * r * pe, 0.0)
        i = (e - B.sqrt(disc)) / (2.0 * r)
        self.current = i
        self.voltage = e - i * r
        self.consumed_mah = self.consumed_mah + i * dt / 3.6

    def reset(self, j) -> None:
        """Full charge for vehicle j (None: scalar)."""
        self.set_charge(j, 1.0)

    def set_charge(self, j, remaining: float, capacity_mah: float | None = None) -> None:
        """Vehicle j (None: scalar) now carries a pack of ``capacity_mah`` (None: the same size)
        charged to ``remaining`` (0..1, clipped): a battery swap, or a sudden loss of charge.
        The voltage is the new open-circuit voltage until the next update."""
        rem = min(max(float(remaining), 0.0), 1.0)
        if capacity_mah is not None:
            if not capacity_mah > 0:
                raise ValueError(f"battery capacity must be > 0 mAh, got {capacity_mah}")
            if j is None:
                self.capacity = float(capacity_mah)
            else:
                self.capacity[j] = float(capacity_mah)
        cap = self.capacity if j is None else self.capacity[j]
        volt = ocv_scalar(rem) * self.p.cells
        if j is None:
            self.consumed_mah, self.current, self.voltage = (1.0 - rem) * cap, 0.0, volt
        else:
            self.consumed_mah[j] = (1.0 - rem) * cap
            self.current[j] = 0.0
            self.voltage[j] = volt

    def snapshot(self, j) -> BatteryState:
        rem = self.remaining()
        if j is None:
            return BatteryState(
                float(self.voltage), float(self.current), float(rem), float(self.consumed_mah)
            )
        return BatteryState(
            float(self.voltage[j]),
            float(self.current[j]),
            float(rem[j]),
            float(self.consumed_mah[j]),
        )
