"""``gcs bench inspection --conditions``: the same inspection under four conditions, side by side.

Same plant, seed and defects; the emulator's conditions change: ``clean`` (true positions, no
clutter), ``gps_bias`` (``--gps-bias 2``: a 2 m wandering bias, as a receiver without RTK),
``clutter`` (``--clutter``: sun glints, cloud shadows, warm ground) and ``both``. The GCS gets
the plant's as-built layout (the emulator's truth without its defects) in every condition.

Per condition: recall, precision, the share of matched findings that name the right module
(region, row, table, index), median and p95 position error, the clutter candidates rejected
(off a module, or inconsistent across the views) and the time per image: CPU time of the
GCS's analysing thread only (not the emulator, downloads, store): the image's own analysis
(read, footprint, panel mask, detection; median of 40 images run again after the flight)
plus the mission's analysis after the images (registration, merge, screening) per image.
Targets (GPS bias 2 m and clutter on, ``both``): recall
and precision >= 0.95, module id correct >= 0.95, median error <= 0.25 m, <= 25 ms per image.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from gcs.geo import LocalFrame

CONDITIONS = {
    "clean": {"gps_bias": None, "clutter": False},
    "gps_bias": {"gps_bias": 2.0, "clutter": False},
    "clutter": {"gps_bias": None, "clutter": True},
    "both": {"gps_bias": 2.0, "clutter": True},
}
TARGETS = {"recall": (">=", 0.95), "precision": (">=", 0.95), "module_id_correct": (">=", 0.95),
           "median_error_m": ("<=", 0.25), "time_per_image_ms": ("<=", 25.0)}  # fmt: skip
COLUMNS = (
    ("recall", "recall"), ("precision", "precision"), ("module id correct", "module_id_correct"),
    ("median error, m", "median_error_m"), ("p95 error, m", "p95_error_m"),
    ("clutter rejected (off module / inconsistent)", "rejected"),
    ("time per image, ms", "time_per_image_ms"), ("registration, ms/image", "registration_ms"),
    ("mission analysis, ms/image", "mission_cpu_ms"),
    ("median correction, m", "median_shift"), ("images", "images"),
    ("defects / findings / matched", "counts"),
)  # fmt: skip


def as_built(truth: Mapping[str, Any]) -> dict[str, Any]:
    """The as-built layout of the emulator's truth: its module polygons and identifiers only."""
    keep = ("role", "region", "row", "table", "index")
    feats = [
        {"type": "Feature", "geometry": f["geometry"],
         "properties": {k: f["properties"][k] for k in keep if k in f["properties"]}}
        for f in truth.get("features", []) if (f.get("properties") or {}).get("role") == "module"
    ]  # fmt: skip
    return {"type": "FeatureCollection", "features": feats}


def module_score(
    findings: Sequence[Mapping[str, Any]], truth: Mapping[str, Any], tolerance_m: float = 1.0
) -> dict[str, Any]:
    """Of the findings matched to a truth defect (closest pairs within ``tolerance_m``), the
    share whose ``module`` (``detail.module``) is the defect's module."""
    feats = truth.get("features", [])
    modules = {f["properties"]["index"]: f["properties"] for f in feats
               if f["properties"].get("role") == "module"}  # fmt: skip
    defects = [f for f in feats if f["properties"].get("role") == "defect"]
    if not defects or not findings:
        return {"checked": 0, "correct": 0, "correct_share": None}
    t_ll = [tuple(d["geometry"]["coordinates"][:2]) for d in defects]
    f_ll = [(float(f["lon"]), float(f["lat"])) for f in findings]
    frame = LocalFrame.around([p[0] for p in t_ll + f_ll], [p[1] for p in t_ll + f_ll])
    txy, fxy = frame.points_to_local(t_ll), frame.points_to_local(f_ll)
    pairs = sorted(
        (float(np.hypot(*(txy[i] - fxy[j]))), i, j)
        for i, near in enumerate(cKDTree(fxy).query_ball_point(txy, tolerance_m))
        for j in near
    )
    used_t, used_f, checked, correct = set(), set(), 0, 0
    for _, i, j in pairs:
        if i in used_t or j in used_f:
            continue
        used_t.add(i)
        used_f.add(j)
        want = modules.get(defects[i]["properties"]["module"], {})
        got = findings[j].get("module") or (findings[j].get("detail") or {}).get("module") or {}
        checked += 1
        correct += all(got.get(k) == want.get(k) for k in ("region", "row", "table", "index"))
    return {"checked": checked, "correct": correct,
            "correct_share": round(correct / checked, 4) if checked else None}  # fmt: skip


def _cell(fig: Mapping[str, Any], key: str) -> str:
    if key == "rejected":
        r = fig.get("rejected") or {}
        return f"{r.get('off_module', 0)} / {r.get('inconsistent', 0)}"
    if key == "counts":
        return f"{fig['defects']} / {fig['findings']} / {fig['matched']}"
    if key == "median_shift":
        v = (fig.get("registration") or {}).get("median_shift_m")
    else:
        v = fig.get(key)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def _met(fig: Mapping[str, Any]) -> list[str]:
    out = []
    for key, (op, limit) in TARGETS.items():
        v = fig.get(key)
        ok = v is not None and (v >= limit if op == ">=" else v <= limit)
        out.append(f"{key} {op} {limit:g}: {'ok' if ok else 'MISSED'} ({_cell(fig, key)})")
    return out


def text(figs: Mapping[str, Mapping[str, Any]], cfg: Any) -> str:
    names = list(figs)
    first = next(iter(figs.values()))
    lines = [
        f"# Inspection of {first['plant']} (regions {cfg.regions or 'all'}, {first['area_ha']} ha"
        f"), {cfg.uavs} UAVs, {cfg.defects} defects, seed {cfg.seed}, speed-up {cfg.speedup:g}",
        "",
        "| figure | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for label, key in COLUMNS:
        lines.append(f"| {label} | " + " | ".join(_cell(figs[n], key) for n in names) + " |")
    if "both" in figs:
        lines += ["", "Targets (GPS bias 2 m + clutter):", *[f"- {m}" for m in _met(figs["both"])]]
    return "\n".join(lines) + "\n"


def run_conditions(cfg: Any, names: Sequence[str] | None = None) -> dict[str, Any]:
    """Run the bench once per condition (``cfg.out / name``); the figures and ``text``."""
    from gcs.bench.inspection import run

    figs = {}
    for name in names or CONDITIONS:
        sub = replace(cfg, out=Path(cfg.out) / name, **CONDITIONS[name])
        fig = run(sub)
        fig.pop("text", None)
        figs[name] = fig
    out = Path(cfg.out)
    (out / "conditions.json").write_text(json.dumps(figs, indent=1, default=str))
    with (out / "conditions.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["figure", *figs])
        for label, key in COLUMNS:
            w.writerow([label, *(_cell(f, key) for f in figs.values())])
    return {"conditions": figs, "text": text(figs, cfg),
            "complete": all(f["complete"] for f in figs.values())}  # fmt: skip
