"""Failsafes of the autopilot (GCS heartbeat loss, battery), auto-disarm, camera distance.

A mixin of `sim_vehicle.autopilot.Autopilot` (kept apart for size). ArduPilot and PX4 differ in
parameter names and actions; both are read through the parameter table's internal settings.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from sim_vehicle import geofence

VOLT_LOW_TIMER = 10.0  # s a low voltage must last before the failsafe (ArduPilot's BATT_LOW_TIMER)
PX4_EMERGENCY_FRAC = 0.05


class Failsafes:
    def _battery(self, b) -> None:
        cap = self.setting("batt_capacity", 0.0)
        if cap > 0:
            self.batt_mah_left = cap - b.consumed_mah
            self.batt_frac = min(max(self.batt_mah_left / cap, 0.0), 1.0)
        else:
            self.batt_frac, self.batt_mah_left = b.remaining, math.inf
        low, crit, emergency = self.battery_levels(b.voltage)
        if not self.airborne:
            return
        if self.persona.name == "px4":
            act = int(self.setting("batt_px4_act", 0.0))
            if emergency and act == 3:
                self._failsafe("batt_emergency", "land", "Battery emergency")
            elif crit and act in (2, 3):
                self._failsafe("batt_crit", "land" if act == 2 else "rtl", "Battery critical")
            elif low:
                self._failsafe("batt_low", "none", "Battery low")
            return
        if crit:
            self._failsafe(
                "batt_crit", _ap_batt_action(self.setting("batt_fs_crt_act")), "Battery critical"
            )
        elif low:
            self._failsafe(
                "batt_low", _ap_batt_action(self.setting("batt_fs_low_act")), "Battery low"
            )

    def battery_levels(self, voltage: float) -> tuple[bool, bool, bool]:
        """(low, critical, emergency) from the configured thresholds."""
        if self.persona.name == "px4":
            f = self.batt_frac
            return (
                f < self.setting("batt_low_frac", 0.15),
                f < self.setting("batt_crit_frac", 0.07),
                f < PX4_EMERGENCY_FRAC,
            )
        lv, cv = self.setting("batt_low_volt"), self.setting("batt_crt_volt")
        if lv > 0 and voltage < lv:
            self._volt_low_since = self.t if self._volt_low_since is None else self._volt_low_since
        else:
            self._volt_low_since = None
        volt_timed = (
            self._volt_low_since is not None and self.t - self._volt_low_since >= VOLT_LOW_TIMER
        )
        lm, cm = self.setting("batt_low_mah"), self.setting("batt_crt_mah")
        low = volt_timed or (lm > 0 and self.batt_mah_left < lm)
        crit = (volt_timed and cv > 0 and voltage < cv) or (cm > 0 and self.batt_mah_left < cm)
        return low or crit, crit, False

    def _gcs_failsafe(self, wall: float) -> None:
        enable = int(self.setting("fs_gcs_enable", 0.0))
        if self.last_gcs_heartbeat is None or enable == 0:
            return
        lost = wall - self.last_gcs_heartbeat > self.setting("fs_gcs_timeout", 5.0)
        if not lost:
            if "gcs" in self.failsafes:
                self.failsafes.discard("gcs")
                self.text(6, "GCS Failsafe Cleared")
            return
        if not self.armed or "gcs" in self.failsafes:
            return
        if self.persona.name == "px4":
            action = {1: "hold", 2: "rtl", 3: "land", 5: "land", 6: "land"}.get(enable, "none")
        else:
            action = "land" if enable in (4, 5, 7) else "rtl"
            if enable == 2 and self.internal_mode == "auto":
                action = "none"
        self._failsafe("gcs", action, "GCS Failsafe")

    def _fence_check(self) -> None:
        """Fence failsafe: ArduPilot FENCE_ENABLE + FENCE_ACTION (0 report, 1/3 RTL, 2/4/5
        land), PX4 GF_ACTION (1 warning, 2 hold, 3 RTL, 5 land); checked while airborne."""
        if self.persona.name == "px4":
            code = int(self.setting("fence_px4_act", 0.0))
            action = {1: "none", 2: "hold", 3: "rtl", 4: "land", 5: "land"}.get(code)
        else:
            code = int(self.setting("fence_action", 1.0))
            on = int(self.setting("fence_enable", 0.0))
            action = ({0: "none", 1: "rtl", 3: "rtl"}.get(code, "land")) if on else None
        fence = self.store.items(mav.MAV_MISSION_TYPE_FENCE)
        if action is None or not fence or not self.airborne:
            return
        key = self.store.ids.get(mav.MAV_MISSION_TYPE_FENCE)
        if getattr(self, "_fence_key", None) != key:  # the list changed: parse it again
            self._fence_key, self._fence_polys = key, geofence.polygons(fence, self.frame)
        what = geofence.breach(*self._fence_polys, self.pos[0], self.pos[1])
        if what is None:
            if "fence" in self.failsafes:
                self.failsafes.discard("fence")
                self.text(6, "Fence breach cleared")
            return
        self._failsafe("fence", action, f"Fence breached ({what})")

    def _failsafe(self, name: str, action: str, text: str) -> None:
        if name in self.failsafes:
            return
        self.failsafes.add(name)
        self.text(
            mav.MAV_SEVERITY_CRITICAL,
            f"{text}: {action.upper() if action != 'none' else 'warning'}",
        )
        if action == "none":
            return
        if self.on_ground and self.armed and not self.queue:
            self.disarm(force=True, reason="failsafe on the ground")
            return
        current = self.internal_mode
        if action == "rtl" and current not in ("rtl", "land"):
            self._switch("rtl")
        elif action == "land" and current != "land":
            self._switch("land")
        elif action == "hold":
            self._switch("hold")

    def _switch(self, internal: str) -> None:
        prefer = {
            "rtl": None,
            "land": None,
            "hold": "AUTO.LOITER" if self.persona.name == "px4" else "LOITER",
        }
        self.set_mode(self.persona.custom_mode(internal, prefer=prefer.get(internal)), checks=False)

    def _idle_disarm(self, wall: float) -> None:
        """Auto-disarm after DISARM_DELAY (COM_DISARM_PRFLT) s armed on the ground without
        taking off. Wall seconds, as the other timers that wait on an operator or a ground
        station (FS_GCS_TIMEOUT): at --speedup 60 a sim-time delay of 10 s left a GCS 0.17 s
        between arming and switching to AUTO; on a loaded machine it missed it, the vehicle
        disarmed and the sortie never started. At 1x nothing changes."""
        if not self.armed or not self.on_ground:
            self._idle_since = None
            return
        if self._idle_since is None:
            self._idle_since = wall
        delay = self.setting("disarm_delay", 10.0)
        if delay > 0 and wall - self._idle_since >= delay:
            self.disarm(force=True, reason="auto disarm on the ground")

    def _camera(self, dt: float) -> None:
        dist = self.run.cam_trigger_dist
        if dist <= 0 or self.internal_mode != "auto":
            return
        self._cam_travel += math.hypot(self.vel[0], self.vel[1]) * dt
        if self._cam_travel >= dist:
            self._cam_travel -= dist
            self.cam_count += 1
            self.events.append(("camera", self.cam_count))


def _ap_batt_action(code: float | None) -> str:
    """ArduPilot BATT_FS_*_ACT: 0 none, 1 land, 2 RTL, 3 SmartRTL->RTL, 4 SmartRTL->land, 5 off."""
    return {1: "land", 2: "rtl", 3: "rtl", 4: "land", 5: "land"}.get(int(code or 0), "none")
