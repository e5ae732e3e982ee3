"""The GCS's analysis of a stored inspection flight, run again: old code against new, same run.

``gcs bench inspection --conditions --out DIR`` leaves each condition's flight in
``DIR/<condition>`` (the store with its capture rows, the images, the emulator's truth). This
script analyses those images again, as the service does (``analyse_image`` per image, then
``inspect_mission`` with the mission's as-built layout), and prints per condition the time
per image (CPU of the analysing thread: median of ``analyse_image`` + the mission's analysis
per image, the bench's definition) and the accuracy figures of the bench (recall, precision,
module id correct, median / p95 error, rejected candidates).

The stored flight is only read: each condition's ``data/`` (the analysis writes each image's
panel mask beside it, SQLite its journal beside the store) and truth are copied to a temporary
directory, which both codes analyse.

With ``--old ROOT`` (a checkout of the code to compare with, e.g. ``git worktree add`` or
``git archive`` of the base commit) the two are run alternately in child processes, ``--rounds``
times each, so both see the same machine load; it prints both and the new / old ratio of the
time per image and of the mission's part, and whether the findings are the same (kind,
position to 1e-7 deg, module) and how far the registration shifts differ.

The analysis writes each image's panel mask beside it (as the service does): run it on a
copy of the stored flight (``cp -r``); the store's absolute file paths are mapped into DIR.

    .venv/bin/python bench/bench_replay.py DIR [--conditions clean,both] [--old ROOT]
        [--rounds 2] [--limit N] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _child(code: Path, cond_dir: Path, limit: int | None) -> dict:
    """One analysis of one condition's flight with the code under ``code`` (in this process)."""
    sys.path.insert(0, str(code))
    from gcs.bench.conditions import module_score
    from gcs.payload import pipeline
    from gcs.payload.findings import evaluate
    from gcs.payload.layout_store import load_layout
    from gcs.payload.pipeline import analyse_image, cameras_of, inspect_mission
    from gcs.store import Store

    if not Path(pipeline.__file__).resolve().is_relative_to(code.resolve()):
        raise SystemExit(f"gcs was imported from {pipeline.__file__}, not from {code}")

    store = Store.open(cond_dir / "data")
    mission = store.list_missions()[0]["id"] if hasattr(store, "list_missions") else 1
    rows = [{**r, "file_path": _moved(r["file_path"], cond_dir / "data")}
            for r in store.list_captures(mission)
            if r["state"] == "downloaded" and r.get("analysis")]  # fmt: skip
    if limit:
        rows = rows[:limit]
    cams = cameras_of(rows)
    layout = load_layout(store, mission)
    truth = json.loads((cond_dir / "truth.geojson").read_text())
    cpu, fresh = [], []
    for r in rows:
        c0 = time.thread_time()
        out = analyse_image(r["file_path"], r, cams.get(r["system"]))
        cpu.append((time.thread_time() - c0) * 1e3)
        fresh.append({**r, **out})
    res = inspect_mission(fresh, {}, None, layout)
    found = res["findings"]
    score = evaluate(found, truth, tolerance_m=1.0)
    mods = module_score(found, truth, tolerance_m=1.0)
    scr = res["screening"] or {}
    return {
        "images": len(rows),
        "analysis_cpu_ms": round(statistics.median(cpu), 3),
        "mission_cpu_ms": round(res["mission_cpu_ms"], 3),
        "registration_cpu_ms": round(res["registration_cpu_ms"], 3),
        "time_per_image_ms": round(statistics.median(cpu) + res["mission_cpu_ms"], 3),
        "detect_ms": round(statistics.median(
            f["analysis"]["timing_ms"]["detect"] for f in fresh), 3),
        "recall": round(score["recall"], 4), "precision": round(score["precision"], 4),
        "module_id_correct": mods["correct_share"],
        "median_error_m": score["error_m"]["median"], "p95_error_m": score["error_m"]["p95"],
        "rejected": [scr.get("off_module"), scr.get("inconsistent"), scr.get("one_sided")],
        "findings": [[f["kind"], round(f["lat"], 7), round(f["lon"], 7),
                      (f.get("detail") or {}).get("module")] for f in found],
        "detections": sum(len(f["analysis"]["detections"]) for f in fresh),
        "shifts": {str(k): [round(v.dx_m, 4), round(v.dy_m, 4)]
                   for k, v in sorted(res["registrations"].items())},
    }  # fmt: skip


