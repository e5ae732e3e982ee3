"""Ground truth of the emulated camera: module layout, temperatures, defects, the GeoJSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, shape

from sim_vehicle.camera import plant_io
from sim_vehicle.camera.truth import DELTA_T, KINDS, build_truth
from tests.sim_vehicle.helpers import HOME, HOME_ARG, SimProcess


def _ring(cx, cy, w, h, deg):
    """A w x h m rectangle centred at ENU (cx, cy) from HOME, rotated deg CCW, as (lon, lat)."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    pts = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    out = []
    for x, y in pts:
        lat, lon, _ = HOME.to_global(cx + x * c - y * s, cy + x * s + y * c)
        out.append([lon, lat])
    return [*out, out[0]]


def _l_shape(ox, oy):
    pts = [(0, 0), (50, 0), (50, 20), (20, 20), (20, 45), (0, 45)]  # concave
    ring = []
    for x, y in pts:
        lat, lon, _ = HOME.to_global(ox + x, oy + y)
        ring.append([lon, lat])
    return [*ring, ring[0]]


def plant_doc() -> dict:
    """A small plant near HOME: a rotated rectangle, a concave L, and a path to be ignored."""
    feats = [
        {"type": "Feature", "properties": {"plant": "Test", "region": 1},
         "geometry": {"type": "Polygon", "coordinates": [_ring(30, 60, 80, 40, 25)]}},
        {"type": "Feature", "properties": {"plant": "Test", "region": 2},
         "geometry": {"type": "Polygon", "coordinates": [_l_shape(-90, 20)]}},
        {"type": "Feature", "properties": {"plant": "Other", "region": 1},
         "geometry": {"type": "Polygon", "coordinates": [_ring(400, 400, 30, 30, 0)]}},
        {"type": "Feature", "properties": {"role": "path"},
         "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}},
    ]  # fmt: skip
    return {"type": "FeatureCollection", "features": feats}


def write_plant(tmp_path) -> str:
    p = tmp_path / "plant.geojson"
    p.write_text(json.dumps(plant_doc()))
    return str(p)


def plant_truth(tmp_path, seed=3, n=30):
    regions = plant_io.load_regions(write_plant(tmp_path), "Test")
    frame = plant_io.plant_frame(regions, HOME.alt0)
    return build_truth(plant_io.regions_local(regions, frame), seed, n), frame, regions


def test_regions_filtered_by_plant_name(tmp_path):
    path = write_plant(tmp_path)
    assert [n for n, _ in plant_io.load_regions(path, "Test")] == [1, 2]
    assert len(plant_io.load_regions(path)) == 3  # every polygon; the LineString is not one
    with pytest.raises(ValueError, match=r"no regions of plant 'Nope'.*Other, Test"):
        plant_io.load_regions(path, "Nope")
    with pytest.raises(ValueError, match="no such file"):
        plant_io.load_regions(str(tmp_path / "missing.geojson"))


def test_modules_inside_regions_without_overlap(tmp_path):
    truth, frame, regions = plant_truth(tmp_path)
    doc = plant_io.truth_geojson(truth, frame)
    modules = [f for f in doc["features"] if f["properties"]["role"] == "module"]
    assert len(modules) == truth.n_modules > 200
    polys = [shape(f["geometry"]) for f in modules]
    region_polys = {n: Polygon(r) for n, r in regions}
    for f, p in zip(modules, polys, strict=True):
        assert region_polys[f["properties"]["region"]].contains(p)
    # sizes: 1.7 x 1.0 m (checked in metres), and no two modules overlap (STRtree, lon/lat)
    local = [
        Polygon([frame.to_local(lat, lon)[:2] for lon, lat in p.exterior.coords]) for p in polys
    ]
    assert all(abs(p.area - 1.7) < 0.005 for p in local)
    tree = shapely.STRtree(local)
    pairs = tree.query(local, predicate="overlaps")
    assert pairs.shape[1] == 0
    inter = tree.query(local, predicate="intersects")
    touching = [(a, b) for a, b in inter.T if a != b]
    assert all(local[a].intersection(local[b]).area < 1e-9 for a, b in touching)
    temps = np.array([f["properties"]["temperature_k"] for f in modules])
    assert temps.min() >= 310.0 and temps.max() <= 325.0 and temps.std() > 0.1
    rows = {f["properties"]["row"] for f in modules}
    assert len(rows) > 8


def test_layout_follows_the_long_axis(tmp_path):
    truth, _, _ = plant_truth(tmp_path)
    g = truth.regions[0]  # the 80 x 40 m rectangle rotated 25 degrees
    assert math.isclose(abs(math.degrees(math.atan2(g.sin, g.cos))), 25.0, abs_tol=0.1)


def test_defects_deterministic_inside_their_modules(tmp_path):
    truth, frame, _ = plant_truth(tmp_path)
    again, _, _ = plant_truth(tmp_path)
    other, _, _ = plant_truth(tmp_path, seed=4)
    a, b = plant_io.truth_geojson(truth, frame), plant_io.truth_geojson(again, frame)
    assert json.dumps(a) == json.dumps(b)
    assert [(d.kind, d.module) for d in other.defects] != [
        (d.kind, d.module) for d in truth.defects
    ]
    modules = {f["properties"]["index"]: shape(f["geometry"]) for f in a["features"]
               if f["properties"]["role"] == "module"}  # fmt: skip
    defects = [f for f in a["features"] if f["properties"]["role"] == "defect"]
    assert len(defects) == 30
    assert {d["properties"]["kind"] for d in defects} == set(KINDS)
    assert len({d["properties"]["module"] for d in defects}) == 30  # distinct modules
    for d in defects:
        p = d["properties"]
        lo, hi = DELTA_T[p["kind"]]
        assert lo <= p["delta_t_k"] <= hi
        poly = shape(p["polygon"])
        mod = modules[p["module"]]
        assert mod.buffer(3e-8).contains(poly)  # 8-decimal rounding: ~1 mm
        assert mod.contains(shape(d["geometry"]))
        ratio = poly.area / mod.area
        expect = {"hot_spot": (0.015, 0.02), "hot_module": (0.999, 1.001),
                  "substring": (0.33, 0.34), "soiling": (0.02, 0.5)}[p["kind"]]  # fmt: skip
        assert expect[0] <= ratio <= expect[1], (p["kind"], ratio)


def test_bundled_plant_by_name_and_too_many_defects():
    regions = plant_io.load_regions("Binsted Farm")
    assert len(regions) == 7
    frame = plant_io.plant_frame(regions, 50.0)
    local = plant_io.regions_local(regions, frame)
    truth = build_truth(local, 0, 5)
    assert truth.n_modules > 10000
    rects = truth.module_rects()
    polys = shapely.polygons(rects)
    for r_idx, (_, reg) in enumerate(local):
        sel = np.nonzero(truth.m_region == r_idx)[0]
        assert shapely.contains(reg, polys[sel]).all()
    with pytest.raises(ValueError, match="more than the plant"):
        build_truth(local[:1], 0, 10**7)


def test_cli_writes_the_truth_file(tmp_path):
    out = tmp_path / "truth.geojson"
    sim = SimProcess(
        "--connect", "udpout:127.0.0.1:9", "--camera", "boson640", "--plant",
        write_plant(tmp_path), "--plant-name", "Test", "--defects", "4", "--seed", "2",
        "--truth", str(out),
    )  # fmt: skip
    assert "Traceback" not in sim.stop()
    doc = json.loads(out.read_text())
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["role"] for f in doc["features"]]
    assert kinds.count("defect") == 4 and kinds.count("module") > 200
    lon, lat = doc["features"][0]["geometry"]["coordinates"][0][0]
    assert abs(lat - HOME.lat0) < 0.01 and abs(lon - HOME.lon0) < 0.01


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--plant", "x.geojson"], "need --camera"),
        (["--camera", "nikon"], "--camera must be"),
        (["--camera", "640x512:7.68x6.144:0"], "must be > 0"),
        (["--camera", "boson640", "--plant", "missing.geojson"], "no such file"),
        (["--camera", "boson640", "--plant", "Binsted Farm", "--plant-name", "X"], "no regions"),
        (["--camera", "boson640", "--defects", "3"], "need --plant"),
        (["--camera", "boson640", "--image-port", "70000"], "--image-port"),
    ],
)
def test_bad_camera_arguments_one_line_exit_2(extra, words, capsys):
    from sim_vehicle import cli

    with pytest.raises(SystemExit) as e:
        cli.main(["--home", HOME_ARG, "--connect", "udpout:127.0.0.1:1", *extra])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("sim-vehicle: error:") and words in err
