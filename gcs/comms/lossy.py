"""Bad links on purpose, seeded and reproducible: for tests and benchmarks.

* :func:`simulate` runs a ground-side machine against a vehicle-side peer over two in-memory
  one-way pipes in *virtual* time (no sleeping), encoding and decoding every packet with the
  real codec so that wire effects (float32, truncated extensions) are part of the test.
* :class:`LossyUdpProxy` is the same damage on real UDP sockets, between a vehicle (which
  sends to the proxy) and a ground station (to which the proxy forwards).
"""

from __future__ import annotations

import asyncio
import heapq
import random
from dataclasses import dataclass
from typing import Any

from gcs.comms.dialect import new_codec


@dataclass(frozen=True)
class Loss:
    """Per-packet damage in one direction. ``delay`` is a (min, max) uniform range in s;
    a reordered packet gets up to ``reorder_s`` extra delay so later ones overtake it."""

    drop: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay: tuple[float, float] = (0.0, 0.0)
    reorder_s: float = 0.05

    def delays(self, rng: random.Random) -> list[float]:
        """Delivery delays for one packet: [] when dropped, two when duplicated."""
        if rng.random() < self.drop:
            return []
        copies = 2 if rng.random() < self.duplicate else 1
        out = []
        for _ in range(copies):
            d = rng.uniform(*self.delay)
            if rng.random() < self.reorder:
                d += rng.uniform(0.0, self.reorder_s)
            out.append(d)
        return out


class Pipe:
    """One direction of an in-memory lossy link, in virtual time."""

    def __init__(self, loss: Loss, rng: random.Random):
        self.loss, self.rng = loss, rng
        self._heap: list[tuple[float, int, bytes]] = []
        self._n = 0
        self.sent = self.delivered = 0

    def push(self, data: bytes, now: float) -> None:
        self.sent += 1
        for d in self.loss.delays(self.rng):
            self._n += 1
            heapq.heappush(self._heap, (now + d, self._n, data))

    @property
    def next_time(self) -> float | None:
        return self._heap[0][0] if self._heap else None

    def pop_due(self, now: float) -> list[bytes]:
        out = []
        while self._heap and self._heap[0][0] <= now:
            out.append(heapq.heappop(self._heap)[2])
        self.delivered += len(out)
        return out


def simulate(
    machine: Any,
    vehicle: Any,
    up: Loss = Loss(),
    down: Loss = Loss(),
    seed: int = 0,
    vehicle_system: int = 1,
    max_time: float = 600.0,
) -> Any:
    """Run ``machine`` (ground side) against ``vehicle`` (vehicle side; ``handle``/``timeout``/
    ``deadline``) until the machine is done. Returns its result or raises its error. Virtual
    time ends at ``max_time`` with RuntimeError, which a correct machine never reaches."""
    rng = random.Random(seed)
    pipes = {"up": Pipe(up, rng), "down": Pipe(down, rng)}
    enc = {"up": new_codec(255, 190), "down": new_codec(vehicle_system, 1)}
    dec = {"up": new_codec(vehicle_system, 1), "down": new_codec(255, 190)}

    def send(direction: str, msgs: list[Any], now: float) -> None:
        for msg in msgs:
            codec = enc[direction]
            data = msg.pack(codec)
            codec.seq = (codec.seq + 1) % 256
            pipes[direction].push(data, now)

    now = 0.0
    send("up", machine.start(now), now)
    while not machine.done:
        times = [pipes["up"].next_time, pipes["down"].next_time, machine.deadline, vehicle.deadline]
        pending = [t for t in times if t is not None]
        if not pending:
            raise RuntimeError("deadlock: nothing in flight and no timer armed")
        now = max(now, min(pending))
        if now > max_time:
            raise RuntimeError(f"no end after {max_time} s of virtual time")
        for data in pipes["up"].pop_due(now):
            for msg in dec["up"].parse_buffer(data) or []:
                send("down", vehicle.handle(msg, now), now)
        for data in pipes["down"].pop_due(now):
            for msg in dec["down"].parse_buffer(data) or []:
                send("up", machine.handle(msg, now), now)
                if machine.done:
                    break
        if machine.done:
            break
        if vehicle.deadline is not None and vehicle.deadline <= now:
            send("down", vehicle.timeout(now), now)
        if machine.deadline is not None and machine.deadline <= now:
            send("up", machine.timeout(now), now)
    if machine.error is not None:
        raise machine.error
    return machine.result


class _Side(asyncio.DatagramProtocol):
    def __init__(self, proxy: LossyUdpProxy, side: str):
        self.proxy, self.side = proxy, side

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.proxy._received(self.side, data, addr)

    def error_received(self, exc: Exception) -> None:
        pass


class LossyUdpProxy:
    """UDP relay with seeded damage. Vehicles send to ``port`` (``await start()`` returns it);
    packets go on to ``target`` (the GCS's ``udpin`` address) with ``up`` damage, and the
    GCS's answers come back to the last vehicle address with ``down`` damage."""

    def __init__(self, target: tuple[str, int], up: Loss, down: Loss, seed: int = 0):
        self.target, self.up, self.down = target, up, down
        self.rng = random.Random(seed)
        self._front: Any = None
        self._back: Any = None
        self._vehicle_addr: Any = None
        self.port = 0
        self.counts = {"up": 0, "down": 0, "up_dropped": 0, "down_dropped": 0}

    async def start(self, host: str = "127.0.0.1", port: int = 0) -> int:
        loop = asyncio.get_running_loop()
        self._front, _ = await loop.create_datagram_endpoint(
            lambda: _Side(self, "front"), local_addr=(host, port)
        )
        self._back, _ = await loop.create_datagram_endpoint(
            lambda: _Side(self, "back"), remote_addr=self.target
        )
        self.port = self._front.get_extra_info("sockname")[1]
        return self.port

    def _received(self, side: str, data: bytes, addr: Any) -> None:
        loop = asyncio.get_running_loop()
        if side == "front":
            self._vehicle_addr = addr
            direction, loss = "up", self.up
        else:
            if self._vehicle_addr is None:
                return
            direction, loss = "down", self.down
        self.counts[direction] += 1
        delays = loss.delays(self.rng)
        if not delays:
            self.counts[direction + "_dropped"] += 1
        for d in delays:
            if d <= 0:
                self._forward(direction, data)
            else:
                loop.call_later(d, self._forward, direction, data)

    def _forward(self, direction: str, data: bytes) -> None:
        if self._front is None or self._back is None:
            return
        if direction == "up":
            self._back.sendto(data)
        else:
            self._front.sendto(data, self._vehicle_addr)

    def close(self) -> None:
        for t in (self._front, self._back):
            if t is not None:
                t.close()
        self._front = self._back = None
