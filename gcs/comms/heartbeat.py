"""HEARTBEAT microservice, sans-IO: the GCS heartbeat, what a vehicle's heartbeat tells
(flavour, armed, mode), and liveness: a peer is *lost* after 5 s without a heartbeat and
*restored* on the next one."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gcs.comms.dialect import mavlink

LINK_TIMEOUT_S = 5.0

ARDUPILOT, PX4, GENERIC = "ardupilot", "px4", "generic"


def gcs_heartbeat() -> Any:
    """The heartbeat a ground station sends at 1 Hz on every link."""
    return mavlink.MAVLink_heartbeat_message(
        type=mavlink.MAV_TYPE_GCS,
        autopilot=mavlink.MAV_AUTOPILOT_INVALID,
        base_mode=0,
        custom_mode=0,
        system_status=mavlink.MAV_STATE_ACTIVE,
        mavlink_version=3,
    )


def flavour_of(heartbeat: Any) -> str:
    """``ardupilot``, ``px4`` or ``generic`` from HEARTBEAT.autopilot."""
    if heartbeat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ARDUPILOT
    if heartbeat.autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return PX4
    return GENERIC


def is_vehicle_heartbeat(msg: Any) -> bool:
    """A heartbeat that announces a vehicle: component 1 (the autopilot), and not another
    ground station or an 'invalid autopilot' component such as a camera or companion."""
    return (
        msg.get_srcComponent() == mavlink.MAV_COMP_ID_AUTOPILOT1
        and msg.type != mavlink.MAV_TYPE_GCS
        and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
    )


def is_armed(heartbeat: Any) -> bool:
    return bool(heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


@dataclass(frozen=True)
class LivenessEvent:
    kind: str  # "lost" or "restored"
    key: Any  # whatever the caller tracks: a system id, or (link, system id)
    silent_s: float  # seconds since the previous heartbeat


class Liveness:
    """Heartbeat liveness of many peers. ``beat`` on each heartbeat, ``poll`` periodically;
    both return :class:`LivenessEvent` lists. ``deadline`` is when ``poll`` next has news."""

    def __init__(self, timeout: float = LINK_TIMEOUT_S):
        self.timeout = timeout
        self.last: dict[Any, float] = {}
        self.lost: set[Any] = set()

    def beat(self, key: Any, now: float) -> list[LivenessEvent]:
        previous = self.last.get(key)
        self.last[key] = now
        if key in self.lost:
            self.lost.discard(key)
            return [LivenessEvent("restored", key, 0.0 if previous is None else now - previous)]
        return []

    def poll(self, now: float) -> list[LivenessEvent]:
        events = []
        for key, last in self.last.items():
            if key not in self.lost and now - last >= self.timeout:
                self.lost.add(key)
                events.append(LivenessEvent("lost", key, now - last))
        return events

    def alive(self, key: Any) -> bool:
        return key in self.last and key not in self.lost

    def age(self, key: Any, now: float) -> float | None:
        last = self.last.get(key)
        return None if last is None else now - last

    @property
    def deadline(self) -> float | None:
        pending = [t + self.timeout for k, t in self.last.items() if k not in self.lost]
        return min(pending) if pending else None
