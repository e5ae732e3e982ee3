"""A finding is named after the module the camera saw it on (gcs.payload.module_seen): a hot
spot a few centimetres from the gap between two modules, its views placed a little off (as a
registration is, by a tenth of a metre), merges onto the neighbour; the views, which see the
gap as a cool line, name the right one."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.ops import nearest_points

from gcs.payload.detect_types import Detection
from gcs.payload.findings import ClassifyParams, build_findings
from gcs.payload.layout import parse_layout
from gcs.payload.module_seen import module_component, seen_modules
from gcs.payload.modules import footprints_local, screen
from gcs.payload.pipeline import analyse_image
from sim_vehicle.camera import render
from tests.gcs.payload.flights import CAMERA, SPEC, Flight, local_of, plant, shoot

GSD = 0.025


def _two_modules(gap_k: float) -> np.ndarray:
    """Ground 295 K, two 1.0 x 1.7 m modules at 315 K side by side (40 x 68 px each), the
    column between them ``gap_k`` cooler than the glass; a 4 px hot spot on the left one,
    next to the gap."""
    img = np.full((160, 160), 295.0, np.float32)
    img[40:108, 30:70] = 315.0
    img[40:108, 71:111] = 315.0
    img[40:108, 70] = 315.0 - gap_k
    img[70:74, 65:69] += 12.0
    return img


def _spot() -> Detection:
    return Detection(u=67.0, v=72.0, bbox=(65, 70, 69, 74), area_px=16, area_m2=None,
                     peak_dt_k=12.0, mean_dt_k=12.0, background_k=315.0, major_px=4.0,
                     minor_px=4.0, elongation=1.0, orientation_deg=0.0, fill=1.0, box_fill=1.0,
                     touches_border=False)  # fmt: skip


def test_the_module_a_blob_is_on_is_the_glass_inside_the_gaps():
    uv = module_component(_two_modules(8.0), _spot(), GSD, 1.7)
    assert uv is not None
    assert abs(uv[0] - 50.0) < 0.6 and abs(uv[1] - 74.0) < 0.6  # the left module's centre
    # a gap the camera did not resolve joins the two: twice a module, no answer
    assert module_component(_two_modules(0.2), _spot(), GSD, 1.7) is None
    # nor a module cut by the image's edge (its centroid is not the module's), nor a part of
    # the wrong size
    cut = _two_modules(8.0)
    cut[40:108, 0:30] = 315.0
    assert module_component(cut, _spot(), GSD, 1.7 * 30 / 40) is None
    assert module_component(_two_modules(8.0), _spot(), GSD, 3.0) is None


def _by_a_gap(p, lay):
    """(distance m, its module, the neighbour, the defect's layout (x, y)) of the seeded hot
    spot nearest to a neighbouring module of its table."""
    index_of = {ids["index"]: k for k, ids in enumerate(lay.ids)}
    best = None
    for f in p.doc["features"]:
        pr = f["properties"]
        if pr.get("role") != "defect" or pr["kind"] != "hot_spot":
            continue
        k = index_of[pr["module"]]
        x, y = lay.frame.to_local(*f["geometry"]["coordinates"][:2])
        pt = shapely.Point(float(x), float(y))
        for n in map(int, lay.tree.query(lay.polys[k].buffer(0.05))):
            d = lay.polys[n].distance(pt)
            if n != k and (best is None or d < best[0]):
                best = (d, k, n, (float(x), float(y)), f)
    return best


def test_a_hot_spot_by_a_gap_is_named_after_the_module_the_views_saw(tmp_path):
    p = plant(seed=1, defects=12)
    lay = parse_layout(p.layout_doc)
    d, k, n, (x, y), feat = _by_a_gap(p, lay)
    assert d < 0.3, d  # this seed has a hot spot close to a gap
    q = nearest_points(lay.polys[n], shapely.Point(x, y))[0]
    towards = np.array([q.x - x, q.y - y]) / max(d, 1e-9)
    bias = tuple(float(b) for b in towards * (d + 0.1))  # the views placed 0.1 m past the gap
    c = np.asarray(lay.polys[k].exterior.coords)
    edge = max((c[i + 1] - c[i] for i in range(4)), key=np.linalg.norm)  # the long side
    heading = math.atan2(edge[0], edge[1])
    lon, lat = feat["geometry"]["coordinates"][:2]
    ex, ey = local_of(p, lat, lon)
    renderer = render.Renderer(SPEC, p.truth, 1)
    flight, rng = Flight(), np.random.default_rng(3)
    for t, (ox, oy) in enumerate(((-2.5, 0.5), (0.5, 2.0), (2.5, -1.5))):
        shoot(p, renderer, flight, ex + ox, ey + oy, heading, float(t), bias, rng)
    rows = []
    for r in flight.rows:
        path = tmp_path / f"{r['id']}.png"
        path.write_bytes(render.encode_png(flight.images[r["id"]], {"camera": SPEC.as_dict()}))
        r = {**r, "file_path": str(path)}
        rows.append({**r, **analyse_image(path, r, CAMERA)})
    found = build_findings(rows, CAMERA, params=ClassifyParams(merge_min_m=0.6))
    kept, _ = screen(found, footprints_local(rows, {1: CAMERA}, lay), lay)
    spot = [f for f in kept if f["kind"] == "hot_spot"]
    assert len(spot) == 1, [(f["kind"], f["delta_t_k"]) for f in kept]
    assert spot[0]["detail"]["module"] == lay.ids[n]  # by its position: the neighbour
    named, counts = seen_modules(kept, {r["id"]: r for r in rows}, {1: CAMERA}, lay)
    spot = next(f for f in named if f["kind"] == "hot_spot")
    assert spot["detail"]["module"] == lay.ids[k], (spot["detail"], lay.ids[k])
    assert spot["detail"]["module_outline"] == lay.outline(k)
    votes, views = spot["detail"]["module_votes"]
    assert votes >= 2 and votes == views, spot["detail"]["module_votes"]
    assert counts["module_renamed"] >= 1 and counts["module_voted"] >= 1
