"""``gcs bench operations`` (planning part): the 7 bundled plants flown in sorties.

3 UAVs, camera lanes (Boson 640 at 30 m, overlap 0.3/0.6), a vehicle of 25 min endurance, 20 %
reserve and 700 mission items (issue 11). Per plant and pattern: sorties per UAV, makespan,
makespan / its proven lower bound (and / the bound
for any sorties along this route), whether every sortie keeps to its limits, items per sortie,
the worst region's coverage, the worst sortie's kinematic flight time (trapezoidal legs, stops
and slow-downs at turns: gcs.planning.turns.route_time, the emulator's own estimate) over its
planned duration; then spiral items against back-and-forth items.
Targets: every plant flyable; makespan <= 1.15 x lower bound; spiral items <= 1.3 x
back-and-forth items at the same coverage. Printed figures, no asserts."""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from gcs.errors import PlanningError
from gcs.mission.scenario_io import list_plants, plant_scenario
from gcs.planning.breakdown import TERMS
from gcs.planning.planner import plan
from gcs.planning.sorties import within_limits
from gcs.planning.turns import route_time
from gcs.planning.vehicle import VehicleProfile

PROFILE = VehicleProfile(endurance_min=25.0, reserve=0.2, max_items=700)
COLUMNS = (
    "plant", "name", "pattern", "assigner", "flyable", "sorties", "makespan_s", "lower_bound_s",
    "ratio", "route_bound_s", "route_ratio", "within_limits", "items_max", "items_total",
    "min_coverage", "flown_ratio", "transit_share", "path_over_area", "plan_ms", "visit_order",
    *TERMS, "error",
)  # fmt: skip


def plan_row(info, pattern: str, assigner: str, profile: VehicleProfile, uavs: int) -> dict:
    sc = plant_scenario(
        info.index, n_uavs=uavs, camera="boson640", altitude=30.0, overlap=(0.3, 0.6),
        options={"pattern": pattern, "assigner": assigner, "spiral_finish": "core"},
    )  # fmt: skip
    sc = replace(sc, vehicle=profile)
    row = {"plant": info.index, "name": info.name, "pattern": pattern, "assigner": assigner}
    t0 = time.perf_counter()
    try:
        p = plan(sc)
    except PlanningError as exc:
        return {**row, "flyable": False, "error": str(exc)}
    sorties = [s for u in p.uavs for s in u.sorties]
    kinematic = [
        (profile.overhead_s + route_time([u.start, *s.waypoints, u.start], profile.speed,
                                         profile.accel)) / s.duration_s
        for u in p.uavs for s in u.sorties if s.duration_s > 0
    ]  # fmt: skip
    items = [s.items for s in sorties]
    transit = sum(s.transit_out + s.transit_back for s in sorties)
    flown = sum(s.length for s in sorties)
    return {
        **row,
        "flyable": True,
        "sorties": [len(u.sorties) for u in p.uavs],
        "makespan_s": p.makespan_s,
        "lower_bound_s": p.makespan_lower_bound_s,
        "ratio": p.makespan_s / p.makespan_lower_bound_s,
        "route_bound_s": p.info["makespan_route_bound_s"],
        "route_ratio": p.makespan_s / p.info["makespan_route_bound_s"],
        "within_limits": all(within_limits(s, profile) for s in sorties),
        "items_max": max(items),
        "items_total": sum(items),
        "min_coverage": min(p.coverage.values()),
        "flown_ratio": max(kinematic, default=1.0),
        # where the makespan goes beyond the area bound: legs to and from the launch point,
        # and coverage paths longer than area / lane
        "transit_share": transit / (transit + flown),
        "path_over_area": flown / p.info["coverage_lower_bound"],
        "plan_ms": (time.perf_counter() - t0) * 1e3,
        # the paper's visit order, or the sweep order the planner kept (gcs.planning.sweep)
        "visit_order": p.info.get("visit_order", "paper"),
        # fleet-seconds per kind (they add up to UAVs x makespan): gcs.planning.breakdown
        **{t: p.info["makespan_breakdown"][t] for t in TERMS},
        "error": "",
    }


