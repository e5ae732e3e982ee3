"""The GCS's udpin link reads every datagram waiting when its loop comes round (up to DRAIN),
not one per loop iteration (issue 14's soak: a busy service left 50 vehicles' datagrams in
the socket until it overflowed, and every vehicle's heartbeats were lost for 5 s at once).
Real sockets on 127.0.0.1."""

from __future__ import annotations

import asyncio
import socket
import time

from gcs.comms.transport import DRAIN, open_transport
from gcs.comms.urls import parse_link_url


def test_the_datagrams_waiting_are_read_in_one_loop_iteration(run):
    async def main():
        got: list[bytes] = []
        t = await open_transport(parse_link_url("udpin:127.0.0.1:0"), lambda d, a: got.append(d))
        port = t.local_address[1]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicles:
            for k in range(DRAIN + 20):
                vehicles.sendto(bytes([k % 256]) * 40, ("127.0.0.1", port))
            time.sleep(0.2)  # the loop busy elsewhere: they wait in the socket
            for _ in range(3):  # the loop comes round (its selector may need a pass or two)
                await asyncio.sleep(0)
            assert DRAIN <= len(got) <= DRAIN + 20 and len(got) > 3, len(got)  # before: 1-3
            await asyncio.sleep(0.05)
            assert len(got) == DRAIN + 20  # the rest at the next iterations, in order
            assert [d[0] for d in got] == [k % 256 for k in range(DRAIN + 20)]
        await t.close()

    run(main())
