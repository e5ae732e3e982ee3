"""Cost of the emulator, old against new in the same run (issues 11 and 14).

"old" is the emulator as it was: the flight core on its Python backends (a plain-float loop
per vehicle up to 16 vehicles, one numpy batch beyond) and every vehicle ticked at 100 Hz sim;
"new" is the compiled core loop (``sim_vehicle/core/_kernel.c``, bit for bit the same flight)
with idle vehicles parked (``runner.PARK_EVERY``). Figures:

1. CPU per idle vehicle: 50 disarmed vehicles with full default telemetry at 1x and at 10x,
   the process's CPU time over wall time, per vehicle (% of one core);
2. realised speed-up of 3 vehicles flying looping missions at a requested 60x (sim s per
   wall s), with the CPU seconds each sim second costs and so the speed-up one free core
   would give;
3. upload of a 700-item mission with 50 vehicles running at 10x (the soak's setting): the
   emulator in a child process, our GCS stack (``gcs.comms``) here; one upload alone, then
   10 at once (the soak's 10 lanes), seconds each.

The machine is shared: wall figures move with the load, CPU figures much less. No asserts.

    .venv/bin/python bench/bench_emulator_cost.py [--seconds 10] [--parts idle,flying,upload]
                                                 [--items 700] [--json f]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS threads would count as CPU
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sim_fleet import loop_mission
from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.core.compiled import AVAILABLE
from sim_vehicle.geo import LocalFrame
from sim_vehicle.runner import SimConfig, Simulation
from sim_vehicle.transport import Url

HOME = (40.4168, -3.7038, 650.0)


def config(kind: str, n: int, speedup: float, port: int) -> SimConfig:
    old = kind == "old"
    return SimConfig(
        count=n, speedup=speedup, spacing=20.0, url=Url("udpout", "127.0.0.1", port),
        home=LocalFrame(*HOME),
        backend=("scalar" if n <= 16 else "vector") if old else "auto", park=not old,
    )  # fmt: skip


async def _measure(cfg: SimConfig, fly: int, seconds: float) -> dict:
    sim = Simulation(cfg)
    await sim.start()
    for k, link in enumerate(sim.links[:fly]):
        loop_mission(link, k)
    task = asyncio.create_task(sim.run())
    await asyncio.sleep(1.5)  # warm up: take-off, first telemetry
    w0, s0, c0 = time.monotonic(), sim.fleet.t, time.process_time()
    await asyncio.sleep(seconds)
    w1, s1, c1 = time.monotonic(), sim.fleet.t, time.process_time()
    flying = sum(not sim.fleet.on_ground(i) for i in range(cfg.count))
    sim.stop_event.set()
    await task
    wall, sim_s, cpu = w1 - w0, s1 - s0, c1 - c0
    return {"rtf": sim_s / wall, "cpu_share": cpu / wall, "cpu_per_sim_s": cpu / sim_s,
            "flying": flying}  # fmt: skip


def idle(seconds: float) -> list[dict]:
    rows = []
    for speedup in (1.0, 10.0):
        for kind in ("old", "new"):
            r = asyncio.run(_measure(config(kind, 50, speedup, 9), 0, seconds))
            # per vehicle and sim second: what one idle vehicle costs at 1x, comparable
            # between runs that did not reach the speed-up asked for
            r |= {"kind": kind, "speedup": speedup,
                  "per_vehicle_pct": 100 * r["cpu_share"] / 50,
                  "per_vehicle_sim_s_pct": 100 * r["cpu_per_sim_s"] / 50}  # fmt: skip
            rows.append(r)
            print(f"50 idle vehicles at {speedup:g}x, {kind}: CPU {100 * r['cpu_share']:.1f} % "
                  f"of a core at a realised {r['rtf']:.2f}x; per vehicle "
                  f"{r['per_vehicle_pct']:.2f} % now, {r['per_vehicle_sim_s_pct']:.2f} % of a "
                  f"core per sim second", flush=True)  # fmt: skip
    return rows


def flying(seconds: float) -> list[dict]:
    rows = []
    for kind in ("old", "new"):
        r = asyncio.run(_measure(config(kind, 3, 60.0, 9), 3, seconds))
        r |= {"kind": kind, "free_core_speedup": 1.0 / r["cpu_per_sim_s"]}
        rows.append(r)
        print(f"3 vehicles flying at a requested 60x, {kind}: realised {r['rtf']:.1f}x "
              f"(CPU {100 * r['cpu_share']:.0f} %), {1000 * r['cpu_per_sim_s']:.1f} ms CPU per "
              f"sim s: {r['free_core_speedup']:.0f}x on a free core, flying {r['flying']}/3",
              flush=True)  # fmt: skip
    return rows


def _emulator(kind: str, port: int, stop) -> None:
    async def main() -> None:
        sim = Simulation(config(kind, 50, 10.0, port))
        await sim.start()
        task = asyncio.create_task(sim.run())
        while not stop.is_set():
            await asyncio.sleep(0.2)
        sim.stop_event.set()
        await task

    asyncio.run(main())


def _route(n: int, k: int) -> list:
    from gcs.comms import MissionItem

    lat, lon = round(HOME[0] * 1e7), round(HOME[1] * 1e7)
    return [MissionItem(mav.MAV_CMD_NAV_WAYPOINT, x=lat + 300 * k + 3 * i, y=lon + 2 * (i % 50),
                        z=20.0, current=int(i == 0)) for i in range(n)]  # fmt: skip


async def _uploads(port_box, n_items: int) -> dict:
    from gcs.comms import Network

    async with Network(discover=False) as net:
        link = await net.add_link("udpin:127.0.0.1:0")
        port_box.put(link.local_address[1])
        vehicles = await net.wait_vehicles(50, timeout=60)
        by_id = {v.system: v for v in vehicles}
        await asyncio.sleep(2.0)  # every vehicle's telemetry flowing

        async def one(sysid: int) -> float:
            t0 = time.monotonic()
            await by_id[sysid].upload_mission(_route(n_items, sysid))
            return time.monotonic() - t0

        out: dict = {}
        try:
            out["alone_s"] = await one(1)
            times = await asyncio.gather(*(one(s) for s in range(11, 21)))
            out["ten_at_once_s"] = {"median": statistics.median(times), "max": max(times)}
        except Exception as exc:  # a failed upload is a figure too
            out["error"] = f"{type(exc).__name__}: {exc}"
        await net.close()
        return out


async def _upload_run(kind: str, n_items: int, ctx) -> dict:
    """The GCS binds first; its port goes to the emulator child through the queue."""
    box, stop = ctx.Queue(), ctx.Event()
    loop = asyncio.get_running_loop()
    gcs = asyncio.create_task(_uploads(box, n_items))
    port = await loop.run_in_executor(None, box.get, True, 30)
    p = ctx.Process(target=_emulator, args=(kind, port, stop), daemon=True)
    p.start()
    try:
        return await asyncio.wait_for(gcs, 240)
    finally:
        stop.set()
        await loop.run_in_executor(None, p.join, 20)
        if p.is_alive():
            p.kill()


def upload(n_items: int) -> list[dict]:
    rows = []
    ctx = mp.get_context("spawn")
    for kind in ("old", "new"):
        result = asyncio.run(_upload_run(kind, n_items, ctx)) | {"kind": kind}
        rows.append(result)
        if "error" in result:
            print(f"{n_items}-item upload, 50 vehicles at 10x, {kind}: {result['error']}",
                  flush=True)  # fmt: skip
        else:
            ten = result["ten_at_once_s"]
            print(f"{n_items}-item upload, 50 vehicles at 10x, {kind}: alone "
                  f"{result['alone_s']:.2f} s; 10 at once median {ten['median']:.2f} s, max "
                  f"{ten['max']:.2f} s", flush=True)  # fmt: skip
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="wall s per measurement")
    ap.add_argument("--items", type=int, default=700)
    ap.add_argument("--parts", default="idle,flying,upload", help="which of them to run")
    ap.add_argument("--json")
    a = ap.parse_args()
    if not AVAILABLE:
        print("sim_vehicle.core._kernel is not built: 'new' runs the Python backends too")
    print(f"load average at the start: {os.getloadavg()}", flush=True)
    parts, res = a.parts.split(","), {}
    if "idle" in parts:
        res["idle"] = idle(a.seconds)
    if "flying" in parts:
        res["flying_60x"] = flying(a.seconds)
    if "upload" in parts:
        res["upload"] = upload(a.items)
    print(f"load average at the end: {os.getloadavg()}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
