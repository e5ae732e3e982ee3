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

The emulated flights differ from run to run (wall-clock scheduling of the vehicles, the
downloads), so one seed is not one set of images. ``repeat`` flies every condition that many
times (``out/run<k>/<condition>``) and adds the spread of each figure per condition (min /
median / max, mean and sd, :func:`spread`; ``spread.json``, ``spread.csv``). ``replay``
(:func:`replay_conditions`, ``--replay DIR``) scores stored flights again with the current
code instead of flying (:mod:`gcs.bench.replay`: on a copy, the stored flight is only read).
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


SPREAD = ("recall", "precision", "module_id_correct", "median_error_m", "p95_error_m",
          "time_per_image_ms", "findings")  # fmt: skip


def spread(runs: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per figure of :data:`SPREAD`: ``{"n", "min", "median", "max", "mean", "sd", "values"}``
    over the runs that have it (sd 0 for one run; None values are left out)."""
    import statistics

    out = {}
    for key in SPREAD:
        vals = [float(r[key]) for r in runs if r.get(key) is not None]
        if not vals:
            out[key] = {"n": 0, "min": None, "median": None, "max": None, "mean": None,
                        "sd": None, "values": []}  # fmt: skip
            continue
        out[key] = {
            "n": len(vals), "min": min(vals), "median": statistics.median(vals),
            "max": max(vals), "mean": statistics.fmean(vals),
            "sd": statistics.stdev(vals) if len(vals) > 1 else 0.0, "values": vals,
        }  # fmt: skip
    return out


def spread_text(spreads: Mapping[str, Mapping[str, Any]]) -> str:
    """The spread table: per figure and condition ``min / median / max (mean ± sd)``."""
    names = list(spreads)
    n = max((s[k]["n"] for s in spreads.values() for k in s), default=0)
    lines = [f"Spread over {n} flights per condition: min / median / max (mean ± sd)", "",
             "| figure | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]  # fmt: skip
    for key in SPREAD:
        cells = []
        for name in names:
            s = spreads[name][key]
            cells.append("n/a" if not s["n"] else f"{s['min']:.3f} / {s['median']:.3f} / "
                         f"{s['max']:.3f} ({s['mean']:.3f} ± {s['sd']:.3f})")  # fmt: skip
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _cell(fig: Mapping[str, Any], key: str) -> str:
    if key == "rejected":
        r = fig.get("rejected") or {}
        one = f" ({r['one_sided']} one-sided)" if r.get("one_sided") else ""
        return f"{r.get('off_module', 0)} / {r.get('inconsistent', 0)}{one}"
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


def _save(out: Path, figs: Mapping[str, Mapping[str, Any]]) -> None:
    (out / "conditions.json").write_text(json.dumps(figs, indent=1, default=str))
    with (out / "conditions.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["figure", *figs])
        for label, key in COLUMNS:
            w.writerow([label, *(_cell(f, key) for f in figs.values())])


def _one_run(cfg: Any, names: Sequence[str], out: Path) -> dict[str, Any]:
    from gcs.bench.inspection import run

    figs = {}
    for name in names:
        fig = run(replace(cfg, out=out / name, **CONDITIONS[name]))
        fig.pop("text", None)
        figs[name] = fig
    _save(out, figs)
    return figs


def _result(runs: list[dict[str, Any]], cfg: Any, out: Path | None, label: str) -> dict[str, Any]:
    """The figures of every run, the table of the first, and with several runs the spread
    (``spread.json``, ``spread.csv`` in ``out`` when given)."""
    figs = runs[0]
    body = text(figs, cfg)
    res: dict[str, Any] = {
        "conditions": figs,
        "runs": runs,
        "complete": all(f["complete"] for r in runs for f in r.values()),
    }
    if len(runs) > 1:
        spreads = {n: spread([r[n] for r in runs]) for n in figs}
        body = f"{label} 1 of {len(runs)}:\n{body}\n{spread_text(spreads)}"
        res["spread"] = spreads
    res["text"] = body
    if out is None or len(runs) == 1:
        return res
    (out / "spread.json").write_text(json.dumps({"runs": runs, "spread": res["spread"]},
                                                indent=1, default=str))  # fmt: skip
    with (out / "spread.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["condition", "figure", "n", "min", "median", "max", "mean", "sd"])
        for n, sp in res["spread"].items():
            for key, v in sp.items():
                w.writerow([n, key, *(v[k] for k in ("n", "min", "median", "max", "mean", "sd"))])
    return res


def run_conditions(cfg: Any, names: Sequence[str] | None = None, repeat: int = 1) -> dict[str, Any]:
    """Fly the bench once per condition (``cfg.out / name``), or ``repeat`` times each
    (``cfg.out / run<k> / name``); the figures (``conditions``: the first run's, ``runs``:
    all), ``spread`` (several runs) and ``text``."""
    from gcs.errors import PlanningError

    if repeat < 1:
        raise PlanningError(f"--repeat must be >= 1, got {repeat}", "--repeat")
    names = list(names or CONDITIONS)
    out = Path(cfg.out)
    if repeat == 1:
        return _result([_one_run(cfg, names, out)], cfg, out, "Flight")
    out.mkdir(parents=True, exist_ok=True)
    runs = [_one_run(cfg, names, out / f"run{k + 1}") for k in range(repeat)]
    return _result(runs, cfg, out, "Flight")


def replay_conditions(
    cfg: Any, root: Path, names: Sequence[str] | None = None, out: Path | None = None
) -> dict[str, Any]:
    """Score the stored flights under ``root`` (one run, or ``run<k>`` directories; the
    conditions ``names``, else those stored) again with the current code
    (:func:`gcs.bench.replay.score_flight`); the result of
    :func:`run_conditions`. Its files go to ``out`` when given and outside ``root`` (the
    stored flights are only read), else nowhere."""
    from gcs.bench.replay import flights_in, score_flight

    root = Path(root)
    dirs, names = flights_in(root, names, list(CONDITIONS))
    runs = [{n: score_flight(d / n) for n in names} for d in dirs]
    if out is not None and Path(out).resolve().is_relative_to(root.resolve()):
        out = None
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        _save(Path(out), runs[0])
    # the header names the flights' settings as stored, not the command line's
    first = next(iter(runs[0].values()))
    shown = replace(cfg, **{k: first[k] for k in ("uavs", "speedup", "seed")
                            if first.get(k) is not None})  # fmt: skip
    shown = replace(shown, defects=first["defects"])
    return _result(runs, shown, Path(out) if out is not None else None, "Replay")