def _moved(path: str, data: Path) -> str:
    """A capture's image in the copy ``data`` of the store's directory (its ``captures/...``)."""
    parts = Path(path).parts
    return str(data.joinpath(*parts[parts.index("captures") :])) if "captures" in parts else path


def _copy(cond_dir: Path, tmp: Path) -> Path:
    """The condition's store, images and truth copied under ``tmp``: what the analysis reads."""
    shutil.copytree(cond_dir / "data", tmp / "data")
    shutil.copy2(cond_dir / "truth.geojson", tmp / "truth.geojson")
    return tmp


def _run(code: Path, cond_dir: Path, limit: int | None) -> dict:
    cmd = [sys.executable, __file__, "--child", str(code), str(cond_dir)]
    if limit:
        cmd += ["--limit", str(limit)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if out.returncode:
        raise SystemExit(f"{code} on {cond_dir}: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


SHOWN = ("images", "analysis_cpu_ms", "detect_ms", "registration_cpu_ms", "mission_cpu_ms",
         "time_per_image_ms", "recall", "precision", "module_id_correct", "median_error_m",
         "p95_error_m", "rejected", "detections")  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="gcs bench inspection --conditions --out DIR")
    ap.add_argument("--conditions", default="clean,gps_bias,clutter,both")
    ap.add_argument("--old", type=Path, help="root of the code to compare with")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--limit", type=int, help="first N images only")
    ap.add_argument("--json")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(_child(args.child, args.dir, args.limit), default=str))
        return 0
    codes = {"new": ROOT, **({"old": args.old.resolve()} if args.old else {})}
    figs: dict = {}
    for cond in [c.strip() for c in args.conditions.split(",") if c.strip()]:
        runs: dict[str, list[dict]] = {k: [] for k in codes}
        with tempfile.TemporaryDirectory(prefix="bench-replay-") as tmp:
            copy = _copy(args.dir / cond, Path(tmp))
            for _ in range(args.rounds):
                for name, code in codes.items():  # alternately: the same load for both
                    runs[name].append(_run(code, copy, args.limit))
        figs[cond] = {}
        for name, rs in runs.items():
            f = dict(rs[0])
            for k in ("analysis_cpu_ms", "mission_cpu_ms", "registration_cpu_ms",
                      "time_per_image_ms", "detect_ms"):  # fmt: skip
                f[k] = round(statistics.median(r[k] for r in rs), 3)
            figs[cond][name] = f
        print(f"## {cond}")
        for k in SHOWN:
            print(f"  {k:22s} " + "  ".join(f"{n}: {figs[cond][n][k]}" for n in codes))
        if "old" in codes:
            new, old = figs[cond]["new"], figs[cond]["old"]
            ratio = new["time_per_image_ms"] / old["time_per_image_ms"]
            figs[cond]["ratio"] = round(ratio, 3)
            mission = new["mission_cpu_ms"] / old["mission_cpu_ms"]
            figs[cond]["mission_ratio"] = round(mission, 3)
            same = new["findings"] == old["findings"]
            dshift = max((abs(a - b) for k, v in new["shifts"].items()
                          for a, b in zip(v, old["shifts"].get(k, v), strict=True)),
                         default=0.0)  # fmt: skip
            print(
                f"  time per image new / old: {ratio:.3f} (the mission's part: {mission:.3f}); "
                f"same findings: {same}; "
                f"registration shifts differ by <= {dshift:.4f} m"
            )
    if args.json:
        Path(args.json).write_text(json.dumps(figs, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
