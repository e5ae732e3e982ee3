"""Links, discovery, routing and uploads over real sockets on 127.0.0.1."""

from __future__ import annotations

import asyncio
import socket
import struct
import time

import pytest
from pymavlink import mavutil

from gcs.comms import MissionItem, Network
from gcs.comms.dialect import mavlink, new_codec
from gcs.comms.items import FENCE, MISSION
from gcs.comms.lossy import Loss, LossyUdpProxy
from gcs.comms.mission_vehicle import MissionServer
from gcs.comms.peer import PeerVehicle
from gcs.comms.tlog import TlogWriter
from gcs.errors import LinkError, ProtocolError, VehicleTimeout


def route(n: int) -> list[MissionItem]:
    return [
        MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, x=404168000 + 10 * i, y=-37038000, z=15.0)
        for i in range(n)
    ]


async def fleet(net: Network, count: int, flavour: str = "ardupilot", **kw):
    link = await net.add_link("udpin:127.0.0.1:0")
    port = link.local_address[1]
    peers = [
        await PeerVehicle(("127.0.0.1", port), system=10 + i, flavour=flavour, **kw).start()
        for i in range(count)
    ]
    return link, peers


async def close_all(peers):
    for p in peers:
        await p.close()


def test_discovery_flavour_capabilities_and_rates(run):
    async def main():
        async with Network() as net:
            events = net.subscribe()
            _, peers = await fleet(net, 2, flavour="px4")
            vehicles = await net.wait_vehicles(2, timeout=5)
            assert [v.system for v in vehicles] == [10, 11]
            assert all(v.flavour == "px4" for v in vehicles)
            kinds = []
            while kinds.count("discovered") < 2:
                kinds.append((await events.get()).kind)
            assert kinds.count("vehicle_found") == 2
            assert vehicles[0].capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            asked = {int(c.param1) for c in peers[0].commands
                     if c.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL}  # fmt: skip
            assert mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT in asked
            # the GCS heartbeat reached the vehicle with the ids ArduPilot expects
            async with asyncio.timeout(5):
                while not any(m.get_type() == "HEARTBEAT" for m in peers[0].received):
                    await asyncio.sleep(0.05)
            hb = next(m for m in peers[0].received if m.get_type() == "HEARTBEAT")
            assert (hb.get_srcSystem(), hb.get_srcComponent()) == (255, 190)
            assert (hb.type, hb.autopilot) == (mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID)
            await close_all(peers)

    run(main())


def test_rates_fall_back_to_request_data_stream(run):
    async def main():
        async with Network() as net:
            events = net.subscribe()
            _, peers = await fleet(net, 1)
            peers[0].command_results[mavlink.MAV_CMD_SET_MESSAGE_INTERVAL] = (
                mavlink.MAV_RESULT_UNSUPPORTED
            )
            await net.wait_vehicles(1, timeout=5)
            while (ev := await events.get()).kind != "discovered":
                pass
            assert ev.detail == "REQUEST_DATA_STREAM"
            await asyncio.sleep(0.1)
            assert any(m.get_type() == "REQUEST_DATA_STREAM" for m in peers[0].received)
            await close_all(peers)

    run(main())


def test_concurrent_uploads_with_verify_on_one_port(run):
    async def main():
        async with Network(discover=False) as net:
            _, peers = await fleet(net, 4)
            vehicles = await net.wait_vehicles(4, timeout=5)
            missions = {v.system: route(50 + 10 * i) for i, v in enumerate(vehicles)}
            reports = await asyncio.gather(
                *[v.upload_mission(missions[v.system], verify=True) for v in vehicles]
            )
            for peer, report in zip(peers, reports, strict=True):
                assert report.verified and report.items == len(missions[peer.system])
                stored = peer.mission.missions[MISSION]
                assert [it.x for it in stored] == [it.x for it in missions[peer.system]]
                assert report.opaque_id == peer.mission.opaque[MISSION]
            # fence and mission are separate stores on the same vehicle
            fence = route(4)
            await vehicles[0].upload_mission(fence, FENCE)
            assert len(peers[0].mission.missions[FENCE]) == 4
            assert len(await vehicles[0].download_mission()) == 50
            await vehicles[0].set_current(3)
            await vehicles[0].clear_mission()
            assert peers[0].mission.missions[MISSION] == []
            await close_all(peers)

    run(main())


