"""The emulator's UDP endpoint reads every datagram waiting when its loop comes round, not
one per loop iteration (issue 14's soak: 50 vehicles' runner reads a ground station's
datagrams between slices of physics, and 50 uploads at once waited seconds in the socket).
Real sockets on 127.0.0.1."""

from __future__ import annotations

import asyncio
import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.transport import Endpoint, Url
from tests.sim_vehicle.test_transport_peers import Sink


def test_the_datagrams_waiting_are_all_read_in_one_loop_iteration():
    async def main():
        sink = Sink()
        ep = Endpoint(Url("udpin", "127.0.0.1", 0), [sink])
        await ep.start()
        port = ep._udp.get_extra_info("sockname")[1]
        codec = mav.MAVLink(None, 255, 190)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs:
            gcs.bind(("127.0.0.1", 0))
            for k in range(100):  # 100 items of an upload, one datagram each
                item = mav.MAVLink_mission_request_int_message(1, 1, k, 0)
                gcs.sendto(item.pack(codec), ("127.0.0.1", port))
            time.sleep(0.2)  # a slice of physics: the loop is busy, they wait in the socket
            for _ in range(3):  # the loop comes round (its selector may need a pass or two)
                await asyncio.sleep(0)
            assert len(sink.got) == 100, len(sink.got)  # before: 1 to 3
        ep.close()

    asyncio.run(main())