def run(
    profile: VehicleProfile = PROFILE,
    uavs: int = 3,
    patterns=("spiral", "boustrophedon"),
    assigners=("exact", "binpat"),
    out: Path | None = None,
    progress: bool = True,
) -> dict:
    plants = list_plants()
    jobs = [(p, pat, a) for p in plants for pat in patterns for a in assigners]
    rows = [
        plan_row(info, pat, a, profile, uavs)
        for info, pat, a in tqdm(
            jobs, desc="operations", unit="plan", disable=not progress, file=sys.stderr
        )
    ]
    text = render(rows, profile, uavs)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        with (out / "operations.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS)
            w.writeheader()
            for r in rows:
                w.writerow({k: json.dumps(v) if isinstance(v, list) else v for k, v in r.items()})
        (out / "operations.md").write_text(text)
    return {"rows": rows, "text": text}


def render(rows, profile: VehicleProfile, uavs: int) -> str:
    lines = [
        f"# Operations: {uavs} UAVs, Boson 640 at 30 m (overlap 0.3/0.6), "
        f"{profile.endurance_min:g} min endurance, {profile.reserve:.0%} reserve, "
        f"{profile.max_items} items, {profile.swap_min:g} min swaps, {profile.speed:g} m/s",
        "",
        "makespan: until the last UAV has landed from its last sortie; LB: proven lower bound "
        "(gcs.planning.makespan); items: per sortie upload (ArduPilot, camera items included)",
        "",
        "| plant | pattern | assigner | sorties/UAV | makespan min | LB min | makespan/LB | "
        "route LB min | makespan/route LB | within limits | items max | items total | "
        "min cov % | flown/planned | plan ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        route = r.get("visit_order", "paper")
        pattern = r["pattern"] if route == "paper" else f"{r['pattern']} ({route})"
        head = f"| {r['plant']} {r['name'][:16]} | {pattern} | {r['assigner']} |"
        if not r["flyable"]:
            lines.append(f"{head} not flyable: {r['error']} | | | | | | | | | | |")
            continue
        lines.append(
            f"{head} {'/'.join(map(str, r['sorties']))} | {r['makespan_s'] / 60:.1f} | "
            f"{r['lower_bound_s'] / 60:.1f} | {r['ratio']:.3f} | "
            f"{r['route_bound_s'] / 60:.1f} | {r['route_ratio']:.3f} | "
            f"{'yes' if r['within_limits'] else 'NO'} | {r['items_max']} | {r['items_total']} | "
            f"{r['min_coverage'] * 100:.2f} | {r.get('flown_ratio', math.nan):.3f} | "
            f"{r['plan_ms']:.0f} |"
        )
    lines.append("")
    ok = [r for r in rows if r["flyable"]]
    lines.append(f"- flyable: {len(ok)} of {len(rows)} plans")
    for a in sorted({r["assigner"] for r in ok}):
        sel = [r for r in ok if r["assigner"] == a]
        worst = max(sel, key=lambda r: r["ratio"])
        lines.append(
            f"- {a}: makespan / LB worst {worst['ratio']:.3f} ({worst['name']}, "
            f"{worst['pattern']}), plans <= 1.15: {sum(r['ratio'] <= 1.15 for r in sel)} of "
            f"{len(sel)}; every sortie within limits: {all(r['within_limits'] for r in sel)}"
        )
        fw = max(sel, key=lambda r: r.get("flown_ratio", 0.0))
        lines.append(
            f"- {a}: kinematic flight time / planned duration, worst sortie "
            f"{fw.get('flown_ratio', math.nan):.3f} ({fw['name']}, {fw['pattern']})"
        )
        rw = max(sel, key=lambda r: r["route_ratio"])
        lines.append(
            f"- {a}: makespan / route LB (any sorties along this route) worst "
            f"{rw['route_ratio']:.3f} ({rw['name']}, {rw['pattern']}), <= 1.15: "
            f"{sum(r['route_ratio'] <= 1.15 for r in sel)} of {len(sel)}"
        )
    by = {(r["plant"], r["pattern"], r["assigner"]): r for r in ok}
    lines += ["", *per_plant(by, ok), "", *time_breakdown(ok, uavs), ""]
    for a in sorted({r["assigner"] for r in ok}):
        ratios = []
        for p in sorted({r["plant"] for r in ok}):
            sp, bf = by.get((p, "spiral", a)), by.get((p, "boustrophedon", a))
            if sp and bf:
                ratios.append((sp["items_total"] / bf["items_total"], sp, bf))
        if ratios:
            worst = max(ratios, key=lambda t: t[0])
            lines.append(
                f"- {a}: spiral items / back-and-forth items: worst {worst[0]:.2f} "
                f"({worst[1]['name']}: {worst[1]['items_total']} vs {worst[2]['items_total']}, "
                f"min coverage {worst[1]['min_coverage'] * 100:.2f} vs "
                f"{worst[2]['min_coverage'] * 100:.2f} %), <= 1.3 on "
                f"{sum(t[0] <= 1.3 for t in ratios)} of {len(ratios)} plants"
            )
    return "\n".join(lines) + "\n"


def per_plant(by: dict, ok: list) -> list[str]:
    """Per plant and assigner: spiral items / back-and-forth items, makespan / LB and makespan
    / route LB of both patterns, and the share of sortie transit in the distance flown."""
    out = [
        "| plant | assigner | items spiral / b&f | ratio | makespan/LB sp, b&f | "
        "makespan/route LB sp, b&f | transit share sp, b&f | path / (A/l) sp, b&f |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in sorted({r["plant"] for r in ok}):
        for a in sorted({r["assigner"] for r in ok}):
            sp, bf = by.get((p, "spiral", a)), by.get((p, "boustrophedon", a))
            if not (sp and bf):
                continue
            out.append(
                f"| {p} {sp['name'][:16]} | {a} | {sp['items_total']} / {bf['items_total']} | "
                f"{sp['items_total'] / bf['items_total']:.2f} | "
                f"{sp['ratio']:.3f}, {bf['ratio']:.3f} | "
                f"{sp['route_ratio']:.3f}, {bf['route_ratio']:.3f} | "
                f"{sp['transit_share']:.2f}, {bf['transit_share']:.2f} | "
                f"{sp['path_over_area']:.2f}, {bf['path_over_area']:.2f} |"
            )
    return out


_SHORT = {
    "coverage_s": "coverage", "route_transit_s": "between regions", "out_back_s": "out/back",
    "turns_s": "turns", "climb_land_s": "climb/land", "swaps_s": "swaps", "idle_s": "idle",
}  # fmt: skip


def time_breakdown(ok: list, uavs: int) -> list[str]:
    """Per plan: where the UAVs' time goes (gcs.planning.breakdown), in % of UAVs x makespan,
    and what the lower bound leaves unexplained (1 - LB / makespan)."""
    out = [
        "where the time goes, % of UAVs x makespan (coverage at cruise, transit between "
        "regions, out/back legs, turns and stops, climb/land, swaps, idle); gap = 1 - LB / "
        "makespan",
        "",
        "| plant | pattern | assigner | " + " | ".join(_SHORT[t] for t in TERMS) + " | gap |",
        "|---|---|---|" + "---|" * (len(TERMS) + 1),
    ]
    for r in ok:
        if "coverage_s" not in r:
            continue
        fleet = uavs * r["makespan_s"]
        cells = " | ".join(f"{100 * r[t] / fleet:.1f}" for t in TERMS)
        out.append(
            f"| {r['plant']} {r['name'][:16]} | {r['pattern']} | {r['assigner']} | {cells} | "
            f"{100 * (1 - 1 / r['ratio']):.1f} |"
        )
    return out