def test_upload_nak_and_command_and_params(run):
    async def main():
        async with Network(discover=False) as net:
            server = MissionServer(reject=mavlink.MAV_MISSION_INVALID_PARAM1)
            _, peers = await fleet(net, 1, mission=server)
            [v] = await net.wait_vehicles(1, timeout=5)
            events = net.subscribe()
            with pytest.raises(ProtocolError, match="MAV_MISSION_INVALID_PARAM1"):
                await v.upload_mission(route(3))
            nak = events.get_nowait()
            assert (nak.kind, nak.detail["result"]) == ("nak", "MAV_MISSION_INVALID_PARAM1")
            peers[0].command_results[mavlink.MAV_CMD_COMPONENT_ARM_DISARM] = (
                mavlink.MAV_RESULT_DENIED
            )
            with pytest.raises(ProtocolError, match="MAV_RESULT_DENIED"):
                await v.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            peers[0].in_progress.add(mavlink.MAV_CMD_DO_SET_MODE)
            result = await v.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 4)
            assert result.result == "MAV_RESULT_ACCEPTED" and result.progress == 50
            assert (await v.get_param("WPNAV_SPEED")).value == 500.0
            assert (await v.set_param("WPNAV_SPEED", 650.0)).value == 650.0
            assert peers[0].params["WPNAV_SPEED"][0] == 650.0
            await close_all(peers)

    run(main())


def test_silent_vehicle_ends_in_timeout(run):
    async def main():
        async with Network(discover=False) as net:
            _, peers = await fleet(net, 1)
            [v] = await net.wait_vehicles(1, timeout=5)
            v.timing.handshake, v.timing.retries = 0.2, 2  # keep the test short
            peers[0].silent = True
            t0 = time.monotonic()
            with pytest.raises(VehicleTimeout, match="first MISSION_REQUEST"):
                await v.upload_mission(route(5))
            assert time.monotonic() - t0 < 10
            await close_all(peers)

    run(main())


def test_no_vehicle_found_is_a_clear_error(run):
    async def main():
        async with Network() as net:
            await net.add_link("udpin:127.0.0.1:0")
            with pytest.raises(VehicleTimeout, match="found 0 of 1 vehicle"):
                await net.wait_vehicles(1, timeout=0.3)

    run(main())


def test_port_in_use_and_refused_are_link_errors(run):
    async def main():
        blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        blocker.bind(("127.0.0.1", 0))
        port = blocker.getsockname()[1]
        try:
            async with Network() as net:
                with pytest.raises(LinkError, match="already in use"):
                    await net.add_link(f"udpin:127.0.0.1:{port}")
                listener = socket.socket()
                listener.bind(("127.0.0.1", 0))
                free = listener.getsockname()[1]
                listener.close()
                with pytest.raises(LinkError, match="connection refused"):
                    await net.add_link(f"tcp:127.0.0.1:{free}")
        finally:
            blocker.close()

    run(main())


def test_serial_link_without_device_is_a_link_error(run):
    async def main():
        async with Network() as net:
            with pytest.raises(LinkError, match=r"pyserial|cannot open serial device"):
                await net.add_link("serial:/dev/does-not-exist:57600")

    run(main())


def test_tcpin_link_discovers_and_answers(run):
    async def main():
        async with Network(discover=False) as net:
            link = await net.add_link("tcpin:127.0.0.1:0")
            reader, writer = await asyncio.open_connection("127.0.0.1", link.local_address[1])
            codec = new_codec(42, 1)
            hb = mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 3, 3)
            writer.write(hb.pack(codec))
            [v] = await net.wait_vehicles(1, timeout=5)
            assert (v.system, v.flavour) == (42, "ardupilot")
            v.send(mavlink.MAVLink_mission_request_list_message(42, 1, 0))
            got = []
            while not any(m.get_type() == "MISSION_REQUEST_LIST" for m in got):
                got += codec.parse_buffer(await reader.read(1024)) or []
            writer.close()

    run(main())


