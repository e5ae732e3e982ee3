"""Mission upload benchmark: our GCS vs MAVSDK's MissionRaw client, same MAVSDK vehicle.

1. Loopback, 1000 items: one MAVSDK vehicle (MissionRawServer) instance, first connected to
   our GCS, then to a MAVSDK ground station (see ``loopback`` for why not both at once); the
   median of ``--reps`` uploads each.
2. Lossy links (seeded LossyUdpProxy, drop each way, plus 5 % duplicates and 10 % reorders),
   real UDP against the same kind of MAVSDK vehicle: completion (exact, checked against what
   MissionRawServer received) and time, ours and MAVSDK's, ``--lossy-trials`` per rate with
   ``--lossy-items`` items (real time: each lost round trip costs MAVSDK's 0.5 s re-request).
3. The same damage in virtual time (gcs.comms.lossy.simulate) between our upload machine and
   our vehicle twin, ``--sim-trials`` seeded trials of 1000 items: completion rate and the
   virtual duration of the transfer.

    .venv/bin/python bench/bench_comms_upload.py [--reps 5] [--lossy-trials 5] [--sim-trials 100]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import statistics
import time

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.plugins.mission_raw import MissionItem as SdkItem
from mavsdk.plugins.mission_raw_server import MissionRawServer

from gcs.comms import MissionItem, Network
from gcs.comms.items import compare_items, f32, numbered
from gcs.comms.lossy import Loss, LossyUdpProxy, simulate
from gcs.comms.mission import MissionUpload
from gcs.comms.mission_vehicle import MissionServer
from gcs.errors import GCSError


def route(n: int) -> list[MissionItem]:
    # MAVSDK's client insists on exactly one item flagged current (the first)
    return [
        MissionItem(16, param2=2.0, x=404168000 + 31 * i, y=-37038000 - 17 * i,
                    z=20.0 + 0.01 * i, current=int(i == 0))
        for i in range(n)
    ]  # fmt: skip


def sdk_items(items: list[MissionItem]) -> list[SdkItem]:
    return [
        SdkItem(i, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2,
                it.param3, it.param4, it.x, it.y, it.z, it.mission_type)
        for i, it in enumerate(items)
    ]  # fmt: skip


def exact(sent: list[MissionItem], received) -> bool:
    if len(sent) != len(received):
        return False
    for i, (a, b) in enumerate(zip(sent, received, strict=True)):
        if (i, a.command, a.frame, a.x, a.y, a.current) != (
            b.seq,
            b.command,
            b.frame,
            b.x,
            b.y,
            b.current,
        ):
            return False
        for name in ("param1", "param2", "param3", "param4", "z"):
            want, got = f32(getattr(a, name)), getattr(b, name)
            if not (want == got or (math.isnan(want) and math.isnan(got))):
                return False
    return True


class Vehicle:
    """A MAVSDK autopilot with MissionRawServer, sending to the given UDP ports."""

    def __init__(self, ports: list[int]):
        self.ports = ports

    async def __aenter__(self):
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        await self.sdk.__aenter__()
        self.handles = [
            await self.sdk.add_any_connection(f"udpout://127.0.0.1:{port}") for port in self.ports
        ]
        self.server = MissionRawServer(await self.sdk.server_component())
        loop = asyncio.get_running_loop()
        self.plans: asyncio.Queue = asyncio.Queue()
        self.server.subscribe_incoming_mission(
            lambda r, plan, _ud: loop.call_soon_threadsafe(
                self.plans.put_nowait, (r, plan.mission_items)
            )
        )
        return self

    async def received(self, timeout: float = 5.0):
        """The next successfully received mission (MAVSDK also reports failed attempts)."""
        async with asyncio.timeout(timeout):
            while True:
                result, items = await self.plans.get()
                if result.name == "SUCCESS":
                    return items

    async def reconnect(self, port: int) -> None:
        """Drop the current connections and send to ``port`` instead (same vehicle)."""
        for handle in self.handles:
            await self.sdk.remove_connection(handle)
        self.handles = [await self.sdk.add_any_connection(f"udpout://127.0.0.1:{port}")]

    def drain(self) -> None:
        while not self.plans.empty():
            self.plans.get_nowait()

    async def __aexit__(self, *exc):
        self.server.destroy()
        await self.sdk.__aexit__(*exc)


class SdkGcs:
    def __init__(self, port: int):
        self.port = port

    async def __aenter__(self):
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await self.sdk.__aenter__()
        await self.sdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        system = await self.sdk.first_autopilot(timeout_s=10.0)
        if system is None:
            raise RuntimeError("MAVSDK ground station found no vehicle")
        self.mission = MissionRawAsync(system)
        await asyncio.sleep(1.0)  # let it see AUTOPILOT_VERSION (MISSION_INT capability)
        return self

    async def upload(self, items: list[SdkItem], timeout: float) -> None:
        await asyncio.wait_for(self.mission.upload_mission(items), timeout)

    async def __aexit__(self, *exc):
        await self.sdk.__aexit__(*exc)


async def loopback(n: int, reps: int) -> dict:
    """Ours, then MAVSDK's client, against one MAVSDK vehicle instance. The vehicle talks to
    one ground station at a time: with two connections at once, MAVSDK 4.1's vehicle answers
    our requests about 3x slower (it does not slow its own client down), which would measure
    MAVSDK rather than us."""
    items = route(n)
    sdk_list = sdk_items(items)
    ours, theirs = [], []
    async with Network(discover=False) as net:
        link = await net.add_link("udpin:127.0.0.1:0")
        async with Vehicle([link.local_address[1]]) as vehicle:
            [v] = await net.wait_vehicles(1, timeout=10)
            for _ in range(reps):
                vehicle.drain()
                t0 = time.perf_counter()
                await v.upload_mission(items)
                ours.append(time.perf_counter() - t0)
                assert exact(items, await vehicle.received()), "our upload not exact"
            await net.close()
            sdk_port = _free_port()
            async with SdkGcsLater(sdk_port) as gcs:
                await vehicle.reconnect(sdk_port)
                await gcs.connect()
                for _ in range(reps):
                    vehicle.drain()
                    t0 = time.perf_counter()
                    await gcs.upload(sdk_list, 30)
                    theirs.append(time.perf_counter() - t0)
                    assert exact(items, await vehicle.received()), "MAVSDK upload not exact"
    o, t = statistics.median(ours), statistics.median(theirs)
    return {"items": n, "reps": reps, "ours_s": round(o, 4), "mavsdk_s": round(t, 4),
            "ratio": round(o / t, 2), "ours_min_s": round(min(ours), 4),
            "mavsdk_min_s": round(min(theirs), 4),
            "ours_all": [round(x, 4) for x in ours],
            "mavsdk_all": [round(x, 4) for x in theirs]}  # fmt: skip


def loss_of(p: float) -> Loss:
    return Loss(drop=p, duplicate=0.05, reorder=0.1, delay=(0.0, 0.005))


async def lossy_trial(client: str, items: list[MissionItem], p: float, seed: int) -> dict:
    """One upload through a fresh proxy and vehicle: exact / error and seconds."""
    timeout = 60.0 + 2.0 * len(items)
    if client == "ours":
        async with Network(discover=False) as net:
            link = await net.add_link("udpin:127.0.0.1:0")
            proxy = LossyUdpProxy(
                ("127.0.0.1", link.local_address[1]), loss_of(p), loss_of(p), seed
            )
            port = await proxy.start()
            try:
                async with Vehicle([port]) as vehicle:
                    [v] = await net.wait_vehicles(1, timeout=20)
                    t0 = time.perf_counter()
                    try:
                        await asyncio.wait_for(v.upload_mission(items), timeout)
                    except (GCSError, TimeoutError) as exc:
                        return {"ok": False, "s": time.perf_counter() - t0, "error": str(exc)}
                    dt = time.perf_counter() - t0
                    ok = exact(items, await vehicle.received(10))
                    return {"ok": ok, "s": dt, "error": None if ok else "not exact"}
            finally:
                proxy.close()
    # MAVSDK's client behind the same kind of proxy
    sdk_port = _free_port()
    proxy = LossyUdpProxy(("127.0.0.1", sdk_port), loss_of(p), loss_of(p), seed)
    async with SdkGcsLater(sdk_port) as gcs:
        port = await proxy.start()
        try:
            async with Vehicle([port]) as vehicle:
                await gcs.connect()
                t0 = time.perf_counter()
                try:
                    await gcs.upload(sdk_items(items), timeout)
                except Exception as exc:  # MissionRawError, timeout
                    return {"ok": False, "s": time.perf_counter() - t0, "error": str(exc)}
                dt = time.perf_counter() - t0
                ok = exact(items, await vehicle.received(10))
                return {"ok": ok, "s": dt, "error": None if ok else "not exact"}
        finally:
            proxy.close()


class SdkGcsLater(SdkGcs):
    """MAVSDK ground station whose listening socket exists before the vehicle starts."""

    async def __aenter__(self):
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await self.sdk.__aenter__()
        await self.sdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        return self

    async def connect(self):
        system = await self.sdk.first_autopilot(timeout_s=20.0)
        if system is None:
            raise RuntimeError("MAVSDK ground station found no vehicle")
        self.mission = MissionRawAsync(system)
        await asyncio.sleep(1.0)


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def lossy(n: int, trials: int, rates: list[float]) -> list[dict]:
    items = route(n)
    rows = []
    for p in rates:
        for client in ("ours", "mavsdk"):
            results = [await lossy_trial(client, items, p, seed) for seed in range(trials)]
            done = [r for r in results if r["ok"]]
            rows.append({
                "loss_each_way": p, "client": client, "items": n, "trials": trials,
                "exact": len(done), "completion": round(len(done) / trials, 3),
                "median_s": round(statistics.median(r["s"] for r in done), 3) if done else None,
                "errors": sorted({r["error"][:80] for r in results if r["error"]}),
            })  # fmt: skip
            print(json.dumps(rows[-1]), flush=True)
    return rows


def simulated(n: int, trials: int, rates: list[float]) -> list[dict]:
    items = route(n)
    rows = []
    for p in rates:
        ok, times, restarts = 0, [], 0
        t_wall = time.perf_counter()
        for seed in range(trials):
            vehicle = MissionServer()
            machine = MissionUpload(items, 1)
            clock = {"end": 0.0}
            try:
                # a 1000-item upload at 30 % loss takes minutes of (virtual) link time
                simulate(machine, vehicle, loss_of(p), loss_of(p), seed=seed, max_time=7200)
            except GCSError:
                continue
            finally:
                restarts += getattr(machine, "restarts", 0)
            clock["end"] = _virtual_end(machine)
            if not compare_items(numbered(items, 0), vehicle.missions[0], "generic"):
                ok += 1
                times.append(clock["end"])
        rows.append({
            "loss_each_way": p, "items": n, "trials": trials, "exact": ok,
            "completion": round(ok / trials, 3),
            "median_virtual_s": round(statistics.median(times), 2) if times else None,
            "restarts": restarts, "wall_s": round(time.perf_counter() - t_wall, 1),
        })  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    return rows


def _virtual_end(machine: MissionUpload) -> float:
    return machine._heard  # time of the last request answered, close to the ACK


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--items", type=int, default=1000)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--lossy-items", type=int, default=100)
    ap.add_argument("--lossy-trials", type=int, default=5)
    ap.add_argument("--sim-trials", type=int, default=100)
    ap.add_argument("--rates", default="0.1,0.3")
    ap.add_argument("--skip-real-lossy", action="store_true")
    ap.add_argument("--only-virtual", action="store_true")
    args = ap.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    out: dict = {}
    if args.only_virtual:
        out["lossy_virtual"] = simulated(args.items, args.sim_trials, rates)
        return
    out["loopback"] = asyncio.run(loopback(args.items, args.reps))
    print(json.dumps(out["loopback"]), flush=True)
    if not args.skip_real_lossy:
        out["lossy_udp"] = asyncio.run(lossy(args.lossy_items, args.lossy_trials, rates))
    out["lossy_virtual"] = simulated(args.items, args.sim_trials, rates)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
