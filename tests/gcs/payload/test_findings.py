"""gcs.payload.findings: detections of overlapping synthetic images -> located, merged,
classified findings with regions; evaluate() on hand-made cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.geo import LocalFrame
from gcs.payload.detect import Detection, detect
from gcs.payload.findings import (
    ClassifyParams,
    Observation,
    assign_region,
    build_findings,
    classify,
    evaluate,
    locate,
    merge,
)
from gcs.payload.georef import nadir_quaternion
from gcs.planning.camera import Camera
from gcs.planning.types import Origin
from tests.gcs.payload.test_detect import F_PX, SENSOR_MM, H, Scene, W, four_kinds_scene

CAMERA = Camera("test 640", W, H, SENSOR_MM[0], SENSOR_MM[1], 13.0)
ORIGIN = Origin(lat=50.8342, lon=-0.6052)
FRAME = LocalFrame(ORIGIN)
assert abs(CAMERA.focal_px - F_PX) < 1e-9


def capture(cid, x, y, alt=20.0, heading=0.0, system=1, bias=(0.0, 0.0)):
    """A capture row at local (x, y) (reported with a position error `bias`, metres)."""
    lon, lat = FRAME.to_wgs84(x + bias[0], y + bias[1])
    return {"id": cid, "system": system, "lat": lat, "lon": lon, "relative_alt": alt,
            "q": list(nadir_quaternion(heading)), "_pose": (x, y, alt, heading)}  # fmt: skip


def analysed(scene: Scene, caps, seed=0):
    for k, cap in enumerate(caps):
        img = scene.render(*cap["_pose"], seed=seed + k)
        cap["analysis"] = {
            "detections": [d.to_dict() for d in detect(img, gsd_m=cap["_pose"][2] / F_PX)]
        }
    return caps


def local(f):
    return np.array(FRAME.to_local(f["lon"], f["lat"]))


def test_three_overlapping_images_give_one_finding_per_defect_at_the_right_place():
    scene = four_kinds_scene(angle=0.0)
    # three images 3 m apart along track, the last one turned around
    caps = analysed(scene, [capture(11, 1.0, -4.5), capture(12, 1.0, -1.5),
                            capture(13, 1.0, 1.5, heading=180.0)])  # fmt: skip
    for cap in caps:
        assert len(cap["analysis"]["detections"]) >= 3  # each image sees most defects
    regions = {
        "north": [(-0.61, 50.83422), (-0.60, 50.83422), (-0.60, 50.835), (-0.61, 50.835)],
        "south": [(-0.61, 50.833), (-0.60, 50.833), (-0.60, 50.83422), (-0.61, 50.83422)],
    }
    found = build_findings(caps, CAMERA, regions=regions)
    assert len(found) == len(scene.defects)
    for d in scene.defects:
        truth = np.array(scene.defect_xy(d))
        f = min(found, key=lambda f: np.hypot(*(local(f) - truth)))
        assert np.hypot(*(local(f) - truth)) < 0.1
        assert f["kind"] == d.kind
        _, tlat = FRAME.to_wgs84(*truth)
        assert f["region"] == ("north" if tlat > 50.83422 else "south")
        assert set(f["captures"]) <= {11, 12, 13} and f["detail"]["observations"] >= 2
        assert f["delta_t_k"] == pytest.approx(d.delta_t_k, rel=0.3)
        if d.kind != "soiling":
            assert f["area_m2"] == pytest.approx(scene.defect_area(d), rel=0.35)
        assert f["detail"]["outline"][0] == f["detail"]["outline"][-1]
    assert sum(len(f["captures"]) == 3 for f in found) >= 2
    assert {f["kind"] for f in found} == {"hot_spot", "substring", "hot_module", "soiling"}


@pytest.mark.parametrize("angle", [0.0, 35.0, -70.0])
def test_classification_per_kind_and_row_orientation(angle):
    rng = np.random.default_rng(int(angle) + 100)
    for kind in ("hot_spot", "substring", "hot_module", "soiling"):
        scene = Scene(row_angle_deg=angle, seed=int(angle))
        for idx in (-4, 0, 4):
            dt = {"hot_spot": (8, 30), "substring": (4, 8), "hot_module": (4, 10),
                  "soiling": (1.5, 3)}[kind]  # fmt: skip
            scene.add(kind, row=0, index=idx, line=idx % 2, dt=float(rng.uniform(*dt)), rng=rng)
        cx, cy = np.mean([scene.defect_xy(d) for d in scene.defects], axis=0)
        caps = analysed(scene, [capture(1, cx, cy, heading=float(rng.uniform(0, 360)))])
        found = build_findings(caps, CAMERA)
        assert [f["kind"] for f in found] == [kind] * 3, (kind, found)


def test_position_error_of_the_poses_still_merges():
    scene = four_kinds_scene()
    caps = analysed(scene, [capture(1, 1.0, -3.0, bias=(0.3, -0.2)),
                            capture(2, 1.0, -1.0, bias=(-0.25, 0.3)),
                            capture(3, 2.0, 0.0, heading=90.0, bias=(0.1, 0.1))])  # fmt: skip
    found = build_findings(caps, CAMERA)
    assert len(found) == 4
    for d in scene.defects:
        truth = np.array(scene.defect_xy(d))
        err = min(np.hypot(*(local(f) - truth)) for f in found)
        assert err < 0.45


def test_gsd_and_area_from_the_pose_at_another_altitude():
    scene = four_kinds_scene()
    caps = analysed(scene, [capture(1, 1.0, -1.5, alt=30.0)])
    found = build_findings(caps, CAMERA)
    mod = next(f for f in found if f["kind"] == "hot_module")
    assert mod["area_m2"] == pytest.approx(1.7, rel=0.2)
    assert mod["detail"]["size_m"][0] == pytest.approx(1.7, rel=0.15)


def _obs(cap, x, y, size=0.2, view=0.3):
    lon, lat = FRAME.to_wgs84(x, y)
    det = Detection(u=0, v=0, bbox=(0, 0, 1, 1), area_px=10, area_m2=0.01, peak_dt_k=10,
                    mean_dt_k=8, background_k=300, major_px=5, minor_px=5, elongation=1,
                    orientation_deg=0, fill=1, box_fill=1, touches_border=False)  # fmt: skip
    return Observation(cap, det, lat, lon, 0.02, size, size, [], view)


def test_merge_links_by_distance_and_likeness_never_within_one_capture():
    obs = [_obs(1, 0, 0), _obs(2, 0.3, 0), _obs(3, 0.1, 0.2), _obs(1, 0.7, 0),  # same cap
           _obs(4, 5.0, 5.0), _obs(5, 5.0, 6.6)]  # fmt: skip
    groups = sorted(sorted(o.capture for o in g) for g in merge(obs))
    # the two capture-1 blobs are two defects; 4/5 are 1.6 m apart (> the 1.5 m floor)
    assert groups == [[1], [1, 2, 3], [4], [5]]
    big = [_obs(1, 0, 0, size=3.0), _obs(2, 1.75, 0, size=3.0)]  # 0.6 x 3 m = 1.8 m
    assert len(merge(big)) == 1
    # 1 m apart but 10 K vs 25 K, or 0.02 vs 0.1 m²: two defects, unless one is cut by the border
    hot, faint, wide = _obs(6, 0, 0), _obs(7, 1.0, 0), _obs(8, 0, 1.0)
    faint.detection.peak_dt_k = 25.0
    wide.area_m2 = 0.1
    assert len(merge([hot, faint])) == 2 and len(merge([hot, wide])) == 2
    faint.detection.touches_border = True
    assert len(merge([hot, faint])) == 1
    assert merge([]) == []


def test_a_view_cut_by_the_border_is_part_of_a_whole_never_larger():
    """A border-cut view links a whole view (any ΔT, any smaller area), but a large warm area
    cut by the border does not swallow a small blob of another image: a glint's 0.02 m²
    fragment once merged so with a 1.8 m² cut blob 1.5 m away and became a finding."""
    glint = _obs(1, 0.0, 0.0)  # 0.02 m², 10 K
    cut = _obs(2, 1.5, 0.0, size=2.6)  # 0.6 x 2.6 m reach: within it
    cut.area_m2, cut.detection.peak_dt_k, cut.detection.touches_border = 1.8, 2.0, True
    assert len(merge([glint, cut])) == 2
    whole = _obs(3, 0.0, 0.0, size=1.7)  # a hot module seen whole...
    whole.area_m2 = 1.6
    part = _obs(4, 0.6, 0.0, size=1.0)  # ... and cut by the border in the next image
    part.area_m2, part.detection.peak_dt_k, part.detection.touches_border = 0.7, 3.0, True
    assert len(merge([whole, part])) == 1
    other = _obs(5, 0.4, 0.0, size=1.0)  # two cut views: either may be the smaller part
    other.area_m2, other.detection.touches_border = 0.05, True
    assert len(merge([part, other])) == 1


def test_classify_rules_from_the_params():
    p = ClassifyParams()
    d = _obs(1, 0, 0).detection
    cell = p.module_area_m2 / p.cells
    obs = Observation(1, d, 0, 0, 2 * cell, 0.2, 0.2, [], 0)
    assert classify(obs) == "hot_spot"
    d.peak_dt_k = 2.0
    assert classify(obs) == "soiling"
    d.peak_dt_k, d.elongation, obs.area_m2 = 6.0, 5.0, 0.55
    assert classify(obs) == "substring"
    d.elongation, obs.area_m2 = 1.7, 1.6
    assert classify(obs) == "hot_module"
    d.box_fill = 0.7
    assert classify(obs) == "soiling"
    # module size as a parameter: a 2 m² blob is a module of a 2 x 1 m panel, soiling of 4 x 4
    assert (
        classify(
            Observation(1, d, 0, 0, 2.0, 2, 1, [], 0),
            ClassifyParams(module_long_m=2.0, module_short_m=1.0, hot_module_min_fill=0.5),
        )
        == "hot_module"
    )


def test_regions_from_a_feature_collection_and_shapes():
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "path"},
         "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}},
        {"type": "Feature", "properties": {"region": "r7"},
         "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 0]]]}},
    ]}  # fmt: skip
    assert assign_region(0.2, 0.8, fc) == "r7"
    assert assign_region(0.8, 0.2, fc) is None
    assert (
        assign_region(
            0.5, 0.5, {"a": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 0]]]}}
        )
        == "a"
    )
    assert assign_region(0.5, 0.5, None) is None


def test_locate_puts_the_image_centre_under_the_camera():
    cap = capture(9, 10.0, 20.0, heading=45.0)
    d = _obs(1, 0, 0).detection
    d.u, d.v = W / 2, H / 2
    (o,) = locate([d], cap, CAMERA)
    assert np.hypot(*(np.array(FRAME.to_local(o.lon, o.lat)) - (10.0, 20.0))) < 1e-3
    assert o.view == 0.0 and o.capture == 9
    assert o.area_m2 == pytest.approx(10 * (20.0 / F_PX) ** 2, rel=1e-3)
    # the image top is the heading: v smaller -> 45 deg (north-east) of the camera
    d2 = _obs(1, 0, 0).detection
    d2.u, d2.v = W / 2, H / 2 - 100
    (o2,) = locate([d2], cap, CAMERA)
    dx, dy = np.array(FRAME.to_local(o2.lon, o2.lat)) - (10.0, 20.0)
    assert math.degrees(math.atan2(dx, dy)) == pytest.approx(45.0, abs=0.1)
    assert math.hypot(dx, dy) == pytest.approx(100 * 20.0 / F_PX, rel=1e-3)


def _truth(points):
    return {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "module", "row": 0, "index": 0},
         "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 0]]]}}
    ] + [
        {"type": "Feature", "properties": {"role": "defect", "kind": k, "delta_t_k": 5.0},
         "geometry": {"type": "Point", "coordinates": list(FRAME.to_wgs84(x, y))}}
        for k, x, y in points
    ]}  # fmt: skip


def _finding(kind, x, y):
    lon, lat = FRAME.to_wgs84(x, y)
    return {"kind": kind, "lat": lat, "lon": lon}


def test_evaluate_on_a_hand_made_case():
    truth = _truth([("hot_spot", 0, 0), ("hot_module", 10, 0), ("soiling", 20, 0),
                    ("substring", 30, 0)])  # fmt: skip
    findings = [
        _finding("hot_spot", 0.1, 0.0),  # 0.1 m
        _finding("hot_module", 10.0, 0.3),  # 0.3 m
        _finding("hot_spot", 20.4, 0.0),  # 0.4 m, wrong kind
        _finding("soiling", 50.0, 0.0),  # false positive
        _finding("hot_spot", 0.5, 0.0),  # a second finding at the hot spot: false positive
    ]
    r = evaluate(findings, truth, tolerance_m=1.0)
    assert r["truth"] == 4 and r["findings"] == 5 and r["matched"] == 3
    assert r["recall"] == pytest.approx(0.75)
    assert r["precision"] == pytest.approx(0.6)
    assert r["error_m"]["median"] == pytest.approx(0.3, abs=1e-3)
    assert r["error_m"]["max"] == pytest.approx(0.4, abs=1e-3)
    assert r["error_m"]["p95"] == pytest.approx(0.39, abs=1e-3)
    assert r["confusion"] == {"hot_spot": {"hot_spot": 1}, "hot_module": {"hot_module": 1},
                              "soiling": {"hot_spot": 1}, "substring": {"missed": 1}}  # fmt: skip
    assert r["kind_accuracy"] == pytest.approx(2 / 3)
    assert r["per_kind"]["substring"] == {"truth": 1, "found": 0, "recall": 0.0}
    assert r["per_kind"]["soiling"] == {"truth": 1, "found": 1, "recall": 1.0}
    tight = evaluate(findings, truth, tolerance_m=0.2)
    assert tight["matched"] == 1 and tight["recall"] == 0.25
    empty = evaluate([], _truth([]), 1.0)
    assert (
        empty["recall"] == 1.0 and empty["precision"] == 1.0 and empty["error_m"]["median"] is None
    )
    with pytest.raises(ValueError, match="tolerance_m"):
        evaluate([], truth, 0)


# --- on images rendered by the emulator's camera (sim_vehicle.camera) ----------------------


@pytest.fixture(scope="module")
def rendered_plant():
    from sim_vehicle.camera import plant_io, render
    from sim_vehicle.camera import truth as truth_mod
    from sim_vehicle.camera.spec import CameraSpec

    regions = plant_io.load_regions("Binsted Farm")
    frame = plant_io.plant_frame(regions, 0.0)
    truth = truth_mod.build_truth(plant_io.regions_local(regions, frame), seed=9, n_defects=16)
    spec = CameraSpec("test640", W, H, SENSOR_MM[0], SENSOR_MM[1], 13.0)
    geo = plant_io.truth_geojson(truth, frame)
    return regions, frame, render.Renderer(spec, truth), geo, render


def _shoot(rp, x, y, alt, heading_deg, cid, rng, tilt=0.0):
    _, frame, renderer, _, render = rp
    r = render.euler_to_matrix(tilt, -math.pi / 2 + tilt, math.radians(heading_deg))
    img = renderer.temperature((x, y, alt), r, float(rng.uniform(0, 600)), rng)
    lat, lon, _ = frame.to_global(x, y)
    return img, {"id": cid, "system": 1, "lat": lat, "lon": lon, "relative_alt": alt,
                 "q": list(render.matrix_to_quaternion(r))}  # fmt: skip


def test_emulator_rendered_images_every_defect_found_classified_and_placed(rendered_plant):
    regions, frame, _, geo, _ = rendered_plant
    rng = np.random.default_rng(3)
    caps = []
    defects = [f for f in geo["features"] if f["properties"]["role"] == "defect"]
    assert {d["properties"]["kind"] for d in defects} == {"hot_spot", "hot_module", "substring",
                                                          "soiling"}  # fmt: skip
    for d in defects:  # two overlapping views of each, random heading, 18-26 m up
        lon, lat = d["geometry"]["coordinates"]
        x, y, _ = frame.to_local(lat, lon)
        for _ in range(2):
            alt = float(rng.uniform(18, 26))
            img, cap = _shoot(rendered_plant, x + rng.uniform(-4, 4), y + rng.uniform(-3, 3),
                              alt, float(rng.uniform(0, 360)), len(caps), rng)  # fmt: skip
            dets = detect(img, gsd_m=alt / CAMERA.focal_px)
            cap["analysis"] = {"detections": [t.to_dict() for t in dets]}
            caps.append(cap)
    found = build_findings(caps, CAMERA, regions={str(n): ring for n, ring in regions})
    score = evaluate(found, geo, tolerance_m=0.5)
    assert score["recall"] == 1.0 and score["precision"] == 1.0, score
    assert score["kind_accuracy"] == 1.0, score["confusion"]
    assert score["error_m"]["p95"] < 0.1, score
    assert all(f["region"] is not None for f in found)


def test_emulator_rendered_clean_images_give_no_detection(rendered_plant):
    from shapely.geometry import Polygon

    from sim_vehicle.camera import plant_io
    from sim_vehicle.camera import truth as truth_mod

    regions, frame, renderer, _, render = rendered_plant
    clean = truth_mod.build_truth(plant_io.regions_local(regions, frame), seed=9, n_defects=0)
    rp = (regions, frame, render.Renderer(renderer.spec, clean), None, render)
    rng = np.random.default_rng(8)
    for k in range(12):  # over the regions (and some ground), tilted up to ~3 deg
        ring = regions[k % len(regions)][1]
        c = Polygon([frame.to_local(lat, lon)[:2] for lon, lat in ring]).centroid
        alt = float(rng.uniform(15, 35))
        x, y = c.x + rng.uniform(-20, 20), c.y + rng.uniform(-20, 20)
        tilt = float(rng.normal(0, 0.03))
        img, _ = _shoot(rp, x, y, alt, float(rng.uniform(0, 360)), k, rng, tilt=tilt)
        assert detect(img, gsd_m=alt / CAMERA.focal_px) == [], k


def test_rows_without_ids_or_with_bad_poses():
    scene = four_kinds_scene()
    caps = analysed(scene, [capture(None, 1.0, -3.0), capture(None, 1.0, -1.0)])
    bad = dict(caps[0], id=99, relative_alt=0.0)  # on the ground: cannot be placed
    found = build_findings([*caps, bad], CAMERA)
    assert len(found) == 4 and all(set(f["captures"]) <= {"#0", "#1"} for f in found)
    assert sum(len(f["captures"]) == 2 for f in found) >= 3  # merged across the two rows
    # detection dicts with extra keys (the pipeline adds lat/lon to extra; older rows no
    # box_fill) still load
    d = dict(caps[0]["analysis"]["detections"][0], unknown=1)
    del d["box_fill"]
    assert Detection.from_dict(d).box_fill == min(d["fill"], 1.0)
