"""Sockets for the emulator (asyncio): udpout, udpin and tcpin endpoints carrying many vehicles.

An `Endpoint` is one socket serving one or more `VehicleLink`s: incoming bytes are decoded per
peer and offered to every link (each keeps what is addressed to it); outgoing frames go to every
known peer. `udpout:HOST:PORT` sends to a ground station listening there and also answers any
address that talks back; `udpin:HOST:PORT` listens and answers whoever sent to it; `tcpin:` is
a listening TCP server. Errors opening a socket raise `TransportError` with a one-line reason.

A UDP address becomes a peer (is sent telemetry) only once a datagram from it decoded into a
MAVLink message: garbage from many ports is not answered. Learned peers are forgotten after
PEER_TIMEOUT s of silence and at most MAX_PEERS are kept, least recently heard first (the
udpout destination is never dropped).
"""

from __future__ import annotations

import asyncio
import errno
import socket
import time
from dataclasses import dataclass

from sim_vehicle.mavlink.dialect import Decoder

SCHEMES = ("udpout", "udpin", "tcpin")
MAX_DATAGRAM = 1200  # bytes of frames packed into one UDP datagram
PEER_TIMEOUT = 30.0  # s of silence after which a learned UDP peer is forgotten
MAX_PEERS = 64  # learned UDP peers (and their decoders) kept at once
DRAIN = 256  # datagrams read in one receive callback at most (the rest: next iteration)


class TransportError(Exception):
    """A socket could not be opened (bad URL, address in use, ...)."""


@dataclass(frozen=True)
class Url:
    scheme: str
    host: str
    port: int

    def with_port(self, port: int) -> Url:
        return Url(self.scheme, self.host, port)

    def __str__(self) -> str:
        return f"{self.scheme}:{self.host}:{self.port}"


def parse_url(text: str) -> Url:
    """'udpout:HOST:PORT' | 'udpin:HOST:PORT' | 'tcpin:HOST:PORT' (also with '://')."""
    t = text.strip().replace("://", ":")
    parts = t.split(":")
    if len(parts) != 3 or parts[0] not in SCHEMES:
        raise ValueError(
            f"--connect must be udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT, got {text!r}"
        )
    scheme, host, port_s = parts
    host = host or "0.0.0.0"
    try:
        port = int(port_s)
    except ValueError:
        raise ValueError(f"--connect port must be a number, got {port_s!r}") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"--connect port out of range 1..65535: {port}")
    return Url(scheme, host, port)


