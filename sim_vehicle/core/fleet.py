"""Fleet: many simulated quadrotors in one process, the flight core's public entry point.

Pure simulation: no sockets, no wall clock, no MAVLink. World frame ENU (x east, y north,
z up, metres; ground at z = 0); angles in rad (yaw from +x east, counter-clockwise). See
:mod:`sim_vehicle.core` for the API summary and :mod:`.frames` for NED conversions.
"""

from __future__ import annotations

import math

import numpy as np

from .backend import SCALAR, VECTOR, wrap_pi
from .battery import BatteryParams, BatteryState
from .compiled import AVAILABLE as COMPILED
from .compiled import CompiledGroup
from .controller import CONTROLLER_NAMES, set_component
from .group import VehicleGroup
from .params import QuadParams
from .reference import Reference
from .wind import WindPreset, resolve

# Below this many vehicles a loop of scalar (plain-float) vehicles beats one numpy batch,
# whose per-call overhead is independent of N (measured by bench/bench_flight_speed.py).
SCALAR_MAX = 16


def _per_vehicle(value, n: int, what: str) -> list:
    if isinstance(value, str | WindPreset) or value is None:
        return [value] * n
    out = list(value)
    if len(out) != n:
        raise ValueError(f"{what}: expected {n} entries, got {len(out)}")
    return out


