"""MISSION microservice, vehicle side, sans-IO: the twin of :mod:`gcs.comms.mission` that an
emulated vehicle (or a test peer) runs. Uploads are atomic: the stored mission changes only
when the last item arrived; a transfer that stalls is abandoned and the old mission kept.

Like PX4, it re-requests a missing item every 0.25 s and abandons the transfer after
``give_up`` seconds (5 s) without receiving anything of it. Knobs for tests: ``legacy`` asks
with the deprecated MISSION_REQUEST, ``reject`` NAKs every upload with that
MAV_MISSION_RESULT, ``capacity`` NAKs larger uploads with NO_SPACE.
"""

from __future__ import annotations

import zlib
from typing import Any

from gcs.comms.dialect import mavlink
from gcs.comms.items import MissionItem
from gcs.comms.mission import ITEM_TIMEOUT_S


def opaque_id_of(items: list[MissionItem]) -> int:
    """A checksum of the stored items, reported as opaque_id (0 means 'none')."""
    if not items:
        return 0
    blob = repr([it.as_dict() for it in items]).encode()
    return zlib.crc32(blob) or 1


class MissionServer:
    """Vehicle-side mission store. Same calling convention as a :class:`Machine` (``handle``,
    ``timeout``, ``deadline``) but it never finishes."""

    def __init__(
        self,
        *,
        legacy: bool = False,
        reject: int | None = None,
        capacity: int | None = None,
        item_timeout: float = ITEM_TIMEOUT_S,
        give_up: float = 5.0,
    ):
        self.legacy = legacy
        self.reject = reject
        self.capacity = capacity
        self.item_timeout = item_timeout
        self.give_up = give_up
        self.missions: dict[int, list[MissionItem]] = {0: [], 1: [], 2: []}
        self.opaque: dict[int, int] = {0: 0, 1: 0, 2: 0}
        self.current = 0
        self.deadline: float | None = None
        self.uploads = 0  # completed uploads, for tests
        self._rx: dict[str, Any] | None = None  # upload in progress
        self._peer = (255, 190)

    def _ack(self, result: int, mission_type: int, opaque_id: int = 0) -> Any:
        return mavlink.MAVLink_mission_ack_message(*self._peer, result, mission_type, opaque_id)

    def _request(self, now: float) -> list[Any]:
        rx = self._rx
        assert rx is not None
        self.deadline = now + self.item_timeout
        cls = (
            mavlink.MAVLink_mission_request_message
            if self.legacy
            else mavlink.MAVLink_mission_request_int_message
        )
        return [cls(*self._peer, len(rx["items"]), rx["type"])]

    def handle(self, msg: Any, now: float) -> list[Any]:
        kind = msg.get_type()
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", 0)
        if kind == "MISSION_COUNT":
            self._peer = peer
            if self.reject is not None:
                return [self._ack(self.reject, mtype)]
            if self.capacity is not None and msg.count > self.capacity:
                return [self._ack(mavlink.MAV_MISSION_NO_SPACE, mtype)]
            if msg.count == 0:
                self._store(mtype, [])
                return [self._ack(mavlink.MAV_MISSION_ACCEPTED, mtype, self.opaque[mtype])]
            self._rx = {"type": mtype, "count": msg.count, "items": [], "heard": now}
            return self._request(now)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            rx = self._rx
            if rx is None or mtype != rx["type"]:
                # a repeat of the last item after we finished: the ack was lost, repeat it
                if self.missions[mtype] and msg.seq == len(self.missions[mtype]) - 1:
                    return [self._ack(mavlink.MAV_MISSION_ACCEPTED, mtype, self.opaque[mtype])]
                return []
            rx["heard"] = now  # the ground station is still there: keep the transfer going
            if msg.seq != len(rx["items"]):
                # A repeat of the previous item means our request was lost: ask again now.
                # Anything else (early, stale) leaves the pending request standing.
                if msg.seq == len(rx["items"]) - 1:
                    return self._request(now)
                return []
            rx["items"].append(MissionItem.from_msg(msg))
            if len(rx["items"]) < rx["count"]:
                return self._request(now)
            self._store(mtype, rx["items"])
            self._rx, self.deadline = None, None
            self.uploads += 1
            return [self._ack(mavlink.MAV_MISSION_ACCEPTED, mtype, self.opaque[mtype])]
        if kind == "MISSION_REQUEST_LIST":
            self._peer = peer
            return [
                mavlink.MAVLink_mission_count_message(
                    *peer, len(self.missions[mtype]), mtype, self.opaque[mtype]
                )
            ]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            items = self.missions[mtype]
            if msg.seq >= len(items):
                return [self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE, mtype)]
            item = items[msg.seq]
            if kind == "MISSION_REQUEST_INT":
                return [item.to_msg(*peer)]
            return [item.to_legacy_msg(*peer)]
        if kind == "MISSION_CLEAR_ALL":
            self._store(mtype, [])
            return [
                mavlink.MAVLink_mission_ack_message(*peer, mavlink.MAV_MISSION_ACCEPTED, mtype, 0)
            ]
        if kind == "MISSION_SET_CURRENT":
            if msg.seq < len(self.missions[0]):
                self.current = msg.seq
            return [self.mission_current()]
        return []

    def mission_current(self) -> Any:
        return mavlink.MAVLink_mission_current_message(
            self.current, len(self.missions[0]), 0, 0, mission_id=self.opaque[0]
        )

    def _store(self, mission_type: int, items: list[MissionItem]) -> None:
        self.missions[mission_type] = list(items)
        self.opaque[mission_type] = opaque_id_of(items)
        if mission_type == 0:
            self.current = 0

    def timeout(self, now: float) -> list[Any]:
        rx = self._rx
        if rx is None:
            self.deadline = None
            return []
        if now - rx["heard"] >= self.give_up:
            self._rx, self.deadline = None, None  # abandoned; the old mission stays
            return [self._ack(mavlink.MAV_MISSION_OPERATION_CANCELLED, rx["type"])]
        return self._request(now)
