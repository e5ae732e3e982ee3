"""Discovery when the link is busy (issue 14's soak: a service restarted beside 50 flying
vehicles hears them all at once and its first commands go unanswered): a timeout is tried
again patiently, not taken for a refusal; a vehicle that refuses SET_MESSAGE_INTERVAL gets
its telemetry asked per stream group at the rates needed, not every stream at the fastest.
Real UDP sockets on 127.0.0.1, :class:`gcs.comms.peer.PeerVehicle` as the vehicle."""

from __future__ import annotations

import asyncio
from typing import Any

from gcs.comms import Network
from gcs.comms.dialect import mavlink
from gcs.comms.network import DEFAULT_RATES
from gcs.comms.peer import PeerVehicle
from gcs.comms.streams import stream_rates


class LosesFirst(PeerVehicle):
    """Drops the first ``n`` COMMAND_LONGs of each command id it gets (no ACK), as a link
    busy with a burst loses them, then answers as usual."""

    def __init__(self, *args: Any, n: int = 3, **kw: Any):
        super().__init__(*args, **kw)
        self.n, self.dropped = n, {}

    def handle(self, msg: Any) -> list[Any]:
        if msg.get_type() == "COMMAND_LONG":
            k = self.dropped.get(msg.command, 0)
            if k < self.n:
                self.dropped[msg.command] = k + 1
                return []
        return super().handle(msg)


async def discovered(net: Network, peer: PeerVehicle) -> str:
    events = net.subscribe()
    await peer.start()
    async with asyncio.timeout(30):
        while (ev := await events.get()).kind != "discovered":
            pass
    return ev.detail


def test_unanswered_discovery_commands_are_tried_again_not_taken_for_a_refusal(run):
    async def main():
        async with Network() as net:
            link = await net.add_link("udpin:127.0.0.1:0")
            peer = LosesFirst(("127.0.0.1", link.local_address[1]), system=7, n=3)
            try:
                # three quick tries (0.5 s) lost: before, the rates fell back at once
                assert await discovered(net, peer) == "SET_MESSAGE_INTERVAL"
                assert net.vehicles[7].autopilot_version is not None  # its capabilities too
                asked = {int(c.param1) for c in peer.commands
                         if c.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL}  # fmt: skip
                assert asked == set(DEFAULT_RATES)
                assert not any(m.get_type() == "REQUEST_DATA_STREAM" for m in peer.received)
            finally:
                await peer.close()

    run(main())


def test_a_refused_set_message_interval_asks_each_stream_group_at_its_rate(run):
    async def main():
        async with Network() as net:
            link = await net.add_link("udpin:127.0.0.1:0")
            peer = PeerVehicle(("127.0.0.1", link.local_address[1]), system=8)
            unsupported = mavlink.MAV_RESULT_UNSUPPORTED
            peer.command_results[mavlink.MAV_CMD_SET_MESSAGE_INTERVAL] = unsupported
            try:
                assert await discovered(net, peer) == "REQUEST_DATA_STREAM"
                async with asyncio.timeout(5):
                    while not any(m.get_type() == "REQUEST_DATA_STREAM" for m in peer.received):
                        await asyncio.sleep(0.05)
                await asyncio.sleep(0.1)
                got = {m.req_stream_id: m.req_message_rate for m in peer.received
                       if m.get_type() == "REQUEST_DATA_STREAM" and m.start_stop == 1}  # fmt: skip
                # positions and attitude at 5 Hz, status and battery at 1 Hz; never ALL at 5
                assert got == {
                    mavlink.MAV_DATA_STREAM_POSITION: 5,
                    mavlink.MAV_DATA_STREAM_EXTRA1: 5,
                    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: 1,
                    mavlink.MAV_DATA_STREAM_EXTRA3: 1,
                }
                assert got == stream_rates(DEFAULT_RATES)
            finally:
                await peer.close()

    run(main())
