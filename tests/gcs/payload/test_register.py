"""Image registration against the as-built layout (gcs.payload.register), on images the
emulator's renderer made, with a known GPS offset: the correction recovers where the camera
really was, so that findings are placed by what it saw."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.payload.layout import LayoutError, parse_layout
from gcs.payload.register import register_mission
from sim_vehicle.camera import render
from tests.gcs.payload.flights import CAMERA, SPEC, lanes, local_of, plant


@pytest.fixture(scope="module")
def west():
    return plant(seed=4, defects=6)


def test_a_known_offset_is_recovered_within_a_decimetre(west):
    layout = parse_layout(west.layout_doc)
    renderer = render.Renderer(SPEC, west.truth, 4)
    # 2.1 m east, -1.6 m north, drifting 2 cm/s: more than two modules off at the start
    flight = lanes(west, renderer, 3, (2.1, -1.6), drift=(0.02, -0.01), seed=1)
    assert len(flight.rows) >= 30
    regs = register_mission(flight.rows, {1: CAMERA}, layout, images=flight.images)
    assert set(regs) == set(flight.images)
    errors, applied = [], []
    for k, reg in regs.items():
        assert reg.method in ("layout", "neighbours") and reg.heading_deg == 0.0
        x, y = local_of(west, reg.lat, reg.lon)
        tx, ty = flight.true_xy[k]
        errors.append(math.hypot(x - tx, y - ty))
        bx, by = flight.bias[k]
        applied.append(math.hypot(reg.dx_m + bx, reg.dy_m + by))  # correction = -bias
        assert reg.score >= reg.score_gps - 1e-6
    methods = [r.method for r in regs.values()]
    # the images past the row ends see only ground: their shift comes from the others'
    assert 0 < methods.count("neighbours") < methods.count("layout")
    errors = np.array(errors)
    assert np.max(errors) < 0.1, np.round(errors, 3)
    assert np.max(applied) < 0.1
    gps = [math.hypot(*flight.bias[k]) for k in regs]
    assert min(gps) > 2.0  # the GPS alone was off by more than a module


def test_images_off_the_layout_keep_their_gps_position(west):
    layout = parse_layout(west.layout_doc)
    row = {"id": 1, "system": 1, "lat": 50.0, "lon": -4.0, "relative_alt": 20.0,
           "q": [1, 0, 0, 0], "file_path": "/nonexistent.png"}  # fmt: skip
    regs = register_mission([row], {1: CAMERA}, layout)
    assert regs[1].method == "gps" and (regs[1].lat, regs[1].lon) == (50.0, -4.0)


@pytest.mark.parametrize(
    "doc, words",
    [
        ([], "FeatureCollection"),
        ({"type": "FeatureCollection", "features": []}, "no module polygons"),
        ({"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"role": "module", "region": 1, "row": 1},
             "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1e-5, 0], [0, 1e-5],
                                                               [0, 0]]]}}]}, "no table, index"),
        ({"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"role": "module", "region": 1, "row": 1,
                                               "table": 1, "index": 1},
             "geometry": {"type": "Point", "coordinates": [0, 0]}}]}, "not a Polygon"),
        ({"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"role": "module", "region": 1, "row": 1,
                                               "table": 1, "index": 1},
             "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [500, 0], [0, 1],
                                                               [0, 0]]]}}]}, "lon/lat"),
    ],
)  # fmt: skip
def test_a_bad_layout_is_a_clear_error(doc, words):
    with pytest.raises(LayoutError) as e:
        parse_layout(doc)
    assert words in str(e.value) and e.value.http_status == 422


def test_the_layout_raster_puts_each_module_where_it_is():
    """The raster the images are registered against: the cells marked module have the
    module's centroid (within a tenth of a cell on average over grid offsets, any heading),
    so a flight with true GPS is not moved. Pillow fills the pixels a polygon's edges pass
    through; with the cell centres at integers every module came out half a cell south-west
    and every registration moved its image by -0.025 m east and north."""
    from gcs.geo import LocalFrame

    frame = LocalFrame.around([-4.0], [50.0])
    rng = np.random.default_rng(3)
    corners = [(-0.85, -0.5), (0.85, -0.5), (0.85, 0.5), (-0.85, 0.5), (-0.85, -0.5)]
    feats = []
    for k in range(12):
        th, cx, cy = rng.uniform(0, math.pi), 8.0 * k, rng.uniform(-1, 1)
        c, s = math.cos(th), math.sin(th)
        ring = [(cx + u * c - v * s, cy + u * s + v * c) for u, v in corners]
        lonlat = [list(map(float, p)) for p in frame.points_to_wgs84(ring)]
        props = {"role": "module", "region": 1, "row": 1, "table": 1, "index": k}
        geom = {"type": "Polygon", "coordinates": [lonlat]}
        feats.append({"type": "Feature", "geometry": geom, "properties": props})
    layout = parse_layout({"type": "FeatureCollection", "features": feats})
    res, errs, areas = 0.05, [], []
    for poly in layout.polys:
        mx, my = poly.centroid.x, poly.centroid.y
        for _ in range(8):
            x0, y0 = mx - 2.0 + rng.uniform(0, res), my - 2.0 + rng.uniform(0, res)
            r = layout.raster(x0, y0, 80, 80, res)
            ii, jj = np.nonzero(r > 0)
            errs.append((x0 + (jj.mean() + 0.5) * res - mx, y0 + (ii.mean() + 0.5) * res - my))
            areas.append(len(ii) * res * res / poly.area)
    bias = np.mean(errs, axis=0)
    assert np.all(np.abs(bias) < 0.1 * res), bias / res
    assert np.max(np.abs(errs)) < res, np.max(np.abs(errs)) / res
    assert 0.95 < np.mean(areas) < 1.1


def test_the_cell_follows_the_ground_sample_distance():
    from gcs.payload.register import RegisterParams, median_gsd

    p = RegisterParams()
    assert (p.fine_res, p.step_px, p.fit_cells) == (0.1, 3, 2)  # 30-40 m: 0.026-0.035 m/px
    low = p.for_gsd(20.0 / CAMERA.focal_px)  # 20 m: 0.018 m/px
    assert (low.fine_res, low.step_px, low.fit_cells) == (0.05, 2, 4)
    assert p.for_gsd(0.03) == p and p.for_gsd(None) == p
    assert RegisterParams(auto_cell=False).for_gsd(0.018).fine_res == 0.1
    rows = [{"system": 1, "relative_alt": 20.0, "analysis": {}},
            {"system": 1, "relative_alt": 99.0, "analysis": {"gsd_m": 0.02}},
            {"system": 1, "relative_alt": 99.0, "analysis": {"gsd_m": 0.03}}]  # fmt: skip
    assert median_gsd(rows, {1: CAMERA}) == 0.02
    assert median_gsd([], {1: CAMERA}) is None
