"""asyncio byte transports behind the link URLs. A transport moves raw bytes only; MAVLink
framing, routing and heartbeats live in :mod:`gcs.comms.link`.

Every transport calls ``on_data(data, peer)`` from the event loop. ``peer`` identifies where
the bytes came from (a UDP address, a TCP connection, or ``None`` for point-to-point links) so
that the link can answer a vehicle where it was heard; ``send(data, peer=None)`` sends to that
peer, or to every known peer when ``peer`` is None.
"""

from __future__ import annotations

import asyncio
import errno
import os
import socket
from collections.abc import Callable
from typing import Any

from gcs.comms.urls import LinkURL
from gcs.errors import LinkError

OnData = Callable[[bytes, Any], None]


class Transport:
    """Base: subclasses fill ``_peers`` and implement ``_send_to``."""

    def __init__(self, url: LinkURL, on_data: OnData):
        self.url = url
        self.on_data = on_data
        self._peers: dict[Any, None] = {}  # insertion-ordered set
        self.closed = False
        self.local_address: tuple[str, int] | None = None

    @property
    def peers(self) -> list[Any]:
        return list(self._peers)

    def add_peer(self, peer: Any) -> None:
        """The link heard a valid frame from ``peer``: broadcasts reach it from now on (only
        transports that learn peers from traffic, i.e. ``udpin``, keep a list)."""

    def forget_peer(self, peer: Any) -> None:
        """The link forgot ``peer`` (idle, or evicted by the cap): no more broadcasts to it."""

    def send(self, data: bytes, peer: Any = None) -> None:
        if self.closed:
            return
        if peer is not None:
            self._send_to(data, peer)
            return
        for target in list(self._peers):
            self._send_to(data, target)

    def _send_to(self, data: bytes, peer: Any) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    async def close(self) -> None:
        self.closed = True


DRAIN = 64  # datagrams read in one receive callback at most (the rest: next loop iteration)


class _Datagram(asyncio.DatagramProtocol):
    """With ``sock`` (udpin), the datagrams waiting are read in one callback, up to DRAIN:
    asyncio reads one per loop iteration, and an iteration of a busy service (HTTP calls,
    WebSocket pushes, store writes) takes long enough that 50 vehicles' datagrams queued
    in the socket, overflowed it and lost every vehicle's heartbeats for 5 s at once
    (bench_soak: link_lost x 50 during the first burst of uploads). The bound keeps a flood
    from holding the loop (64 datagrams: a few ms)."""

    def __init__(self, owner: UdpTransport, sock: socket.socket | None = None):
        self.owner, self.sock = owner, sock

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.owner._received(data, addr)
        for _ in range(DRAIN) if self.sock is not None else ():
            try:
                data, addr = self.sock.recvfrom(65536)
            except OSError:  # nothing more waiting (EAGAIN), or an ICMP error
                return
            self.owner._received(data, addr)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable while nobody listens yet: not fatal, vehicles come and go.
        pass


class UdpTransport(Transport):
    """``udpin`` listens and learns peers from what it receives; ``udpout`` sends to one
    fixed address (and learns nothing else)."""

    def __init__(self, url: LinkURL, on_data: OnData):
        super().__init__(url, on_data)
        self._sock: asyncio.DatagramTransport | None = None
        self._connected = url.kind == "udpout"

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            if self.url.kind == "udpin":
                sock = await _bound_udp(loop, self.url.host or "0.0.0.0", self.url.port)
                self._sock, _ = await loop.create_datagram_endpoint(
                    lambda: _Datagram(self, sock), sock=sock
                )
            else:
                self._sock, _ = await loop.create_datagram_endpoint(
                    lambda: _Datagram(self), remote_addr=(self.url.host, self.url.port)
                )
                self._peers[(self.url.host, self.url.port)] = None
        except OSError as exc:
            raise _os_error(self.url, exc) from exc
        self.local_address = self._sock.get_extra_info("sockname")[:2]

    def _received(self, data: bytes, addr: Any) -> None:
        self.on_data(data, addr)

    def add_peer(self, peer: Any) -> None:
        if self.url.kind == "udpin" and peer not in self._peers:
            self._peers[peer] = None

    def forget_peer(self, peer: Any) -> None:
        if self.url.kind == "udpin":
            self._peers.pop(peer, None)

    def _send_to(self, data: bytes, peer: Any) -> None:
        if self._connected:
            self._sock.sendto(data)  # type: ignore[union-attr]
        else:
            self._sock.sendto(data, peer)  # type: ignore[union-attr]

    async def close(self) -> None:
        await super().close()
        if self._sock is not None:
            self._sock.close()


