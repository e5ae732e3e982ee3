"""A minimal HTTP/1.1 image server on the simulator's asyncio loop (127.0.0.1 only).

    GET /sys{S}/{index:05d}.png   the capture's 16-bit PNG (image/png), 404 if unknown
    GET /truth.geojson            the ground truth (application/geo+json), 404 without a plant

Why asyncio and not `http.server` in a thread: the server shares the simulation's loop and
lifetime (started and closed with it, no second socket thread to stop), and the only slow part,
rendering, runs in the image store's worker thread (`run_in_executor`), so neither the sim
loop nor other requests wait for a render. GET and HEAD; persistent connections as HTTP/1.1
wants (`Connection: close` honoured); anything else is 400 / 405 with a one-line text body.
"""

from __future__ import annotations

import asyncio
import contextlib
import re

from sim_vehicle.camera.images import ImageStore

MAX_HEAD = 16384  # bytes of request line + headers
IDLE = 30.0  # s a keep-alive connection may stay silent
_IMAGE = re.compile(r"^/sys(\d{1,3})/(\d{5,})\.png$")
REASONS = {200: "OK", 400: "Bad Request", 404: "Not Found", 405: "Method Not Allowed"}


class ImageServer:
    def __init__(self, store: ImageStore, host: str = "127.0.0.1", port: int = 0) -> None:
        self.store, self.host, self.port = store, host, port
        self._server: asyncio.AbstractServer | None = None
        self._conns: set[asyncio.Task] = set()

    async def start(self) -> int:
        """Listen; returns the port (and tells the store, for its file URLs)."""
        self._server = await asyncio.start_server(self._serve, self.host, self.port)
        self.port = self._server.sockets[0].getsockname()[1]
        self.store.port = self.port
        return self.port

    def close(self) -> None:
        if self._server is not None:
            self._server.close()
        for t in list(self._conns):
            t.cancel()
        self.store.close()

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        self._conns.add(task)
        try:
            while True:
                try:
                    head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), IDLE)
                except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, TimeoutError):
                    break
                if len(head) > MAX_HEAD:
                    await self._reply(writer, 400, b"request head too large\n", close=True)
                    break
                keep = await self._request(head, writer)
                if not keep:
                    break
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            self._conns.discard(task)
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()

    async def _request(self, head: bytes, writer: asyncio.StreamWriter) -> bool:
        lines = head.decode("latin-1").split("\r\n")
        parts = lines[0].split(" ")
        if len(parts) != 3 or not parts[2].startswith("HTTP/1."):
            await self._reply(writer, 400, b"bad request line\n", close=True)
            return False
        method, target, version = parts
        headers = {}
        for ln in lines[1:]:
            name, sep, value = ln.partition(":")
            if sep:
                headers[name.strip().lower()] = value.strip().lower()
        conn = headers.get("connection", "")
        keep = conn != "close" if version == "HTTP/1.1" else conn == "keep-alive"
        if headers.get("content-length", "0") != "0" or "transfer-encoding" in headers:
            keep = False  # a body we do not read: answer, then close
        if method not in ("GET", "HEAD"):
            await self._reply(writer, 405, b"only GET and HEAD\n", close=not keep,
                              extra=("Allow: GET, HEAD",))  # fmt: skip
            return keep
        path = target.split("?", 1)[0]
        loop = asyncio.get_running_loop()
        body, ctype = None, "image/png"
        m = _IMAGE.match(path)
        if m:
            body = await loop.run_in_executor(
                self.store.executor, self.store.png, int(m[1]), int(m[2])
            )
        elif path == "/truth.geojson":
            body = await loop.run_in_executor(self.store.executor, self.store.truth_json)
            ctype = "application/geo+json"
        if body is None:
            await self._reply(writer, 404, f"no such file {path}\n".encode(), close=not keep)
        else:
            await self._reply(writer, 200, body, ctype, close=not keep, head=method == "HEAD")
        return keep

    @staticmethod
    async def _reply(
        writer, status: int, body: bytes, ctype: str = "text/plain; charset=utf-8",
        close: bool = False, head: bool = False, extra: tuple[str, ...] = (),
    ) -> None:  # fmt: skip
        lines = [
            f"HTTP/1.1 {status} {REASONS[status]}",
            f"Content-Type: {ctype}",
            f"Content-Length: {len(body)}",
            "Cache-Control: no-store" if status != 200 else "Cache-Control: max-age=3600",
            *extra,
        ]
        if close:
            lines.append("Connection: close")
        writer.write(("\r\n".join(lines) + "\r\n\r\n").encode() + (b"" if head else body))
        await writer.drain()