def test_fallback_link_then_link_lost_and_restored(run):
    """Primary and fallback link to one vehicle: silence the primary, traffic moves to the
    fallback; silence both, the vehicle is reported lost within ~5 s; speak again, restored."""

    async def main():
        async with Network(discover=False) as net:
            events = net.subscribe()
            a = await net.add_link("udpin:127.0.0.1:0")
            b = await net.add_link("udpin:127.0.0.1:0")
            store = MissionServer()
            pa = await PeerVehicle(("127.0.0.1", a.local_address[1]), 5, mission=store).start()
            [v] = await net.wait_vehicles(1, timeout=5)
            pb = await PeerVehicle(("127.0.0.1", b.local_address[1]), 5, mission=store).start()
            while len(v.links) < 2:
                await asyncio.sleep(0.05)
            assert v.links == [a, b] and v.link is a
            pa.silent = True
            t0 = time.monotonic()
            while (ev := await events.get()).kind != "link_lost_on":
                pass
            assert ev.detail["link"] == a.name and time.monotonic() - t0 < 6.5
            assert v.link is b
            sent_b = b.sent
            await v.upload_mission(route(20))
            assert len(store.missions[MISSION]) == 20 and b.sent > sent_b
            pb.silent = True
            t0 = time.monotonic()
            while (ev := await events.get()).kind != "link_lost":
                pass
            assert ev.system == 5 and time.monotonic() - t0 < 6.5
            pa.silent = False
            while (ev := await events.get()).kind != "link_restored":
                pass
            assert v.link is a
            await close_all([pa, pb])

    run(main(), timeout=40)


def test_lossy_udp_proxy_upload_exact_or_clear_error(run):
    async def main():
        async with Network(discover=False) as net:
            link = await net.add_link("udpin:127.0.0.1:0")
            loss = Loss(drop=0.1, duplicate=0.05, reorder=0.1, delay=(0.0, 0.01))
            proxy = LossyUdpProxy(("127.0.0.1", link.local_address[1]), loss, loss, seed=7)
            port = await proxy.start()
            store = MissionServer()
            peer = await PeerVehicle(("127.0.0.1", port), 3, mission=store).start()
            [v] = await net.wait_vehicles(1, timeout=10)
            items = route(40)
            try:
                report = await v.upload_mission(items)
            except (VehicleTimeout, ProtocolError):
                assert len(store.missions[MISSION]) in (0, 40)
            else:
                assert report.items == 40
                assert [it.x for it in store.missions[MISSION]] == [it.x for it in items]
            assert proxy.counts["up_dropped"] > 0 and proxy.counts["down_dropped"] > 0
            await peer.close()
            proxy.close()

    run(main())


def test_tlog_reads_back_with_pymavlink(run, tmp_path):
    async def main():
        async with Network(discover=False, tlog_dir=tmp_path) as net:
            _, peers = await fleet(net, 1)
            [v] = await net.wait_vehicles(1, timeout=5)
            await v.upload_mission(route(5))
            await close_all(peers)

    t_start = time.time()
    run(main())
    [path] = list(tmp_path.glob("*.tlog"))
    log = mavutil.mavlink_connection(str(path))
    types, stamps = [], []
    while (msg := log.recv_match()) is not None:
        types.append(msg.get_type())
        stamps.append(msg._timestamp)
    log.close()
    assert "HEARTBEAT" in types and types.count("MISSION_ITEM_INT") >= 5
    assert {"MISSION_COUNT", "MISSION_ACK"} <= set(types)
    assert t_start - 1 <= stamps[0] <= stamps[-1] <= time.time() + 1


def test_tlog_rotates_by_size(tmp_path):
    writer = TlogWriter(tmp_path / "x.tlog", max_bytes=100, backups=2)
    packet = bytes(40)
    for _ in range(12):
        writer.write(packet, when=1.0)
    writer.close()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["x.1.tlog", "x.2.tlog", "x.tlog"]
    data = (tmp_path / "x.1.tlog").read_bytes()
    assert struct.unpack(">Q", data[:8])[0] == 1_000_000 and len(data) == 3 * 48
