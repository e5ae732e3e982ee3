"""Speed of the emulated thermal camera (sim_vehicle.camera): truth build, render, PNG encode.

Builds the ground truth of a bundled plant (layout + seeded defects), then renders `--images`
nadir images at random poses over its modules (height 20 m, random heading) and reports per
image the min / median / p95 wall milliseconds of
  ideal     the ray casting and the analytic truth lookup (no blur, no noise),
  render    what a capture costs: ideal + optics blur + sensor noise,
  png       the 16-bit PNG encoding (zlib level 1) with its metadata chunk,
  total     render + png, i.e. the first HTTP request's server-side work.
Also the truth's build time, module count and the size of its GeoJSON. Wall time and this
thread's CPU time: on a shared machine the wall figures grow with the load (printed), the CPU
figures much less.

    .venv/bin/python bench/bench_camera_render.py [--plant "Binsted Farm"] [--camera boson640]
        [--images 30] [--height 20] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from sim_vehicle.camera import plant_io
from sim_vehicle.camera.render import Renderer, encode_png, euler_to_matrix
from sim_vehicle.camera.spec import parse_camera
from sim_vehicle.camera.truth import build_truth


def stats(ms: list[float]) -> dict:
    a = np.asarray(ms)
    return {
        "min": round(float(a.min()), 2),
        "median": round(float(np.median(a)), 2),
        "p95": round(float(np.percentile(a, 95)), 2),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--plant", default="Binsted Farm")
    ap.add_argument("--camera", default="boson640")
    ap.add_argument("--images", type=int, default=30)
    ap.add_argument("--height", type=float, default=20.0)
    ap.add_argument("--defects", type=int, default=50)
    ap.add_argument("--json", metavar="OUT")
    a = ap.parse_args()
    spec = parse_camera(a.camera)
    t0 = time.perf_counter()
    regions = plant_io.load_regions(a.plant)
    frame = plant_io.plant_frame(regions, 0.0)
    truth = build_truth(plant_io.regions_local(regions, frame), 1, a.defects)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    gj = json.dumps(plant_io.truth_geojson(truth, frame), separators=(",", ":"))
    t_json = time.perf_counter() - t0
    renderer = Renderer(spec, truth, 1)
    rng = np.random.default_rng(0)
    centres = truth.module_rects().mean(axis=1)
    out: dict[str, list[float]] = {k: [] for k in ("ideal", "render", "png", "total")}
    cpu: dict[str, list[float]] = {k: [] for k in out}
    clock = (time.perf_counter, time.thread_time)
    for k in range(a.images + 2):  # two warm-up images
        x, y = centres[rng.integers(len(centres))]
        r = euler_to_matrix(0.0, -math.pi / 2, rng.uniform(0, 2 * math.pi))
        pos = (float(x), float(y), a.height)
        t1 = [c() for c in clock]
        renderer.temperature(pos, r, 0.0)
        t2 = [c() for c in clock]
        img = renderer.temperature(pos, r, 0.0, rng)
        t3 = [c() for c in clock]
        encode_png(img, {"index": k})
        t4 = [c() for c in clock]
        if k < 2:
            continue
        for dest, i in ((out, 0), (cpu, 1)):
            dest["ideal"].append((t2[i] - t1[i]) * 1e3)
            dest["render"].append((t3[i] - t2[i]) * 1e3)
            dest["png"].append((t4[i] - t3[i]) * 1e3)
            dest["total"].append((t4[i] - t2[i]) * 1e3)
    result = {
        "plant": a.plant,
        "camera": f"{spec.name} {spec.width}x{spec.height}",
        "height_m": a.height,
        "gsd_cm": round(spec.gsd(a.height) * 100, 2),
        "modules": truth.n_modules,
        "truth_build_s": round(t_build, 2),
        "truth_geojson_s": round(t_json, 2),
        "truth_geojson_mb": round(len(gj) / 1e6, 1),
        "images": a.images,
        "wall_ms": {k: stats(v) for k, v in out.items()},
        "cpu_ms": {k: stats(v) for k, v in cpu.items()},
        "loadavg": [round(v, 2) for v in os.getloadavg()],
    }
    print(f"{result['camera']} over {a.plant} ({truth.n_modules} modules) at {a.height:g} m, "
          f"GSD {result['gsd_cm']} cm; truth {t_build:.2f} s, GeoJSON {t_json:.2f} s "
          f"({result['truth_geojson_mb']} MB); load average {result['loadavg']}")  # fmt: skip
    print("           wall ms: min / median / p95    CPU ms (this thread): min / median / p95")
    for k, w in result["wall_ms"].items():
        c = result["cpu_ms"][k]
        print(f"  {k:7s} {w['min']:8.2f} {w['median']:8.2f} {w['p95']:8.2f}"
              f"        {c['min']:8.2f} {c['median']:8.2f} {c['p95']:8.2f}")  # fmt: skip
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