class _Stream(asyncio.Protocol):
    def __init__(self, owner: TcpTransport):
        self.owner = owner
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport: Any) -> None:
        self.transport = transport
        self.owner._peers[transport] = None

    def data_received(self, data: bytes) -> None:
        self.owner.on_data(data, self.transport)

    def connection_lost(self, exc: Exception | None) -> None:
        self.owner._peers.pop(self.transport, None)


class TcpTransport(Transport):
    """``tcp`` connects to one server; ``tcpin`` accepts any number of clients."""

    def __init__(self, url: LinkURL, on_data: OnData):
        super().__init__(url, on_data)
        self._server: asyncio.Server | None = None

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            if self.url.kind == "tcpin":
                self._server = await loop.create_server(
                    lambda: _Stream(self), self.url.host or "0.0.0.0", self.url.port
                )
                self.local_address = self._server.sockets[0].getsockname()[:2]
            else:
                transport, _ = await loop.create_connection(
                    lambda: _Stream(self), self.url.host, self.url.port
                )
                self.local_address = transport.get_extra_info("sockname")[:2]
        except OSError as exc:
            raise _os_error(self.url, exc) from exc

    def _send_to(self, data: bytes, peer: Any) -> None:
        if not peer.is_closing():
            peer.write(data)

    async def close(self) -> None:
        await super().close()
        for peer in list(self._peers):
            peer.close()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()


class SerialTransport(Transport):
    """A serial port read with the loop's reader callback (no thread); needs pyserial."""

    def __init__(self, url: LinkURL, on_data: OnData):
        super().__init__(url, on_data)
        self._port: Any = None

    async def open(self) -> None:
        try:
            import serial  # type: ignore[import-untyped]
        except ImportError as exc:
            raise LinkError(
                f"{self.url}: serial links need pyserial, which is not installed "
                "(pip install pyserial)"
            ) from exc
        try:
            self._port = serial.Serial(self.url.device, self.url.baud, timeout=0, write_timeout=0)
        except (OSError, serial.SerialException) as exc:
            raise LinkError(
                f"{self.url}: cannot open serial device {self.url.device}: {exc}"
            ) from exc
        self._peers[None] = None
        asyncio.get_running_loop().add_reader(self._port.fileno(), self._readable)

    def _readable(self) -> None:
        data = self._port.read(self._port.in_waiting or 1)
        if data:
            self.on_data(bytes(data), None)

    def send(self, data: bytes, peer: Any = None) -> None:
        if not self.closed:
            self._port.write(data)

    async def close(self) -> None:
        await super().close()
        if self._port is not None:
            asyncio.get_running_loop().remove_reader(self._port.fileno())
            self._port.close()


async def _bound_udp(loop: asyncio.AbstractEventLoop, host: str, port: int) -> socket.socket:
    """A non-blocking UDP socket bound to ``host``:``port`` (our own: _Datagram drains it)."""
    infos = await loop.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setblocking(False)
        sock.bind(address)
    except OSError:
        sock.close()
        raise
    return sock


def _os_error(url: LinkURL, exc: OSError) -> LinkError:
    if exc.errno == errno.EADDRINUSE:
        return LinkError(f"{url}: port {url.port} is already in use (another GCS or proxy?)")
    if exc.errno == errno.ECONNREFUSED:
        return LinkError(f"{url}: connection refused, nothing listens on {url.host}:{url.port}")
    return LinkError(f"{url}: {os.strerror(exc.errno) if exc.errno else exc}")


async def open_transport(url: LinkURL, on_data: OnData) -> Transport:
    """Open the transport for ``url``; failures raise :class:`LinkError` with the reason."""
    cls = {
        "udpin": UdpTransport,
        "udpout": UdpTransport,
        "tcp": TcpTransport,
        "tcpin": TcpTransport,
        "serial": SerialTransport,
    }[url.kind]
    transport = cls(url, on_data)
    await transport.open()
    return transport