class Endpoint:
    """One socket and the vehicles behind it."""

    def __init__(self, url: Url, links: list) -> None:
        self.url, self.links = url, links
        self.peers: dict = {}  # UDP address -> Decoder, for addresses that sent MAVLink
        self._unproven: dict = {}  # UDP address -> Decoder, nothing valid from it yet
        self._udp: asyncio.DatagramTransport | None = None
        self._server: asyncio.AbstractServer | None = None
        self._writers: set = set()
        self._heard: dict = {}  # UDP peer -> last time it sent (monotonic s)
        self._fixed = None  # udpout's configured destination
        self.rx_messages = 0
        self._by_sysid: dict | None = None  # system id -> link (built on first use)

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        u = self.url
        try:
            if u.scheme == "udpout":
                addr = (socket.gethostbyname(u.host), u.port)
                self._udp, _ = await self._open_udp(loop, ("0.0.0.0", 0))
                self.peers[addr] = Decoder()
                self._fixed = addr
            elif u.scheme == "udpin":
                self._udp, _ = await self._open_udp(loop, (u.host, u.port))
            else:
                self._server = await asyncio.start_server(
                    self._on_tcp, u.host, u.port, family=socket.AF_INET
                )
        except OSError as e:
            if e.errno == errno.EADDRINUSE:
                raise TransportError(
                    f"cannot open {u}: address already in use (is another simulator running?)"
                ) from None
            raise TransportError(f"cannot open {u}: {e.strerror or e}") from None

    async def _open_udp(self, loop: asyncio.AbstractEventLoop, local: tuple[str, int]):
        # our own socket, so that the protocol can read every datagram waiting (see _Udp)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(local)
            sock.setblocking(False)
        except OSError:
            sock.close()
            raise
        return await loop.create_datagram_endpoint(lambda: _Udp(self, sock), sock=sock)

    def close(self) -> None:
        if self._udp is not None:
            self._udp.close()
        if self._server is not None:
            self._server.close()
        for w in list(self._writers):
            w.close()

    # ------------------------------------------------------------------ receive
    def deliver(self, msgs: list) -> None:
        """Offer each message to its target vehicle (to every vehicle if it targets none), and
        send what they answer at once: a mission transfer is one request and one answer per
        item, and waiting for the runner's next flush (up to a tick, 10 ms or more on a loaded
        machine) made a 700-item upload take 20 s."""
        wall = time.monotonic()
        by_id = self._by_sysid
        if by_id is None:
            ids = [getattr(lk, "sysid", None) for lk in self.links]
            unique = None not in ids and len(set(ids)) == len(ids)
            by_id = self._by_sysid = dict(zip(ids, self.links, strict=True)) if unique else {}
        answered = False
        for m in msgs:
            self.rx_messages += 1
            target = getattr(m, "target_system", 0)
            if target and by_id:
                link = by_id.get(target)
                links = (link,) if link is not None else ()
            else:
                links = self.links
            for link in links:
                try:
                    link.handle(m, wall)
                except Exception:  # one odd message must never stop the simulator
                    continue
                answered = answered or bool(getattr(link, "out", None))
        if answered:
            self.flush()

    def on_datagram(self, data: bytes, addr) -> None:
        now = time.monotonic()
        dec = self.peers.get(addr) or self._unproven.get(addr)
        if dec is None:
            dec = self._unproven[addr] = Decoder()
        self._heard.pop(addr, None)
        self._heard[addr] = now  # insertion order: least recently heard first
        msgs = dec.feed_datagram(data)
        if msgs and addr not in self.peers:
            self.peers[addr] = self._unproven.pop(addr, dec)
        self._prune(now)
        self.deliver(msgs)

    def _prune(self, now: float) -> None:
        """Forget learned UDP peers silent for PEER_TIMEOUT s (a GCS that restarted on a new
        port) and the least recently heard beyond MAX_PEERS; udpout's configured address is
        never dropped."""
        for addr, t in list(self._heard.items()):
            if len(self._heard) <= MAX_PEERS and now - t <= PEER_TIMEOUT:
                break  # the rest were heard more recently
            if addr == self._fixed:
                continue
            self._heard.pop(addr, None)
            self.peers.pop(addr, None)
            self._unproven.pop(addr, None)

    async def _on_tcp(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        dec = Decoder()
        self._writers.add(writer)
        try:
            while True:
                data = await reader.read(4096)
                if not data:
                    break
                self.deliver(dec.feed(data))
        except (ConnectionError, OSError):
            pass
        finally:
            self._writers.discard(writer)
            writer.close()

    # ------------------------------------------------------------------ send
    def flush(self) -> None:
        """Send every link's pending frames to every peer, packed into datagrams."""
        chunks: list[bytes] = []
        for link in self.links:
            if link.out:
                chunks.extend(link.out)
                link.out.clear()
        if not chunks:
            return
        if self._udp is not None:
            packets, cur = [], bytearray()
            for c in chunks:
                if cur and len(cur) + len(c) > MAX_DATAGRAM:
                    packets.append(bytes(cur))
                    cur = bytearray()
                cur += c
            if cur:
                packets.append(bytes(cur))
            for addr in list(self.peers):
                for p in packets:
                    try:
                        self._udp.sendto(p, addr)
                    except OSError:
                        break
        else:
            data = b"".join(chunks)
            for w in list(self._writers):
                if w.transport.get_write_buffer_size() > 1_000_000:
                    continue  # a stalled client must not grow memory without bound
                w.write(data)


class _Udp(asyncio.DatagramProtocol):
    """Every datagram waiting is read at once. asyncio reads one per loop iteration, and an
    iteration of the runner is a slice of physics (3-30 ms, more on a loaded machine): 50
    vehicles read 20-30 of a ground station's datagrams a second, so under 50 uploads at once
    (one datagram per item, and each request the vehicle repeats after 0.25 s answered
    again) its items waited seconds in the socket (bench_soak: uploads of 12 items 20 s)."""

    def __init__(self, ep: Endpoint, sock: socket.socket | None = None) -> None:
        self.ep, self.sock = ep, sock

    def datagram_received(self, data: bytes, addr) -> None:
        self.ep.on_datagram(data, addr)
        for _ in range(DRAIN) if self.sock is not None else ():
            try:
                data, addr = self.sock.recvfrom(65536)
            except OSError:  # nothing more (EAGAIN), or an ICMP error: the loop goes on
                return
            self.ep.on_datagram(data, addr)

    def error_received(self, exc: Exception) -> None:  # e.g. ICMP port unreachable: keep going
        pass
