"""Speed of the flight core (sim_vehicle.core): real-time factor and vehicles at 1x.

Physics and control at 500 Hz (dt = 2 ms). Measures
  1. one vehicle: real-time factor (sim seconds per wall second) for each controller, with and
     without wind, hovering and flying a mission through a TrajectoryFollower;
  2. many vehicles: wall time per step of the numpy batch ("vector") and of a loop of scalar
     vehicles, and the largest fleet that still runs at >= 1x.
Core only: no MAVLink, no telemetry encoding (the adapter adds those).

    .venv/bin/python bench/bench_flight_speed.py [--seconds 20] [--json out.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

# one BLAS thread: idle OpenBLAS workers spin and would be charged to this process's CPU time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_vehicle.core import Fleet, TrajectoryFollower
from sim_vehicle.core.compiled import AVAILABLE as COMPILED


def _fleet(n, controller, wind, backend, mission):
    fleet = Fleet(n, controller=controller, wind=wind, seed=0, backend=backend)
    for i in range(n):
        x, y, z = 30.0 * (i % 40), 30.0 * (i // 40), 20.0
        fleet.reset(i, (x, y, z))
        if mission:  # a 20 m square at 2 m/s (40 s), then hold
            path = [(x, y, z), (x + 20, y, z), (x + 20, y + 20, z), (x, y + 20, z), (x, y, z)]
            fleet.follow(i, TrajectoryFollower(path, 2.0))
    return fleet


def time_per_step(n, controller, wind, backend, mission, steps, repeats=3):
    """Best of ``repeats`` (wall s, CPU s) per physics step.

    CPU time of this process is reported beside wall time because the benchmark machine is
    shared: other processes steal wall time but not this process's CPU time.
    """
    fleet = _fleet(n, controller, wind, backend, mission)
    fleet.step(50)  # warm-up
    best_wall = best_cpu = math.inf
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        fleet.step(steps)
        best_wall = min(best_wall, (time.perf_counter() - w) / steps)
        best_cpu = min(best_cpu, (time.process_time() - c) / steps)
    return best_wall, best_cpu


def single_vehicle(seconds: float):
    steps = int(seconds / 0.002)
    rows = []
    for controller in ("asmc", "pid"):
        for wind in ("none", "strong"):
            for mission in (False, True):
                w, c = time_per_step(1, controller, wind, "scalar", mission, steps)
                rows.append(
                    {
                        "controller": controller,
                        "wind": wind,
                        "mission": mission,
                        "us_per_step": w * 1e6,
                        "rtf": 0.002 / w,
                        "cpu_us_per_step": c * 1e6,
                        "cpu_rtf": 0.002 / c,
                    }
                )
    return rows


def many_vehicles(seconds: float):
    """Wall time per physics step for growing fleets (ASMC, strong wind)."""
    rows = []
    plan = [("scalar", True, (1, 4, 8, 16))]
    plan += [("vector", False, (1, 10, 50, 100, 200, 500, 1000, 2000, 5000))]
    plan += [("vector", True, (1, 10, 50, 100, 200, 500, 1000))]  # ~0.9 MB per follower
    if COMPILED:  # the C loop (references set by the caller, as the emulator's runner does)
        plan += [("compiled", False, (1, 3, 10, 50, 100, 500, 1000, 5000))]
    for backend, mission, sizes in plan:
        for n in sizes:
            if backend == "scalar":
                steps = max(200, int(seconds / 0.002 / n))
            elif backend == "compiled":
                steps = max(500, int(seconds / 0.002 / max(1, n // 50)))
            else:
                steps = max(100, int(seconds / 0.002 / 20))
            w, c = time_per_step(n, "asmc", "strong", backend, mission, steps, repeats=2)
            rows.append(
                {
                    "backend": backend,
                    "mission": mission,
                    "n": n,
                    "us_per_step": w * 1e6,
                    "rtf": 0.002 / w,
                    "cpu_us_per_step": c * 1e6,
                    "cpu_rtf": 0.002 / c,
                }
            )
    return rows


def max_at_1x(rows, backend, mission):
    """Largest n with RTF >= 1 (CPU time per step <= dt), interpolated between measured sizes;
    extrapolated linearly from the two largest sizes when all of them run faster than 1x.
    Returns ``(n, extrapolated)``."""
    pts = sorted(
        (r["n"], r["cpu_us_per_step"])
        for r in rows
        if r["backend"] == backend and r["mission"] == mission
    )
    budget = 2000.0  # us per 2 ms step
    for (n0, w0), (n1, w1) in itertools.pairwise(pts):
        if w0 <= budget <= w1:
            return n0 + (n1 - n0) * (budget - w0) / (w1 - w0), False
    if len(pts) >= 2 and pts[-1][1] < budget:
        (n0, w0), (n1, w1) = pts[-2], pts[-1]
        slope = (w1 - w0) / (n1 - n0)
        return n1 + (budget - w1) / slope if slope > 0 else math.inf, True
    return (pts[0][0] if pts and pts[0][1] <= budget else 0), False


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="sim seconds per measurement")
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)

    print(f"python {platform.python_version()} on {platform.machine()}, dt = 2 ms (500 Hz)")
    single = single_vehicle(args.seconds)
    print("\n1 vehicle (scalar fast path)")
    print(f"{'controller':10} {'wind':7} {'mission':8} {'us/step':>8} {'RTF':>7} {'CPU RTF':>8}")
    for r in single:
        print(
            f"{r['controller']:10} {r['wind']:7} {r['mission']!s:8} "
            f"{r['us_per_step']:8.1f} {r['rtf']:6.0f}x {r['cpu_rtf']:7.0f}x"
        )
    many = many_vehicles(args.seconds)
    print("\nmany vehicles (ASMC, strong wind; mission = TrajectoryFollower attached)")
    print(
        f"{'backend':8} {'mission':8} {'n':>5} {'us/step':>9} {'RTF':>8} {'CPU RTF':>8} "
        f"{'us/vehicle-step':>16}"
    )
    for r in many:
        print(
            f"{r['backend']:8} {r['mission']!s:8} {r['n']:5d} {r['us_per_step']:9.1f} "
            f"{r['rtf']:7.2f}x {r['cpu_rtf']:7.2f}x {r['us_per_step'] / r['n']:16.2f}"
        )
    n1x = {
        "scalar_mission": max_at_1x(many, "scalar", True),
        "vector_hold": max_at_1x(many, "vector", False),
        "vector_mission": max_at_1x(many, "vector", True),
    }
    if COMPILED:
        n1x["compiled_hold"] = max_at_1x(many, "compiled", False)

    def fmt(key):
        n, extra = n1x[key]
        return f"~{n:.0f}" + (" (extrapolated)" if extra else "")

    print(
        f"\nvehicles at 1x (CPU time): vector batch {fmt('vector_hold')} with references set "
        f"by the caller, {fmt('vector_mission')} with followers pulled every step; scalar "
        f"loop {fmt('scalar_mission')}"
    )
    if COMPILED:
        print(f"compiled loop (sim_vehicle/core/_kernel.c): {fmt('compiled_hold')} at 1x")
    print(f"load average during the run: {os.getloadavg()}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"single": single, "many": many, "at_1x": n1x}, indent=1))


if __name__ == "__main__":
    main()
