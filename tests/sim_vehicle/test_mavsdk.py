"""MAVSDK (its bundled native library) as the ground station, for both personas, over real UDP:
connect, upload a 50-item mission with MissionRaw, download it back, arm, start, and follow
the progress until MAVSDK itself reports the mission finished."""

from __future__ import annotations

import asyncio

import pytest

from tests.sim_vehicle.helpers import HOME, SimProcess, free_port

mavsdk = pytest.importorskip("mavsdk.asyncio")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402

SPEEDUP = "40"


def fifty_items(persona: str) -> list:
    """Home (ArduPilot only), takeoff, a speed change, then lawnmower waypoints up to 50 items."""
    out: list = []

    def add(cmd, frame=6, x=None, y=None, z=0.0, p1=0.0, p2=0.0):
        lat = lon = 0
        if x is not None:
            la, lo, _ = HOME.to_global(x, y)
            lat, lon = round(la * 1e7), round(lo * 1e7)
        current = 1 if not out else 0
        out.append(MissionItem(len(out), frame, cmd, current, 1, p1, p2, 0.0, 0.0, lat, lon, z, 0))

    if persona == "ardupilot":
        add(16, frame=0, x=0.0, y=0.0, z=HOME.alt0)  # item 0 = home, absolute altitude
    add(22, z=10.0)  # NAV_TAKEOFF
    add(178, frame=2, p1=1.0, p2=8.0)  # DO_CHANGE_SPEED 8 m/s
    k = 0
    while len(out) < 50:
        add(16, x=(k // 2) * 5.0 + 1.0, y=1.0 if k % 4 in (0, 3) else 16.0, z=10.0)
        k += 1
    return out


async def fly(persona: str, port: int) -> dict:
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    seen: dict = {"progress": []}
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await m.first_autopilot(timeout_s=15.0)
        assert system is not None, "MAVSDK found no autopilot"
        mission, action, telemetry = (
            MissionRawAsync(system),
            ActionAsync(system),
            TelemetryAsync(system),
        )
        param = ParamAsync(system)  # integer and float parameters in the persona's encoding
        if persona == "ardupilot":
            speed, flag = "WPNAV_SPEED", "FS_GCS_ENABLE"
        else:
            speed, flag = "MPC_XY_CRUISE", "NAV_DLL_ACT"
        await param.set_param_int(flag, 0)
        seen["params"] = (await param.get_param_float(speed), await param.get_param_int(flag))
        items = fifty_items(persona)
        await mission.upload_mission(items)
        back = await mission.download_mission()
        seen["download"] = back
        seen["items"] = items
        async for health in telemetry.subscribe_health():
            if health.is_armable and health.is_global_position_ok and health.is_home_position_ok:
                break
        await action.arm()
        await mission.start_mission()

        # Progress is collected on the side and "finished" polled: checking it only when a
        # progress event arrives can miss the moment MAVSDK flips it after the last event.
        async def collect():
            async for p in mission.subscribe_mission_progress():
                seen["progress"].append((p.current, p.total))

        collector = asyncio.create_task(collect())
        while not await mission.is_mission_finished():
            await asyncio.sleep(0.2)
        for _ in range(25):  # the last progress event may trail the finished flag
            if seen["progress"] and seen["progress"][-1][0] == seen["progress"][-1][1]:
                break
            await asyncio.sleep(0.2)
        collector.cancel()
        seen["finished"] = await mission.is_mission_finished()
        seen["in_air"] = await telemetry.in_air()
    return seen


@pytest.mark.slow
@pytest.mark.timeout(90)
@pytest.mark.parametrize("persona", ["ardupilot", "px4"])
def test_mavsdk_flies_a_50_item_mission(persona):
    port = free_port()
    sim = SimProcess(
        "--autopilot", persona, "--connect", f"udpout:127.0.0.1:{port}", "--speedup", SPEEDUP
    )
    try:
        seen = asyncio.run(asyncio.wait_for(fly(persona, port), 75))
    finally:
        sim.stop()
    assert len(seen["items"]) == 50
    back = seen["download"]
    assert len(back) == 50
    first = 1 if persona == "ardupilot" else 0  # ArduPilot reports its own home as item 0
    for up, down in zip(seen["items"][first:], back[first:], strict=True):
        assert (down.seq, down.frame, down.command, down.x, down.y) == (
            up.seq,
            up.frame,
            up.command,
            up.x,
            up.y,
        )
        assert down.z == pytest.approx(up.z)
    assert seen["finished"] is True
    currents = [c for c, _ in seen["progress"]]
    assert currents == sorted(currents), "progress never goes backwards"
    assert seen["progress"][-1] == (50, 50)
    assert seen["in_air"] is True  # the last item is a waypoint: it holds there
    assert seen["params"] == ((500.0, 0) if persona == "ardupilot" else (5.0, 0))


async def action_flight(port: int) -> dict:
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    out: dict = {}
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(f"udpin://127.0.0.1:{port}")
        assert await m.first_autopilot(timeout_s=15.0) is not None
        for _ in range(100):  # both vehicles of the one socket show up as systems
            systems = {await s.get_system_id(): s for s in await m.get_systems()}
            if len(systems) == 2:
                break
            await asyncio.sleep(0.1)
        out["systems"] = sorted(systems)
        system = systems[1]
        action, telemetry = ActionAsync(system), TelemetryAsync(system)
        async for health in telemetry.subscribe_health():
            if health.is_armable:
                break
        await action.set_takeoff_altitude(6.0)
        await action.arm()
        await action.takeoff()
        async for p in telemetry.subscribe_position():
            if p.relative_altitude_m > 5.5:
                break
        lat, lon, alt = HOME.to_global(15.0, 10.0, 9.0)
        await action.goto_location(lat, lon, alt, 0.0)
        async for p in telemetry.subscribe_position():
            near = abs(p.latitude_deg - lat) < 3e-6 and abs(p.longitude_deg - lon) < 4e-6
            if near and abs(p.relative_altitude_m - 9.0) < 0.5:
                out["reached"] = (p.latitude_deg, p.longitude_deg)
                break
        await action.return_to_launch()
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
        out["final"] = await telemetry.position()
    return out


@pytest.mark.timeout(60)
def test_mavsdk_action_takeoff_goto_rtl_px4():
    port = free_port()
    url = f"udpout:127.0.0.1:{port}"
    sim = SimProcess("--autopilot", "px4", "--connect", url, "--speedup", "20", count=2)
    try:
        out = asyncio.run(asyncio.wait_for(action_flight(port), 50))
    finally:
        sim.stop()
    _, lon, _ = HOME.to_global(15.0, 10.0)
    assert out["reached"][1] == pytest.approx(lon, abs=4e-6)  # ~0.3 m
    final = out["final"]  # disarmed after landing at home
    assert final.latitude_deg == pytest.approx(HOME.lat0, abs=5e-6)
    assert final.longitude_deg == pytest.approx(HOME.lon0, abs=5e-6)
    assert out["systems"] == [1, 2]  # both vehicles on the one socket are separate systems
