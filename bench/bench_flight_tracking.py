"""The paper's simulation (PAPER_NOTES §3.4, Figs. 6-7): 3 UAVs cover a 4-zone PV plant.

100 x 100 m plant of 2 x 2 blocks (50 m), one ~35 x 35 m zone per block, 3 UAVs starting
within 2 m of each other south of the plant, altitudes 20/25/30 m, lane l = 4 m, cruise
v = 2 m/s. Wind: drone0 "medium", drone1 none, drone2 "strong"; the paper's spiral run
doubles drone0/drone2's amplitudes (reported as an extra scenario, "spiral x2 wind").
Paths come from ``gcs.planning.plan`` (Christofides order, spiral / boustrophedon, BINPAT
split) when it is importable, else from a simple built-in geometry. Each UAV flies
Algorithm 1 (heading saturation, time stamps at v, Eq. 5 reference model) from its start.

Reports, per UAV, controller and pattern: RMS and max of ||x - x_d|| (tracking of the
reference model output) and of the cross-track distance to the saturated polyline (how far
the flown path strays from the planned one). Writes PNG plots of desired vs flown paths and a
JSON of the figures into --out.

    .venv/bin/python bench/bench_flight_tracking.py --out bench_out/flight_tracking
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle BLAS workers spin on a shared box
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import itertools

from sim_vehicle.core import WIND_PRESETS, ASMCGains, Fleet, PIDGains, TrajectoryFollower

LANE, SPEED, ALTS = 4.0, 2.0, (20.0, 25.0, 30.0)
STARTS = ((49.2, -9.0), (50.0, -10.2), (50.8, -9.0))  # pairwise < 2 m
ZONE = 35.0
CENTRES = ((25.0, 25.0), (75.0, 25.0), (25.0, 75.0), (75.0, 75.0))


def zones():
    h = ZONE / 2
    return [
        ((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h))
        for cx, cy in CENTRES
    ]


# ----------------------------------------------------------------- paths
def plan_paths(pattern: str):
    """Per-UAV 2-D waypoint lists; ``gcs.planning.plan`` if available, else built-in."""
    try:
        from gcs.planning.planner import plan
        from gcs.planning.types import UAV, PlanOptions, Region, Scenario
    except ImportError:
        return builtin_paths(pattern), "built-in geometry"
    scenario = Scenario(
        lane_width=LANE,
        uavs=tuple(UAV(f"drone{k}", s) for k, s in enumerate(STARTS)),
        regions=tuple(Region(f"zone{k}", z) for k, z in enumerate(zones())),
        options=PlanOptions(pattern="spiral" if pattern == "spiral" else "boustrophedon"),
    )
    p = plan(scenario)
    return [list(u.waypoints) for u in p.uavs], f"gcs.planning.plan ({p.assigner})"


def _spiral(z, start):
    (x0, y0), _, (x1, _y1), _ = z
    side = x1 - x0
    pts, prev = [], 0.0
    for i in range(1, int(side / 2 // LANE) + 1):
        d = (i - 0.5) * LANE
        pts += [(prev, d), (side - d, d), (side - d, side - d), (d, side - d)]
        prev = d
    return [(x0 + x, y0 + y) for x, y in pts]


def _bnf(z, start):
    (x0, y0), _, (x1, y1), _ = z
    n = math.ceil((y1 - y0) / LANE)
    s = (y1 - y0) / n
    pts = []
    for i in range(n):
        y = y0 + (i + 0.5) * s
        pts += [(x0, y), (x1, y)] if i % 2 == 0 else [(x1, y), (x0, y)]
    if math.dist(start, pts[-1]) < math.dist(start, pts[0]):
        pts.reverse()
    return pts


def builtin_paths(pattern: str):
    """Nearest-neighbour zone order, one path per zone, route split in equal thirds."""
    make = _spiral if pattern == "spiral" else _bnf
    here = tuple(np.mean(STARTS, axis=0))
    todo, route = list(zones()), []
    while todo:
        z = min(todo, key=lambda z: math.dist(here, np.mean(z, axis=0)))
        todo.remove(z)
        route += make(z, here)
        here = route[-1]
    route = np.array(route)
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
    cuts = [0.0, cum[-1] / 3, 2 * cum[-1] / 3, cum[-1]]
    out = []
    for a, b in itertools.pairwise(cuts):
        inner = [tuple(p) for p, c in zip(route, cum, strict=True) if a < c < b]
        pa = tuple(np.interp(a, cum, route[:, k]) for k in range(2))
        pb = tuple(np.interp(b, cum, route[:, k]) for k in range(2))
        out.append([pa, *inner, pb])
    return out


# ----------------------------------------------------------------- flight
def fly(shares, controller, winds, seed, max_tilt=None):
    gains = None
    if max_tilt is not None:
        gains = (ASMCGains if controller == "asmc" else PIDGains)(max_tilt=max_tilt)
    fleet = Fleet(3, controller=controller, wind=winds, seed=seed, gains=gains)
    tfs = []
    for k in range(3):
        start = (*STARTS[k], ALTS[k])
        fleet.reset(k, start, yaw=0.0)
        wps = [start] + [(x, y, ALTS[k]) for x, y in shares[k]]
        tf = TrajectoryFollower(wps, SPEED, t0=0.0, initial_yaw=0.0)
        fleet.follow(k, tf)
        tfs.append(tf)
    t_stop = max(tf.t_end for tf in tfs) + 5.0
    every = 5  # record at 100 Hz
    n = int(t_stop / fleet.dt) // every
    pos = np.empty((3, n, 3))
    des = np.empty((3, n, 3))
    for s in range(n):
        fleet.step(every)
        t = fleet.t
        for k in range(3):
            pos[k, s] = fleet.position(k)
            des[k, s] = tfs[k].components_at(t)[0:3]
    times = (np.arange(n) + 1) * every * fleet.dt
    out = []
    for k in range(3):
        live = times <= tfs[k].t_end + 5.0
        e = np.linalg.norm(pos[k, live] - des[k, live], axis=1)
        ct = tfs[k].cross_track(pos[k, live])
        out.append(
            {
                "rms": float(np.sqrt(np.mean(e**2))),
                "max": float(e.max()),
                "ct_rms": float(np.sqrt(np.mean(ct**2))),
                "ct_max": float(ct.max()),
                "length": float(tfs[k].line.length),
                "dropped": len(tfs[k].dropped),
                "duration": float(tfs[k].t_end),
                "mah": fleet.battery(k).consumed_mah,
            }
        )
    return out, pos, des, tfs


def plot(path, title, pos, des, tfs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    for z in zones():
        zz = np.array([*z, z[0]])
        ax.plot(zz[:, 0], zz[:, 1], color="0.8", lw=1)
    colours = ("tab:blue", "tab:green", "tab:red")
    for k in range(3):
        w = tfs[k].waypoints
        ax.plot(w[:, 0], w[:, 1], ":", color=colours[k], lw=0.8, alpha=0.7)
        ax.plot(des[k, :, 0], des[k, :, 1], "--", color="k", lw=0.7)
        ax.plot(pos[k, :, 0], pos[k, :, 1], color=colours[k], lw=1.2, label=f"drone{k}")
    ax.plot([], [], "--", color="k", lw=0.7, label="desired x_d")
    ax.plot([], [], ":", color="0.3", lw=0.8, label="waypoints")
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.2))
    t = (np.arange(pos.shape[1]) + 1) * 0.01
    for k in range(3):
        ax.plot(
            t, np.linalg.norm(pos[k] - des[k], axis=1), color=colours[k], lw=0.8, label=f"drone{k}"
        )
    ax.set_xlabel("t (s)")
    ax.set_ylabel("||x - x_d|| (m)")
    ax.set_title(f"{title}: position error")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path.with_name(path.stem + "_error.png"), dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench_out/flight_tracking"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--max-tilt", type=float, help="tilt limit (rad) of both controllers")
    ap.add_argument("--only", help="run only scenarios whose label contains this")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    med, strong = WIND_PRESETS["medium"], WIND_PRESETS["strong"]
    scenarios = [
        ("back-and-forth", "bnf", [med, "none", strong]),
        ("spiral", "spiral", [med, "none", strong]),
        ("spiral x2 wind", "spiral", [med.scaled(2.0), "none", strong.scaled(2.0)]),
    ]
    wind_names = {
        "back-and-forth": ("medium", "none", "strong"),
        "spiral": ("medium", "none", "strong"),
        "spiral x2 wind": ("2x medium", "none", "2x strong"),
    }
    results, sources = [], {}
    if args.only:
        scenarios = [s for s in scenarios if args.only in s[0]]
    for label, pattern, winds in scenarios:
        shares, src = plan_paths(pattern)
        sources[pattern] = src
        for controller in ("asmc", "pid"):
            t = time.perf_counter()
            per_uav, pos, des, tfs = fly(shares, controller, winds, args.seed, args.max_tilt)
            wall = time.perf_counter() - t
            for k, r in enumerate(per_uav):
                results.append(
                    {
                        "scenario": label,
                        "controller": controller,
                        "uav": k,
                        "wind": wind_names[label][k],
                        **r,
                    }
                )
            if not args.no_plots:
                name = f"{label.replace(' ', '_')}_{controller}.png"
                plot(args.out / name, f"{label}, {controller.upper()}", pos, des, tfs)
            print(f"flew {label:15} {controller:4}: {wall:5.1f} s wall", flush=True)

    print(f"\npaths: {sources}; l = {LANE} m, v = {SPEED} m/s, seed {args.seed}")
    hdr = (
        f"{'scenario':15} {'ctrl':4} {'uav':6} {'wind':10} {'len m':>6} {'RMS':>6} "
        f"{'max':>6} {'ct RMS':>7} {'ct max':>7} {'drop':>4} {'mAh':>5}"
    )
    print(hdr)
    for r in results:
        print(
            f"{r['scenario']:15} {r['controller']:4} drone{r['uav']} {r['wind']:10} "
            f"{r['length']:6.0f} {r['rms']:6.3f} {r['max']:6.3f} {r['ct_rms']:7.3f} "
            f"{r['ct_max']:7.3f} {r['dropped']:4d} {r['mah']:5.0f}"
        )
    print("\nratio ASMC / PID RMS per UAV:")
    for label, _, _ in scenarios:
        ratios = []
        for k in range(3):
            a = next(
                r
                for r in results
                if (r["scenario"], r["controller"], r["uav"]) == (label, "asmc", k)
            )
            p = next(
                r
                for r in results
                if (r["scenario"], r["controller"], r["uav"]) == (label, "pid", k)
            )
            ratios.append(a["rms"] / p["rms"])
        print(f"  {label:15} " + "  ".join(f"drone{k} {v:.2f}" for k, v in enumerate(ratios)))
    (args.out / "tracking.json").write_text(
        json.dumps({"paths": sources, "rows": results}, indent=1)
    )
    print(f"\nplots and tracking.json in {args.out}")


if __name__ == "__main__":
    main()
