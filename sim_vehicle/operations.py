"""Battery swaps and fault injection for one vehicle of the emulated fleet (issue 11).

`VehicleOps` sits beside a vehicle's `VehicleLink` and its slot in the flight core's `Fleet`;
the runner calls `tick()` every guidance tick (sim time). It

- answers MAV_CMD_BATTERY_RESET (ArduPilot semantics: param1 battery mask, bit 0 is our only
  battery; param2 the percentage the pack now holds): on a disarmed vehicle the pack in the
  flight core is swapped for one at that charge and the autopilot's estimate and battery
  failsafes follow; armed: DENIED; a mask without battery 1: FAILED (with a STATUSTEXT each);
- swaps the pack automatically (`--swap-after S`) S seconds of sim time after the vehicle, back
  from a flight, is disarmed on the ground within HOME_RADIUS of home (STATUSTEXT "Battery
  swapped: 100%"), so that a chain of sorties runs unattended;
- injects faults, from `--fault SYS:KIND@T` (T sim seconds after the vehicle first armed) or
  now (`inject`, the control interface): `link_loss` (the vehicle sends nothing and hears
  nothing, and flies on to its failsafe), `crash` (motors off: it falls), `gps_loss` (no fix:
  it lands), `battery:PERCENT` (the pack drops to PERCENT at once); the control interface also
  knows `link_restore` and `gps_restore`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav  # MAV_CMD_BATTERY_RESET

log = logging.getLogger(__name__)
NAMED_FAULTS = ("link_loss", "crash", "gps_loss")
FAULT_KINDS = (*NAMED_FAULTS, "battery:PERCENT")
RESTORE_KINDS = ("link_restore", "gps_restore")  # control interface only
HOME_RADIUS = 5.0  # m (horizontal) from home within which a landed vehicle gets its swap


@dataclass(frozen=True)
class Fault:
    kind: str  # link_loss | crash | gps_loss | battery | link_restore | gps_restore
    percent: float | None = None  # battery: the charge left (0..100)

    def __str__(self) -> str:
        return f"battery:{self.percent:g}" if self.kind == "battery" else self.kind


def parse_kind(text: str, restore: bool = False) -> Fault:
    """'link_loss' | 'crash' | 'gps_loss' | 'battery:PERCENT' (+ the restores if `restore`)."""
    t = str(text).strip()
    name, sep, arg = t.partition(":")
    if name == "battery" and sep:
        try:
            pct = float(arg)
        except ValueError:
            pct = math.nan
        if not 0.0 <= pct <= 100.0:
            raise ValueError(f"battery fault needs a PERCENT in 0..100, got {arg!r}")
        return Fault("battery", pct)
    kinds = FAULT_KINDS + (RESTORE_KINDS if restore else ())
    if sep or (name not in NAMED_FAULTS and not (restore and name in RESTORE_KINDS)):
        raise ValueError(f"fault kind must be one of {', '.join(kinds)}; got {t!r}")
    return Fault(name)


def parse_fault(text: str) -> tuple[int, Fault, float]:
    """`--fault SYS:KIND@T` -> (system id, fault, T sim seconds after first arming)."""
    head, at_sep, at = text.rpartition("@")
    sys_s, sep, kind = head.partition(":")
    if not at_sep or not sep:
        raise ValueError(f"--fault must be SYS:KIND@SECONDS, got {text!r}")
    try:
        sysid, t = int(sys_s), float(at)
    except ValueError:
        raise ValueError(f"--fault must be SYS:KIND@SECONDS with numbers, got {text!r}") from None
    if not 1 <= sysid <= 254 or not 0.0 <= t < math.inf:
        raise ValueError(f"--fault needs SYS in 1..254 and SECONDS >= 0, got {text!r}")
    try:
        fault = parse_kind(kind)
    except ValueError as e:
        raise ValueError(f"--fault {text!r}: {e}") from None
    return sysid, fault, t


class VehicleOps:
    """Swaps and faults of vehicle `i` of `fleet`, whose MAVLink side is `link`."""

    def __init__(self, link, fleet, i: int, swap_after: float | None = None, faults=()) -> None:
        self.link, self.ap, self.fleet, self.i = link, link.ap, fleet, i
        self.swap_after = swap_after
        self.pending: list[tuple[float, Fault]] = sorted(faults, key=lambda af: af[0])
        self.applied: list[tuple[float, Fault]] = []  # (sim t, fault)
        self.first_armed: float | None = None
        self.swaps = 0
        self._flown = False  # airborne since the last swap
        self._down_since: float | None = None  # disarmed at home since (sim s)
        self._fresh = False
        link.cmds.handlers[mav.MAV_CMD_BATTERY_RESET] = self._battery_reset

    # ------------------------------------------------------------------ per tick
    def tick(self) -> bool:
        """One guidance tick; True when the battery changed (read a fresh snapshot now)."""
        ap, t = self.ap, self.fleet.t
        if ap.armed:
            if self.first_armed is None:
                self.first_armed = t
            self._flown = self._flown or ap.airborne
            self._down_since = None
        while self.pending and self.first_armed is not None:
            if t < self.first_armed + self.pending[0][0]:
                break
            self.inject(self.pending.pop(0)[1])
        if self.swap_after is not None and self._flown and not ap.armed and not ap.crashed:
            if self._down_since is None:
                if ap.on_ground and self.home_distance() <= HOME_RADIUS:
                    self._down_since = t
            elif t - self._down_since >= self.swap_after:
                self.swap(1.0, "Battery swapped")
        fresh, self._fresh = self._fresh, False
        return fresh

    def idle(self) -> bool:
        """Nothing to time on this vehicle now: disarmed, no swap countdown (not flown since
        the last swap), no fault waiting for its time, no fresh battery to read."""
        return (
            not self.ap.armed
            and not self._fresh
            and (self.swap_after is None or not self._flown)
            and not (self.pending and self.first_armed is not None)
        )

    def home_distance(self) -> float:
        p, h = self.ap.pos, self.ap.home
        return math.hypot(p[0] - h[0], p[1] - h[1])

    # ------------------------------------------------------------------ actions
    def swap(self, remaining: float, why: str) -> None:
        """A pack charged to `remaining` (0..1) replaces the one in the vehicle."""
        self.fleet.set_battery(self.i, remaining)
        b = self.fleet.battery(self.i)
        self.link.state = self.link.state._replace(battery=b)
        self.ap.battery_swapped(b)
        self.ap.text(mav.MAV_SEVERITY_INFO, f"{why}: {remaining * 100:.0f}%")
        self.swaps += 1
        self._flown, self._down_since, self._fresh = False, None, True

    def inject(self, fault: Fault) -> None:
        """Apply `fault` now."""
        ap, kind = self.ap, fault.kind
        log.info("vehicle %d: fault %s at sim t=%.1f s", self.link.sysid, fault, self.fleet.t)
        self.link.parked = False  # its next guidance tick sees the fault
        self.applied.append((self.fleet.t, fault))
        if kind == "link_loss":
            self.link.silent = True
        elif kind == "link_restore":
            self.link.silent = False
        elif kind == "crash":
            ap.cut_motors("crash", crash=True)
        elif kind == "gps_loss":
            ap.lose_gps()
        elif kind == "gps_restore":
            ap.restore_gps()
        elif kind == "battery":
            self.fleet.set_battery(self.i, fault.percent / 100.0)
            self._fresh = True
        else:  # pragma: no cover - parse_kind lets no other kind through
            raise ValueError(kind)

    def _battery_reset(self, c):
        """MAV_CMD_BATTERY_RESET: param1 battery mask, param2 percentage (0..100)."""
        ap = self.ap
        mask = int(c.p1) if math.isfinite(c.p1) else 0
        if not mask & 1:
            ap.text(mav.MAV_SEVERITY_WARNING, "Battery reset: no battery 1 in the mask")
            return mav.MAV_RESULT_FAILED, []
        if ap.armed:
            ap.text(mav.MAV_SEVERITY_WARNING, "Battery reset: disarm first")
            return mav.MAV_RESULT_DENIED, []
        pct = min(max(c.p2, 0.0), 100.0) if math.isfinite(c.p2) else 100.0
        self.swap(pct / 100.0, "Battery reset")
        return mav.MAV_RESULT_ACCEPTED, []

    # ------------------------------------------------------------------ reads
    def snapshot(self) -> dict:
        """The vehicle's state for the control interface (JSON-ready; SI units, sim seconds)."""
        ap, f, i, link = self.ap, self.fleet, self.i, self.link
        b = f.battery(i)
        x, y, z = f.position(i)
        lat, lon, alt = link.frame.to_global(x, y, z)
        v = f.velocity(i)
        run = ap.run
        return {
            "sysid": link.sysid,
            "t": round(f.t, 3),
            "armed": ap.armed,
            "mode": ap.mode_name,
            "on_ground": f.on_ground(i),
            "position": {
                "lat": round(lat, 8),
                "lon": round(lon, 8),
                "alt_amsl": round(alt, 2),
                "alt_rel": round(z - ap.home[2], 2),
                "enu": [round(x, 2), round(y, 2), round(z, 2)],
            },
            "home_distance_m": round(self.home_distance(), 2),
            "speed_m_s": round(math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2), 2),
            "battery": {
                "remaining_pct": round(b.remaining * 100.0, 2),
                "estimate_pct": round(ap.batt_frac * 100.0, 2),
                "voltage": round(b.voltage, 3),
                "consumed_mah": round(b.consumed_mah, 1),
                "capacity_mah": f.battery_capacity(i),
            },
            "crashed": ap.crashed,
            "motors_stopped": ap.motors_cut,
            "gps_lost": ap.gps_lost_at is not None,
            "link_lost": link.silent,
            "failsafes": sorted(ap.failsafes),
            "mission": {"current": run.current, "total": run.total(), "state": run.state},
            "first_armed_t": self.first_armed,
            "swaps": self.swaps,
            "faults": [{"kind": str(fl), "t": round(t, 3)} for t, fl in self.applied],
            "pending_faults": [{"kind": str(fl), "after_armed_s": at} for at, fl in self.pending],
        }
