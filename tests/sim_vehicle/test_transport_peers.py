"""The emulator's UDP endpoint learns only addresses that sent MAVLink, within a cap: garbage
from many ports gets no telemetry and does not grow its tables (real sockets on 127.0.0.1)."""

from __future__ import annotations

import asyncio
import socket

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.transport import MAX_PEERS, Endpoint, Url


class Sink:
    """Stands for a VehicleLink: collects what is delivered, has frames to send."""

    def __init__(self) -> None:
        self.out: list[bytes] = []
        self.got: list = []

    def handle(self, msg, wall: float) -> None:
        self.got.append(msg.get_type())


def test_garbage_senders_are_not_learned_and_the_table_is_capped():
    async def main():
        sink = Sink()
        ep = Endpoint(Url("udpin", "127.0.0.1", 0), [sink])
        # port 0: let the OS choose, then read it back
        await ep.start()
        port = ep._udp.get_extra_info("sockname")[1]
        socks = []
        try:
            for i in range(MAX_PEERS + 40):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.bind(("127.0.0.1", 0))
                s.setblocking(False)
                s.sendto(b"\xfd\x05junk" + bytes([i]), ("127.0.0.1", port))
                socks.append(s)
                await asyncio.sleep(0.001)
            gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            gcs.bind(("127.0.0.1", 0))
            gcs.setblocking(False)
            socks.append(gcs)
            hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav.MAVLink(None, 255, 190))
            gcs.sendto(hb, ("127.0.0.1", port))
            await asyncio.sleep(0.2)
            assert sink.got == ["HEARTBEAT"]
            assert list(ep.peers) == [gcs.getsockname()]
            assert len(ep._unproven) + len(ep.peers) <= MAX_PEERS and len(ep._heard) <= MAX_PEERS
            sink.out.append(hb)
            ep.flush()
            await asyncio.sleep(0.2)
            answered = []
            for s in socks:
                try:
                    s.recv(2048)
                    answered.append(s)
                except BlockingIOError:
                    pass
            assert answered == [gcs]  # telemetry only to the address that spoke MAVLink
        finally:
            for s in socks:
                s.close()
            ep.close()

    asyncio.run(asyncio.wait_for(main(), 30))


def test_targeted_messages_reach_their_vehicle_and_answers_leave_at_once():
    """A MISSION_COUNT for vehicle 2 reaches only vehicle 2's link, and its MISSION_REQUEST
    goes out from the receive callback itself, without waiting for the runner's flush (the
    round trip per item of a mission upload)."""
    from sim_vehicle.geo import LocalFrame
    from sim_vehicle.mavlink.link import VehicleLink
    from sim_vehicle.personas import PERSONAS

    async def main():
        frame = LocalFrame(40.0, -3.0, 600.0)
        links = [VehicleLink(k, PERSONAS["ardupilot"], frame, (0.0, 0.0, 0.0)) for k in (1, 2)]
        ep = Endpoint(Url("udpin", "127.0.0.1", 0), links)
        await ep.start()
        port = ep._udp.get_extra_info("sockname")[1]
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(2.0)
        try:
            m = mav.MAVLink(None, 255, 190)
            count = mav.MAVLink_mission_count_message(2, 1, 3, 0)
            gcs.sendto(count.pack(m), ("127.0.0.1", port))
            loop = asyncio.get_running_loop()
            data = await loop.run_in_executor(None, gcs.recv, 2048)  # no ep.flush() here
            got = mav.MAVLink(None).parse_buffer(data)
            assert [(g.get_type(), g.get_srcSystem(), g.seq) for g in got] == [
                ("MISSION_REQUEST_INT", 2, 0)
            ]
            assert links[1].mission.upload is not None and links[0].mission.upload is None
        finally:
            gcs.close()
            ep.close()

    asyncio.run(main())
