"""Speed of the whole emulator (flight core + autopilot + MAVLink telemetry over UDP).

Measures
  1. how many vehicles one process runs at 1x with full default telemetry (~33 messages/s per
     vehicle) while every vehicle flies a looping mission: for each fleet size, the achieved
     real-time factor (sim s per wall s), the CPU share, and the telemetry a separate receiving
     process actually got per vehicle;
  2. one vehicle flying as fast as it can (--speedup 1000): the real-time factor.
The receiver is another process, so decoding does not steal this process's CPU.

    .venv/bin/python bench/bench_sim_fleet.py [--counts 10,25,50,75,100] [--seconds 10] [--json f]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import platform
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.mavlink.dialect import Decoder
from sim_vehicle.missions import MissionItem
from sim_vehicle.runner import SimConfig, Simulation
from sim_vehicle.transport import Url


def sink(port: int, seconds: float, out: mp.Queue) -> None:
    """Count decoded messages per system id for `seconds` after the first datagram."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    s.bind(("127.0.0.1", port))
    s.settimeout(5.0)
    dec, counts = Decoder(), {}
    try:
        s.recvfrom(65536)
    except TimeoutError:
        out.put({})
        return
    t_end = time.monotonic() + seconds
    s.settimeout(0.2)
    while time.monotonic() < t_end:
        try:
            data, _ = s.recvfrom(65536)
        except TimeoutError:
            continue
        for m in dec.feed_datagram(data):
            counts[m.get_srcSystem()] = counts.get(m.get_srcSystem(), 0) + 1
    out.put({k: v / seconds for k, v in counts.items()})


def loop_mission(link, k: int) -> None:
    """Takeoff, a 30 m square, DO_JUMP back for ever; starts the vehicle on it."""
    fr, (hx, hy, _) = link.frame, link.ap.home

    def wp(seq, x, y, cmd=mav.MAV_CMD_NAV_WAYPOINT, p1=0.0, p2=0.0, frame=6):
        lat, lon, _ = fr.to_global(hx + x, hy + y)
        return MissionItem(
            seq, frame, cmd, 0, 1, p1, p2, 0, 0, round(lat * 1e7), round(lon * 1e7), 10.0
        )

    items = [wp(0, 0, 0), wp(1, 0, 0, mav.MAV_CMD_NAV_TAKEOFF)]
    items += [wp(2 + j, x, y) for j, (x, y) in enumerate([(30, 0), (30, 30), (0, 30), (0, 0)])]
    items.append(wp(6, 0, 0, mav.MAV_CMD_DO_JUMP, p1=2, p2=-1, frame=2))
    link.store.replace(0, items)
    link.ap.t = 3.0
    link.ap.set_mode(link.persona.custom_mode("hold", prefer="LOITER"))
    link.ap.arm()
    link.ap.mission_start()


async def run_fleet(n: int, speedup: float, seconds: float, port: int) -> dict:
    cfg = SimConfig(count=n, url=Url("udpout", "127.0.0.1", port), speedup=speedup, spacing=40.0)
    sim = Simulation(cfg)
    await sim.start()
    for k, link in enumerate(sim.links):
        loop_mission(link, k)
    task = asyncio.create_task(sim.run())
    await asyncio.sleep(2.0)  # warm up: take off, first telemetry
    w0, s0, c0, lag0 = time.monotonic(), sim.fleet.t, time.process_time(), sim.lag_dropped
    await asyncio.sleep(seconds)
    w1, s1, c1 = time.monotonic(), sim.fleet.t, time.process_time()
    flying = sum(1 for lk in sim.links if not sim.fleet.on_ground(sim.links.index(lk)))
    sim.stop_event.set()
    await task
    return {
        "vehicles": n,
        "speedup": speedup,
        "rtf": (s1 - s0) / (w1 - w0),
        "cpu_share": (c1 - c0) / (w1 - w0),
        "lag_dropped_s": sim.lag_dropped - lag0,
        "flying": flying,
    }


def measure(n: int, speedup: float, seconds: float) -> dict:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    q: mp.Queue = mp.Queue()
    p = mp.Process(target=sink, args=(port, seconds, q), daemon=True)
    p.start()
    time.sleep(0.3)
    res = asyncio.run(run_fleet(n, speedup, seconds, port))
    rates = q.get(timeout=30)
    p.join(5)
    per = list(rates.values()) or [0.0]
    res["telemetry_msgs_per_vehicle_s"] = {"min": min(per), "mean": sum(per) / len(per)}
    res["vehicles_heard"] = len(rates)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="10,25,50,75,100")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--json")
    a = ap.parse_args()
    results = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count()}}
    fleet = []
    for n in (int(c) for c in a.counts.split(",")):
        r = measure(n, 1.0, a.seconds)
        fleet.append(r)
        tel = r["telemetry_msgs_per_vehicle_s"]
        print(
            f"{n:4d} vehicles at 1x: rtf {r['rtf']:.3f}, cpu {r['cpu_share'] * 100:5.1f} %, "
            f"lag dropped {r['lag_dropped_s']:.2f} s, flying {r['flying']}/{n}, "
            f"telemetry/vehicle min {tel['min']:.1f} mean {tel['mean']:.1f} msg/s, "
            f"{r['vehicles_heard']} heard",
            flush=True,
        )
    results["fleet_at_1x"] = fleet
    ok = [r["vehicles"] for r in fleet if r["rtf"] >= 0.98 and r["lag_dropped_s"] == 0]
    results["max_vehicles_at_1x"] = max(ok) if ok else 0
    one = measure(1, 1000.0, a.seconds)
    results["one_vehicle_max"] = one
    print(f"one vehicle, full telemetry, as fast as possible: rtf {one['rtf']:.1f}", flush=True)
    print(f"largest fleet at 1x: {results['max_vehicles_at_1x']} vehicles", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
