"""Stored bench flights scored again with the current code, without flying (``gcs bench
inspection --conditions --replay DIR``).

``gcs bench inspection --conditions --out DIR`` leaves each condition's flight in
``DIR/<condition>`` (``data/``: the store with the capture rows and the images; the emulator's
``truth.geojson``); with ``--repeat N``, in ``DIR/run<k>/<condition>``. :func:`score_flight`
analyses one such flight again as the service does (``analyse_image`` per image, then
``inspect_mission`` with the mission's as-built layout) and returns the bench's figures of it.
The analysis writes beside the images (each panel mask) and SQLite writes beside its file, so
it runs on a copy of the flight's ``data/`` in a temporary directory: the stored flight is only
read. Time per image as the bench defines it: CPU of this thread, median of ``analyse_image``
plus the mission's analysis per image.
"""

from __future__ import annotations

import json
import shutil
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gcs.errors import ConfigError, GCSError

__all__ = ["flights_in", "score_flight"]


def flights_in(
    root: Path, names: Sequence[str] | None, known: Sequence[str] = ()
) -> tuple[list[Path], list[str]]:
    """(the run directories under ``root`` holding the conditions, the conditions): ``root``
    itself (one run) or its ``run<k>`` directories (``--repeat``), in run order; the
    conditions ``names``, else those of ``known`` the first run holds. ConfigError when none
    holds them."""
    root = Path(root)
    runs = sorted((p for p in root.glob("run*") if p.is_dir()),
                  key=lambda p: int(p.name[3:]) if p.name[3:].isdigit() else 0)  # fmt: skip
    dirs = [d for d in (root, *runs) if d.is_dir()]
    if names is None:
        first = next((d for d in dirs if any((d / n / "data").is_dir() for n in known)), None)
        names = [n for n in known if first is not None and (first / n / "data").is_dir()]
    found = [d for d in dirs if names and all((d / n / "data").is_dir() for n in names)]
    if not found:
        want = ", ".join(names or known)
        raise ConfigError(
            f"--replay {root}: no stored flight of {want} (want {root}/<condition>/data or "
            f"{root}/run<k>/<condition>/data, as gcs bench inspection --conditions --out left)"
        )
    return found, list(names)


def _remap(path: str, old_data: Path, new_data: Path) -> str:
    """A capture's file path in the copy: the part after the stored data dir (or after its
    ``captures/``: a flight moved since it was stored)."""
    p = Path(path)
    try:
        return str(new_data / p.relative_to(old_data))
    except ValueError:
        parts = p.parts
        if "captures" in parts:
            return str(new_data.joinpath(*parts[parts.index("captures") :]))
        return path


def score_flight(cond_dir: Path, limit: int | None = None) -> dict[str, Any]:
    """The bench's figures of one stored condition flight, analysed again (module docstring)."""
    cond_dir = Path(cond_dir)
    with tempfile.TemporaryDirectory(prefix="gcs-replay-") as tmp:
        data = Path(tmp) / "data"
        shutil.copytree(cond_dir / "data", data)
        return _score(cond_dir, data, limit)


def _score(cond_dir: Path, data: Path, limit: int | None) -> dict[str, Any]:
    from gcs.bench.conditions import module_score
    from gcs.payload.findings import evaluate
    from gcs.payload.layout_store import load_layout
    from gcs.payload.pipeline import (
        analyse_image,
        cameras_of,
        inspect_mission,
        registration_summary,
    )
    from gcs.store import Store

    store = Store.open(data)
    try:
        missions = store.list_missions()
        if not missions:
            raise GCSError(f"{cond_dir}: the store holds no mission")
        mission = missions[0]["id"]
        rows = [r for r in store.list_captures(mission)
                if r["state"] == "downloaded" and r.get("analysis")]  # fmt: skip
        layout = load_layout(store, mission)
    finally:
        store.close()
    rows = rows[:limit] if limit else rows
    old_data = (cond_dir / "data").resolve()
    cams = cameras_of(rows)
    cpu, fresh = [], []
    for r in rows:
        r = {**r, "file_path": _remap(r["file_path"], old_data, data)}
        c0 = time.thread_time()
        out = analyse_image(r["file_path"], r, cams.get(r["system"]))
        cpu.append((time.thread_time() - c0) * 1e3)
        fresh.append({**r, **out})
    res = inspect_mission(fresh, {}, None, layout)
    truth = json.loads((cond_dir / "truth.geojson").read_text())
    found = res["findings"]
    score = evaluate(found, truth, tolerance_m=1.0)
    mods = module_score(found, truth, tolerance_m=1.0)
    scr = res["screening"] or {}
    reg = registration_summary(res["registrations"], res["registration_ms"],
                               res["registration_cpu_ms"], res["mission_cpu_ms"]) or {}  # fmt: skip
    per_image = statistics.median(cpu) if cpu else None
    stored = cond_dir / "inspection.json"  # the flight's own figures: the plant's name, area
    meta = json.loads(stored.read_text()) if stored.is_file() else {}
    return {
        "plant": meta.get("plant", "?"), "area_ha": meta.get("area_ha", "?"),
        "uavs": meta.get("uavs"), "speedup": meta.get("speedup"),
        "seed": (truth.get("properties") or {}).get("seed"),
        "images": len(rows), "defects": score["truth"], "findings": score["findings"],
        "matched": score["matched"], "recall": round(score["recall"], 4),
        "precision": round(score["precision"], 4), "module_id_correct": mods["correct_share"],
        "median_error_m": score["error_m"]["median"], "p95_error_m": score["error_m"]["p95"],
        "kind_accuracy": score["kind_accuracy"],
        "rejected": {k: scr.get(k, 0) for k in ("candidates", "off_module", "inconsistent",
                                                 "one_sided")},
        "registration": reg, "registration_ms": reg.get("cpu_ms_per_image"),
        "mission_cpu_ms": round(res["mission_cpu_ms"], 3),
        "time_per_image_ms": None if per_image is None else round(
            per_image + res["mission_cpu_ms"], 3),
        "complete": True, "replayed": str(cond_dir),
    }  # fmt: skip
