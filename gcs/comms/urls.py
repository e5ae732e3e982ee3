"""Link URLs: ``udpin:HOST:PORT`` (listen, many vehicles on one port), ``udpout:HOST:PORT``,
``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen), ``serial:DEVICE:BAUD``."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.errors import LinkError

KINDS = ("udpin", "udpout", "tcp", "tcpin", "serial")


@dataclass(frozen=True)
class LinkURL:
    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def parse_link_url(url: str) -> LinkURL:
    """Parse a link URL; a malformed one raises :class:`LinkError` naming the accepted forms."""
    kind, sep, rest = url.partition(":")
    if not sep or kind not in KINDS:
        raise LinkError(
            f"bad link URL {url!r}: use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
            "tcpin:HOST:PORT or serial:DEVICE:BAUD"
        )
    where, sep, number = rest.rpartition(":")
    if not sep or not where or not number.isdigit():
        form = "serial:DEVICE:BAUD" if kind == "serial" else f"{kind}:HOST:PORT"
        raise LinkError(f"bad link URL {url!r}: expected {form}")
    value = int(number)
    if kind == "serial":
        if value <= 0:
            raise LinkError(f"bad link URL {url!r}: baud rate must be positive")
        return LinkURL(kind, device=where, baud=value)
    if not 0 <= value <= 65535:
        raise LinkError(f"bad link URL {url!r}: port must be 0..65535")
    return LinkURL(kind, host=where.strip("[]"), port=value)
