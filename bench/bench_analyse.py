"""CPU time of the per-image analysis (``gcs.payload.pipeline.analyse_image``) on the images
of a stored inspection flight: this checkout against an old one, same run, same images.

``gcs bench inspection --conditions --out DIR`` leaves each condition's flight in
``DIR/<condition>`` (store, images). The stored flight is only read: its images are linked
(or copied) into a scratch folder, since ``analyse_image`` writes the panel mask beside each
image, and the capture rows are read from a copy of the store. Each code base analyses the
same images in a child process (``--rounds`` times, alternately, so both see the same machine
load); printed per condition: the median CPU ms per image (``time.thread_time`` of the
analysing thread, the bench's definition) and of each step that ``timing_ms`` reports, the
new / old ratio, and whether every analysis is the same (detections, footprint, GSD,
background: all but the timings; floats compared exactly).

    .venv/bin/python bench/bench_analyse.py DIR [--conditions clutter,both] [--old ROOT]
        [--rounds 3] [--limit N] [--json out.json]
"""

from __future__ import annotations

import argparse
import hashlib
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


def _scratch(cond_dir: Path, work: Path, limit: int | None) -> Path:
    """``work/rows.json``: the analysed capture rows of the flight, their ``file_path`` moved
    to links of the images under ``work`` (the stored flight is never written)."""
    out = work / "rows.json"
    if out.is_file():
        return out
    db = work / "store"
    db.mkdir(parents=True)
    shutil.copy2(cond_dir / "data" / "gcs.sqlite", db / "gcs.sqlite")
    sys.path.insert(0, str(ROOT))
    from gcs.store import Store

    store = Store.open(db)
    rows = [r for r in store.list_captures(1) if r["state"] == "downloaded" and r.get("analysis")]
    rows = rows[:limit] if limit else rows
    for i, r in enumerate(rows):
        src = Path(r["file_path"])
        dst = work / "images" / f"{i:05d}.png"
        dst.parent.mkdir(exist_ok=True)
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)
        r["file_path"] = str(dst)
    out.write_text(json.dumps(rows, default=str))
    return out


def _child(code: Path, rows_file: Path) -> dict:
    """Analyse every row with the code under ``code`` (in this process): times and a digest."""
    sys.path.insert(0, str(code))
    from gcs.payload import pipeline
    from gcs.payload.pipeline import analyse_image, cameras_of

    if not Path(pipeline.__file__).resolve().is_relative_to(code.resolve()):
        raise SystemExit(f"gcs was imported from {pipeline.__file__}, not from {code}")
    rows = json.loads(rows_file.read_text())
    cams = cameras_of(rows)
    cpu, steps, digest = [], {}, hashlib.sha256()
    for r in rows:
        c0 = time.thread_time()
        out = analyse_image(r["file_path"], r, cams.get(r["system"]))
        cpu.append((time.thread_time() - c0) * 1e3)
        for k, v in out["analysis"].pop("timing_ms").items():
            steps.setdefault(k, []).append(v)
        digest.update(json.dumps(out, sort_keys=True).encode())  # repr of floats: exact
    return {
        "images": len(rows),
        "cpu_ms": round(statistics.median(cpu), 3),
        "cpu_p90_ms": round(sorted(cpu)[int(0.9 * (len(cpu) - 1))], 3),
        **{f"{k}_ms": round(statistics.median(v), 3) for k, v in steps.items()},
        "digest": digest.hexdigest()[:16],
    }


def _run(code: Path, rows_file: Path) -> dict:
    cmd = [sys.executable, __file__, "--child", str(code), str(rows_file)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if out.returncode:
        raise SystemExit(f"{code}: {out.stderr.strip().splitlines()[-3:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="gcs bench inspection --conditions --out DIR")
    ap.add_argument("--conditions", default="clutter,both")
    ap.add_argument("--old", type=Path, help="root of the code to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--limit", type=int, help="first N images only")
    ap.add_argument("--json")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(_child(args.child, args.dir)))
        return 0
    codes = {"new": ROOT, **({"old": args.old.resolve()} if args.old else {})}
    figs: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench_analyse_") as tmp:
        for cond in [c.strip() for c in args.conditions.split(",") if c.strip()]:
            rows_file = _scratch(args.dir / cond, Path(tmp) / cond, args.limit)
            runs: dict[str, list[dict]] = {k: [] for k in codes}
            for _ in range(args.rounds):
                for name, code in codes.items():  # alternately: the same load for both
                    runs[name].append(_run(code, rows_file))
            figs[cond] = {}
            for name, rs in runs.items():
                f = {k: (round(statistics.median(r[k] for r in rs), 3)
                         if isinstance(v, float) else v) for k, v in rs[0].items()}  # fmt: skip
                f["same_every_round"] = len({r["digest"] for r in rs}) == 1
                figs[cond][name] = f
            print(f"## {cond} ({figs[cond]['new']['images']} images, {args.rounds} rounds)")
            for k in figs[cond]["new"]:
                vals = "  ".join(f"{n}: {figs[cond][n].get(k)}" for n in codes)
                print(f"  {k:18s} {vals}")
            if "old" in codes:
                new, old = figs[cond]["new"], figs[cond]["old"]
                figs[cond]["ratio"] = round(new["cpu_ms"] / old["cpu_ms"], 3)
                figs[cond]["same_analyses"] = new["digest"] == old["digest"]
                print(f"  cpu new / old: {figs[cond]['ratio']:.3f}; "
                      f"same analyses: {figs[cond]['same_analyses']}")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(figs, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