class Fleet:
    """``n`` independent quadrotors sharing one sim clock.

    Args:
        n: number of vehicles, indexed 0..n-1.
        params: :class:`QuadParams` (OS4 defaults).
        controller: "asmc" or "pid", or one name per vehicle.
        wind: preset name ("none", "light", "medium", "strong"), a :class:`WindPreset`, or one
            per vehicle. Each vehicle's wind is seeded by ``(seed, index)`` only, so it does
            not depend on ``n`` or on the backend.
        seed: random seed.
        dt: physics and control step (s), 2 ms by default.
        battery: :class:`BatteryParams`.
        gains: controller gains (:class:`ASMCGains` / :class:`PIDGains`), None for defaults.
        backend: "scalar" (one plain-float group per vehicle), "vector" (one numpy batch per
            controller), "compiled" (the ASMC vehicles in one group stepped by the C loop of
            :mod:`.compiled`, bit for bit the scalar flight; PID vehicles as "auto" would) or
            "auto" (compiled where the extension is built, else scalar up to ``SCALAR_MAX``
            vehicles and vector beyond).
        wind_every: wind and battery update period in steps.

    Vehicles start landed at the origin with motors disabled; use :meth:`reset`.
    """

    def __init__(
        self,
        n: int = 1,
        params: QuadParams | None = None,
        controller="asmc",
        wind="none",
        seed: int = 0,
        dt: float = 0.002,
        *,
        battery: BatteryParams | None = None,
        gains=None,
        backend: str = "auto",
        wind_every: int = 10,
    ):
        if n < 1:
            raise ValueError("n must be >= 1")
        self.n, self.dt, self.seed = n, float(dt), seed
        self.params = params or QuadParams()
        ctrls = _per_vehicle(controller, n, "controller")
        for c in ctrls:
            if c not in CONTROLLER_NAMES:
                raise ValueError(f"unknown controller {c!r}; choose one of {CONTROLLER_NAMES}")
        winds = [resolve(w if w is not None else "none") for w in _per_vehicle(wind, n, "wind")]
        if backend == "auto":
            backend = "compiled" if COMPILED else ("scalar" if n <= SCALAR_MAX else "vector")
        if backend not in ("scalar", "vector", "compiled"):
            raise ValueError("backend must be 'auto', 'scalar', 'vector' or 'compiled'")
        if backend == "compiled" and not COMPILED:
            raise ValueError("backend 'compiled': sim_vehicle.core._kernel is not built")
        self.backend = backend
        self.groups: list[VehicleGroup] = []
        self._loc: list[tuple[VehicleGroup, int | None]] = [None] * n  # type: ignore[list-item]

        def group(ids, ctrl, be):
            return VehicleGroup(
                ids,
                self.params,
                ctrl,
                [winds[i] for i in ids],
                seed,
                self.dt,
                be,
                battery,
                gains,
                wind_every,
            )

        if backend == "compiled":
            ids = [i for i in range(n) if ctrls[i] == "asmc"]
            if ids:
                g = CompiledGroup(
                    ids, self.params, [winds[i] for i in ids], seed, self.dt, battery, gains,
                    wind_every,
                )  # fmt: skip
                self.groups.append(g)
                for j, i in enumerate(ids):
                    self._loc[i] = (g, j)
            rest = [i for i in range(n) if ctrls[i] != "asmc"]
            for i in rest if len(rest) <= SCALAR_MAX else ():
                g = group([i], ctrls[i], SCALAR)
                self.groups.append(g)
                self._loc[i] = (g, None)
            if len(rest) > SCALAR_MAX:
                g = group(rest, ctrls[rest[0]], VECTOR)
                self.groups.append(g)
                for j, i in enumerate(rest):
                    self._loc[i] = (g, j)
        elif backend == "scalar":
            for i in range(n):
                g = group([i], ctrls[i], SCALAR)
                self.groups.append(g)
                self._loc[i] = (g, None)
        else:
            for name in dict.fromkeys(ctrls):
                ids = [i for i in range(n) if ctrls[i] == name]
                g = group(ids, name, VECTOR)
                self.groups.append(g)
                for j, i in enumerate(ids):
                    self._loc[i] = (g, j)
        self._steps = 0

    # ---------------------------------------------------------------- control
    def reset(
        self, i: int, position=(0.0, 0.0, 0.0), yaw: float = 0.0, *, motors: bool | None = None
    ) -> None:
        """Place vehicle ``i`` at ``position`` (ENU m) with heading ``yaw`` (rad), at rest.

        At z <= 0 it is landed (z = 0); above, it hovers: rotors at hover speed, reference =
        hold here. ``motors`` enables/disables the rotors; None -> enabled iff hovering.
        The controller state is reset; the battery is not (see :meth:`recharge`).
        """
        g, j = self._loc[i]
        x, y, z = (float(v) for v in position)
        z = max(z, 0.0)
        airborne = z > 0.0
        g.put(g.s, j, (x, y, z, 0, 0, 0, 0, 0, float(yaw), 0, 0, 0))
        on = airborne if motors is None else bool(motors)
        w = self.params.omega_hover if (on and airborne) else 0.0
        g.put(g.w, j, (w, w, w, w))
        g.set_scalar("enabled", j, 1.0 if on else 0.0)
        g.ctrl.reset(j)
        g.set_scalar("grounded", j, not airborne)
        set_component(g.ctrl, "hold", j, 0.0 if airborne else 1.0)
        g.attach(j, None)
        g.put(g.ref, j, Reference.hold((x, y, z), yaw).components())

    def set_reference(self, i: int, ref: Reference) -> None:
        """Set the reference (ENU; see :class:`Reference`) that vehicle ``i`` tracks.

        Detaches a follower attached with :meth:`follow`.
        """
        g, j = self._loc[i]
        if g.followers:
            g.attach(j, None)
        g.set_reference(j, ref.components())

    def follow(self, i: int, follower) -> None:
        """Let vehicle ``i`` track ``follower.components_at(t)`` at every physics step.

        ``follower`` is typically a :class:`~sim_vehicle.core.trajectory.TrajectoryFollower`;
        this is the fast way to fly a mission (no per-step Python call from the caller).
        ``None`` detaches it and holds the last reference position (zero velocity).
        """
        g, j = self._loc[i]
        if follower is None:
            if g.followers.get(j) is not None:
                g.attach(j, None)
                r = g.get(g.ref, j)
                g.put(g.ref, j, (*r[0:3], 0, 0, 0, 0, 0, 0, r[9], 0))
            return
        g.attach(j, follower)
        g.put(g.ref, j, follower.components_at(self.t))

    def follower(self, i: int):
        """The follower attached to vehicle ``i``, or None."""
        g, j = self._loc[i]
        return g.followers.get(j)

    def set_motors_enabled(self, i: int, enabled: bool) -> None:
        """Arm (rotors follow the controller) or disarm (rotors stop) vehicle ``i``."""
        g, j = self._loc[i]
        g.set_scalar("enabled", j, 1.0 if enabled else 0.0)
        if not enabled:
            g.ctrl.reset(j)

    def set_gains(self, i: int, gains) -> None:
        """Give vehicle ``i`` new controller gains from the next step on; the others keep theirs.

        ``gains`` must be an :class:`ASMCGains` for an ASMC vehicle, a :class:`PIDGains` for a
        PID one (else ValueError, as for inconsistent or non-finite gains). The vehicle's state
        is not reset: an ASMC keeps its adaptive gains (clipped to the new channel bounds
        ``[xi_0, xi_max]``) and its command filter, a PID its integrators (clipped to the new
        limits). Works alike on both backends; the step itself does no extra work.
        """
        g, j = self._loc[i]
        want = g.ctrl.gains_type
        if not isinstance(gains, want):
            raise ValueError(
                f"vehicle {i} flies {g.ctrl.name!r}: gains must be {want.__name__}, "
                f"got {type(gains).__name__}"
            )
        g.ctrl.set_gains(j, gains)

    def gains(self, i: int):
        """The gains vehicle ``i`` flies with (:class:`ASMCGains` / :class:`PIDGains`)."""
        g, j = self._loc[i]
        return g.ctrl.gains_of(j)

    def controller(self, i: int) -> str:
        """Name of vehicle ``i``'s controller ("asmc" or "pid")."""
        return self._loc[i][0].ctrl.name

    def recharge(self, i: int) -> None:
        """Put a full battery into vehicle ``i``."""
        g, j = self._loc[i]
        g.battery.reset(j)

    def set_battery(self, i: int, remaining: float = 1.0, capacity_mah: float | None = None):
        """Give vehicle ``i`` a pack of ``capacity_mah`` (None: same size as now) charged to
        ``remaining`` (0..1): a battery swap, or a sudden drop of charge (a failing cell)."""
        g, j = self._loc[i]
        g.battery.set_charge(j, remaining, capacity_mah)

    def battery_capacity(self, i: int) -> float:
        """Capacity (mAh) of the pack vehicle ``i`` carries."""
        g, j = self._loc[i]
        cap = g.battery.capacity
        return float(cap if j is None else cap[j])

    def step(self, n_steps: int = 1) -> None:
        """Advance all vehicles by ``n_steps * dt`` seconds."""
        n_steps = int(n_steps)
        if n_steps <= 0:
            return
        for g in self.groups:
            g.run(n_steps)
        self._steps += n_steps

    # ------------------------------------------------------------- telemetry
    @property
    def t(self) -> float:
        """Sim time (s) since construction."""
        return self._steps * self.dt

    @property
    def steps(self) -> int:
        return self._steps

    def _state(self, i: int, lo: int, hi: int) -> tuple[float, ...]:
        g, j = self._loc[i]
        return g.state_of(j, lo, hi)

    def position(self, i: int) -> tuple[float, float, float]:
        """ENU position (m)."""
        return self._state(i, 0, 3)

    def velocity(self, i: int) -> tuple[float, float, float]:
        """ENU velocity (m/s)."""
        return self._state(i, 3, 6)

    def attitude(self, i: int) -> tuple[float, float, float]:
        """(roll, pitch, yaw) rad, Z-Y-X Euler angles of the FLU body in ENU; yaw wrapped."""
        r, p, y = self._state(i, 6, 9)
        return r, p, float(wrap_pi(y))

    def angular_rates(self, i: int) -> tuple[float, float, float]:
        """Body angular rates (p, q, r) rad/s about the FLU body axes (paper Eq. 3)."""
        ph, th, _ = self._state(i, 6, 9)
        dph, dth, dps = self._state(i, 9, 12)
        sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
        return (dph - sth * dps, cph * dth + sph * cth * dps, -sph * dth + cph * cth * dps)

    def state(self, i: int) -> tuple[float, ...]:
        """The 12 state components of :mod:`.dynamics`."""
        return self._state(i, 0, 12)

    @property
    def states(self) -> np.ndarray:
        """All states as an (n, 12) array (a copy)."""
        return np.array([self.state(i) for i in range(self.n)])

    def rotor_speeds(self, i: int) -> tuple[float, float, float, float]:
        """Rotor speeds (rad/s) of rotors 1..4."""
        g, j = self._loc[i]
        return g.get(g.w, j)

    def reference(self, i: int) -> Reference:
        """The reference vehicle ``i`` currently tracks."""
        g, j = self._loc[i]
        r = g.get(g.ref, j)
        return Reference(pos=r[0:3], vel=r[3:6], acc=r[6:9], yaw=r[9], yaw_rate=r[10])

    def battery(self, i: int) -> BatteryState:
        """Battery snapshot: voltage (V), current (A), remaining (0..1), consumed_mah."""
        g, j = self._loc[i]
        return g.battery.snapshot(j)

    def on_ground(self, i: int) -> bool:
        """True while vehicle ``i`` rests on the ground (z = 0, held by contact)."""
        g, j = self._loc[i]
        return bool(g.grounded if j is None else g.grounded[j])

    def motors_enabled(self, i: int) -> bool:
        g, j = self._loc[i]
        return bool((g.enabled if j is None else g.enabled[j]) > 0.5)

    def wind_velocity(self, i: int) -> tuple[float, float, float]:
        """Air velocity (m/s, ENU) acting on vehicle ``i`` now."""
        g, j = self._loc[i]
        return g.get(g.wv, j)

    def positions(self) -> np.ndarray:
        """(n, 3) ENU positions."""
        return np.array([self.position(i) for i in range(self.n)])
