"""``gcs bench inspection --conditions``: the spread over repeated flights, and stored flights
scored again without flying (``--replay``), which only reads them."""

from __future__ import annotations

import json
import math
import os

import pytest

from gcs.bench.conditions import SPREAD, run_conditions, spread, spread_text
from gcs.bench.inspection import InspectionConfig
from gcs.bench.replay import flights_in
from gcs.cli import main
from gcs.errors import GCSError


def test_the_spread_of_each_figure_over_the_runs():
    runs = [
        {"recall": 1.0, "precision": 0.75, "median_error_m": 0.02, "findings": 16},
        {"recall": 1.0, "precision": 1.0, "median_error_m": 0.04, "findings": 12},
        {"recall": 0.9, "precision": 0.923, "median_error_m": None, "findings": 13},
    ]
    s = spread(runs)
    assert set(s) == set(SPREAD)
    p = s["precision"]
    assert (p["n"], p["min"], p["median"], p["max"]) == (3, 0.75, 0.923, 1.0)
    assert p["mean"] == pytest.approx((0.75 + 1.0 + 0.923) / 3)
    assert p["sd"] == pytest.approx(0.1277, abs=1e-3)
    assert s["median_error_m"]["n"] == 2 and s["median_error_m"]["values"] == [0.02, 0.04]
    assert s["module_id_correct"]["n"] == 0 and s["module_id_correct"]["median"] is None
    table = spread_text({"clutter": s, "both": spread(runs[:1])})
    assert "Spread over 3 flights per condition" in table
    assert "| precision | 0.750 / 0.923 / 1.000 (0.891 ± 0.128) | 0.750 / 0.750 / 0.750" in table
    assert "| module_id_correct | n/a | n/a |" in table


def test_stored_flights_are_found_as_one_run_or_as_runs(tmp_path):
    for k in (2, 1, 10):
        for cond in ("clean", "both"):
            (tmp_path / f"run{k}" / cond / "data").mkdir(parents=True)
    dirs, names = flights_in(tmp_path, None, ["clean", "gps_bias", "clutter", "both"])
    assert [d.name for d in dirs] == ["run1", "run2", "run10"] and names == ["clean", "both"]
    dirs, names = flights_in(tmp_path / "run2", ["both"])
    assert dirs == [tmp_path / "run2"] and names == ["both"]
    with pytest.raises(GCSError, match="no stored flight of clutter"):
        flights_in(tmp_path, ["clutter"])
    with pytest.raises(GCSError, match="no stored flight of clean, both"):
        flights_in(tmp_path / "nowhere", None, ["clean", "both"])


def test_bad_bench_options_get_one_line(tmp_path, capsys):
    assert main(["bench", "inspection", "--repeat", "2"]) == 2
    assert capsys.readouterr().err.strip() == (
        "gcs bench: error: --conditions: --repeat and --replay need it"
    )
    assert main(["bench", "inspection", "--conditions", "--repeat", "0"]) == 2
    assert "--repeat must be >= 1" in capsys.readouterr().err
    assert main(["bench", "inspection", "--conditions", "--replay", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no stored flight" in err[0], err


def _tree(root):
    return {p: (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_a_condition_flown_twice_gives_its_spread_and_is_replayed_read_only(tmp_path, capsys):
    """The smallest bench (one region, one UAV, 6 defects): the clean condition flown twice,
    then scored again from the stored flights: the same findings, nothing written there."""
    cfg = InspectionConfig(
        plant="West Kingsmill", regions=["4"], uavs=1, defects=6, speedup=20.0,
        camera="boson640", altitude=20.0, overlap=(0.3, 0.6), seed=3, out=tmp_path / "fly",
        timeout=120.0, progress=False,
    )  # fmt: skip
    res = run_conditions(cfg, names=["clean"], repeat=2)
    assert res["complete"] and len(res["runs"]) == 2
    for k in (1, 2):
        assert (tmp_path / "fly" / f"run{k}" / "clean" / "data").is_dir()
        assert json.loads((tmp_path / "fly" / f"run{k}" / "conditions.json").read_text())["clean"]
    sp = res["spread"]["clean"]
    assert sp["recall"]["n"] == 2 and sp["recall"]["min"] >= 5 / 6
    assert sp["time_per_image_ms"]["min"] <= sp["time_per_image_ms"]["max"]
    assert "Flight 1 of 2:" in res["text"] and "Spread over 2 flights" in res["text"]
    saved = json.loads((tmp_path / "fly" / "spread.json").read_text())
    assert saved["spread"]["clean"]["precision"]["values"] == sp["precision"]["values"]
    assert (tmp_path / "fly" / "spread.csv").read_text().startswith("condition,figure,n,")

    before = _tree(tmp_path / "fly")
    out = tmp_path / "replayed"
    assert main(["bench", "inspection", "--conditions", "--replay", str(tmp_path / "fly"),
                 "--out", str(out)]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "Replay 1 of 2:" in printed and "Spread over 2 flights" in printed
    assert _tree(tmp_path / "fly") == before  # the stored flights only read
    again = json.loads((out / "spread.json").read_text())["runs"]
    for flown, replayed in zip(res["runs"], again, strict=True):
        f, r = flown["clean"], replayed["clean"]
        assert (r["defects"], r["findings"], r["matched"]) == (
            f["defects"],
            f["findings"],
            f["matched"],
        )
        assert r["recall"] == f["recall"] and r["precision"] == f["precision"]
        assert math.isclose(r["median_error_m"], f["median_error_m"], abs_tol=1e-6)
    assert not any(p.name.startswith("gcs-replay-") for p in tmp_path.iterdir())
    assert set(os.listdir(out)) == {"conditions.json", "conditions.csv", "spread.json",
                                    "spread.csv"}  # fmt: skip
