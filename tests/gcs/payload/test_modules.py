"""Findings named by their module, clutter rejected by consistency across views, the crew's
CSV work list and the module outlines of the report: on images the emulator's renderer made
with its clutter (sun glints that move with the viewpoint)."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math

import numpy as np
import pytest

from gcs.payload.layout import parse_layout
from gcs.payload.pipeline import analyse_image, inspect_mission
from gcs.payload.report import documents, write
from gcs.payload.worklist import COLUMNS, severity, worklist_csv
from sim_vehicle.camera import render
from sim_vehicle.camera.clutter import build_clutter
from tests.gcs.payload.flights import CAMERA, HEIGHT, SPEC, Flight, plant, shoot


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """Three overlapping nadir views of a module with a hot spot, each with a sun glint on
    another module (the glint moves with the camera: each is in one view only)."""
    p = plant(seed=4, defects=40)
    hot = next(d for d in p.truth.defects if d.kind == "hot_spot" and d.delta_t_k > 12)
    cl = build_clutter(p.truth, seed=4)
    cl = dataclasses.replace(
        cl, cloud_thr=99.0, patches=np.zeros((0, 5)), patch_k=np.zeros(0, np.float32)
    )  # only the glints here
    cl.glint_dt[:] = 18.0
    renderer = render.Renderer(SPEC, p.truth, 4, cl)
    rects = p.truth.module_rects()
    m = hot.module
    g = p.truth.regions[p.truth.m_region[m]]
    along = np.array([g.cos, g.sin]) * (g.along + g.gap)
    centre = rects[m].mean(axis=0)
    out = tmp_path_factory.mktemp("views")
    flight = Flight()
    rng = np.random.default_rng(3)
    heading = math.atan2(g.cos, g.sin) + math.pi / 2  # the image's long side along the rows
    for k, step in enumerate((-1, 1, 2)):  # glints on other modules of the row, never its own
        cam = centre + step * along - HEIGHT * np.asarray(cl.glint_dir)
        shoot(p, renderer, flight, float(cam[0]), float(cam[1]), heading, 2.0 * k, (0.0, 0.0),
              rng)  # fmt: skip
    rows = []
    for r in flight.rows:
        path = out / f"{r['id']}.png"
        path.write_bytes(render.encode_png(flight.images[r["id"]], {"camera": SPEC.as_dict()}))
        r = {**r, "file_path": str(path)}
        rows.append({**r, **analyse_image(path, r, CAMERA)})
    return p, hot, rows, out


def test_a_glint_in_one_of_three_views_is_rejected_the_hot_spot_in_all_three_kept(scene):
    p, hot, rows, _ = scene
    per_view = [len(r["analysis"]["detections"]) for r in rows]
    assert all(n >= 2 for n in per_view), per_view  # the hot spot and a glint in each view
    layout = parse_layout(p.layout_doc)
    out = inspect_mission(rows, {}, CAMERA, layout)
    findings, screening = out["findings"], out["screening"]
    assert screening["inconsistent"] >= 3, screening  # every glint: 1 of 3 views
    assert all(r["reason"] == "inconsistent" and r["seen"] == 1 and r["views"] >= 2
               for r in screening["rejected"])  # fmt: skip
    props = [f["properties"] for f in p.doc["features"]]
    truth_id = next(x for x in props if x["role"] == "module" and x["index"] == hot.module)
    want = {k: truth_id[k] for k in ("region", "row", "table", "index")}
    kept = [f for f in findings if f["detail"]["module"] == want]
    assert len(kept) == 1, [f["detail"]["module"] for f in findings]
    assert kept[0]["detail"]["seen"] == kept[0]["detail"]["views"] == 3
    # the other findings in these views are defects of the truth too (40 were seeded)
    ids = {f["properties"]["index"]: f["properties"] for f in p.doc["features"]
           if f["properties"]["role"] == "module"}  # fmt: skip
    defective = {tuple(ids[d.module][k] for k in ("region", "row", "table", "index"))
                 for d in p.truth.defects}  # fmt: skip
    for f in findings:
        assert tuple(f["detail"]["module"].values()) in defective, f["detail"]["module"]
    ring = kept[0]["detail"]["module_outline"]
    assert len(ring) == 5 and ring[0] == ring[-1]


def test_without_consistency_the_glints_would_be_findings(scene):
    _, _, rows, _ = scene
    from gcs.payload.findings import build_findings

    naive = build_findings(rows, CAMERA)
    assert len(naive) >= 4  # the hot spot and three glints


def test_the_work_list_parses_back_and_the_report_draws_the_modules(scene, tmp_path):
    p, _, rows, _ = scene
    out = inspect_mission(rows, {}, CAMERA, parse_layout(p.layout_doc))
    findings = [{**f, "id": i + 1} for i, f in enumerate(out["findings"])]
    text = worklist_csv(findings)
    parsed = list(csv.DictReader(io.StringIO(text)))
    assert tuple(parsed[0]) == COLUMNS and len(parsed) == len(findings)
    f, line = findings[0], parsed[0]
    m = f["detail"]["module"]
    assert line["module"] == f"R{m['region']}-{m['row']}-{m['table']}-{m['index']}"
    assert (int(line["row"]), int(line["table"]), int(line["index"])) == (m["row"], m["table"],
                                                                          m["index"])  # fmt: skip
    assert line["kind"] == f["kind"] and float(line["delta_t_k"]) == pytest.approx(
        f["delta_t_k"], abs=0.01
    )
    assert line["severity"] == severity(f["delta_t_k"]) and line["thumbnail"] == "finding-1.png"
    assert [severity(x) for x in (5.0, 10.0, 19.9, 20.0)] == ["CoA 1", "CoA 2", "CoA 2", "CoA 3"]
    mission = {"id": 7, "name": "modules"}
    docs = documents(mission, rows, findings, {}, None, screening=out["screening"])
    assert docs["json"]["findings"][0]["module"] == m
    assert docs["json"]["screening"]["inconsistent"] == out["screening"]["inconsistent"]
    outlines = [x for x in docs["geojson"]["features"] if x["properties"]["role"] == "module"]
    assert len(outlines) == len(findings) and outlines[0]["properties"]["row"] == m["row"]
    assert outlines[0]["geometry"]["coordinates"][0] == [
        list(q) for q in f["detail"]["module_outline"]
    ]
    html = docs["html"]
    assert html.count('class="module-outline"') == len(findings)
    assert f'data-module="{line["module"]}"' in html and line["module"] in html
    assert 'id="fig-rejected"' in html
    paths = write(docs, rows, tmp_path / "rep")
    written = {x.name for x in paths}
    assert {"worklist.csv", "report.html", "finding-1.png"} <= written
    again = list(csv.reader((tmp_path / "rep" / "worklist.csv").open(newline="")))
    assert again[0] == list(COLUMNS) and len(again) == len(findings) + 1
    json.dumps(docs["json"], allow_nan=False)
    assert math.isfinite(float(again[1][COLUMNS.index("lat")]))


def test_the_module_outlines_are_drawn_in_a_real_browser(scene, tmp_path):
    """The HTML report opened in Chromium: one outline per finding's module, drawn with an
    area on the map, its module id in the defects table (the dashboard's browser tests in
    tests/web cover the page as served)."""
    from playwright.sync_api import sync_playwright

    from tests.web.helpers import CHROMIUM, CHROMIUM_ARGS

    p, _, rows, _ = scene
    out = inspect_mission(rows, {}, CAMERA, parse_layout(p.layout_doc))
    findings = [{**f, "id": i + 1} for i, f in enumerate(out["findings"])]
    docs = documents({"id": 1, "name": "browser"}, rows, findings, {}, None,
                     screening=out["screening"])  # fmt: skip
    write(docs, rows, tmp_path)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto((tmp_path / "report.html").as_uri())
            outlines = page.locator("#map path.module-outline")
            assert outlines.count() == len(findings) >= 1
            box = outlines.first.bounding_box()
            assert box is not None and box["width"] > 0 and box["height"] > 0
            name = outlines.first.get_attribute("data-module")
            assert name and name.startswith("R")
            cells = page.locator("#defect-table td.module").all_inner_texts()
            assert name in cells
            assert "not seen from the other views" in page.locator("#fig-rejected").inner_text()
        finally:
            browser.close()


def _one_module_layout():
    from gcs.geo import LocalFrame

    frame = LocalFrame.around([-4.0], [50.0])
    ring = [(-0.85, -0.5), (0.85, -0.5), (0.85, 0.5), (-0.85, 0.5), (-0.85, -0.5)]
    lonlat = [list(map(float, q)) for q in frame.points_to_wgs84(ring)]
    props = {"role": "module", "region": 1, "row": 1, "table": 1, "index": 0}
    feat = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [lonlat]},
            "properties": props}  # fmt: skip
    return parse_layout({"type": "FeatureCollection", "features": [feat]})


def test_viewpoints_are_told_apart_by_the_camera_positions_not_the_footprints():
    """A glint moves with the camera. Two images from cameras 0.5 m apart show it 0.5 m apart,
    which merges into one candidate seen in both: one viewpoint, whatever their footprints'
    centres (a tilt in a turn moves those by metres). Cameras 0.8 m apart: the glints did not
    merge (0.6 m with registration), so the two images are two viewpoints."""
    from shapely.geometry import box

    from gcs.payload.modules import ScreenParams, screen

    layout = _one_module_layout()
    lon, lat = layout.frame.to_wgs84(0.2, 0.1)
    glint = {"kind": "hot_spot", "lat": lat, "lon": lon, "delta_t_k": 20.0,
             "captures": [1, 2], "detail": {}}  # fmt: skip
    # footprint centres 3 m apart (image 2 tilted), a third image that does not show it
    fps = {1: box(-9, -7, 9, 7), 2: box(-6, -7, 12, 7), 3: box(-12, -7, 6, 7)}
    sp = ScreenParams(viewpoint_m=0.6)
    kept, st = screen([glint], fps, layout, sp, positions={1: (0, 0), 2: (0.5, 0), 3: (-6, 0)})
    assert not kept and st["rejected"][0]["seen"] == 1 and st["rejected"][0]["views"] == 2
    # by footprint centre the two would have been two viewpoints, and the glint kept (2 of 3)
    kept, st = screen([glint], fps, layout, sp)
    assert len(kept) == 1 and kept[0]["detail"]["seen"] == 2
    kept, st = screen([glint], fps, layout, sp, positions={1: (0, 0), 2: (0.8, 0), 3: (-6, 0)})
    assert len(kept) == 1 and (kept[0]["detail"]["seen"], kept[0]["detail"]["views"]) == (2, 3)
