"""A faint warm blob at a moving cloud shadow's edge is not a defect: it is warmer than the glass
on one side only (gcs.payload.sides), so the views where it shows do not count as having seen
a defect and the screening rejects it; a real soiling patch is warmer on every side and kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.payload.detect_types import Detection
from gcs.payload.georef import rotation_matrix
from gcs.payload.layout import parse_layout
from gcs.payload.modules import ScreenParams, screen
from gcs.payload.pipeline import analyse_image, inspect_mission
from gcs.payload.sides import side_contrast
from sim_vehicle.camera import render
from sim_vehicle.camera.clutter import build_clutter
from tests.gcs.payload.flights import CAMERA, SPEC, plant


def _disc(u: float, v: float, r: float, dt: float) -> Detection:
    return Detection(u=u, v=v, bbox=(int(u - r), int(v - r), int(u + r) + 1, int(v + r) + 1),
                     area_px=int(math.pi * r * r), area_m2=None, peak_dt_k=dt, mean_dt_k=dt,
                     background_k=300.0, major_px=1.73 * r, minor_px=1.73 * r, elongation=1.0,
                     orientation_deg=0.0, fill=1.05, box_fill=0.79,
                     touches_border=False)  # fmt: skip


def test_a_warm_patch_is_warmer_on_every_side_the_sunny_side_of_a_step_is_not():
    rng = np.random.default_rng(1)
    img = 310.0 + 0.05 * rng.standard_normal((200, 200)).astype(np.float32)
    vv, uu = np.mgrid[0:200, 0:200] + 0.5
    patch = img + 2.5 * (np.hypot(uu - 60, vv - 100) <= 10)
    assert side_contrast(patch, None, _disc(60, 100, 10, 2.5)) == pytest.approx(2.5, abs=0.2)
    # the shade cools the right half by 5 K over 1.5 m (30 px): a blob placed on the sunny
    # side of the edge has glass as warm as itself to its left
    shade = np.clip((uu - 100) / 30 + 0.5, 0, 1)
    step = img - 5.0 * shade
    assert side_contrast(step, None, _disc(80, 100, 8, 1.5)) < 0.3
    # the panel mask: sectors with no panel pixels (a gap, the ground) do not count
    panel = np.ones(img.shape, bool)
    panel[:, :58] = False  # the blob at the module's left edge: the ground beyond is ignored
    cooler = patch.copy()
    cooler[:, :58] = 330.0  # a warm ground strip there (318-335 K): not the module's glass
    assert side_contrast(cooler, panel, _disc(66, 100, 8, 2.5)) > 1.5


# three images of West Kingsmill (seed 1, 12 defects, the emulator's clutter) one second
# apart under a moving cloud shadow's edge, as UAV 2 took them in `gcs bench inspection
# --conditions` (plant-frame x, y m, height m, attitude q, sim time s): its warm sunny
# side showed as "soiling" in two of the three, twice (and once more on another row)
EDGE_VIEWS = [
    (58.535, -33.833, 35.0, (0.20405, 0.67623, -0.20353, 0.67798), 269.464),
    (61.533, -38.349, 35.0, (0.20301, 0.67793, -0.2034, 0.67663), 270.548),
    (64.530, -42.865, 35.0, (0.20431, 0.67935, -0.20586, 0.67406), 271.632),
]


@pytest.fixture(scope="module")
def edge_rows(tmp_path_factory):
    p = plant(seed=1, defects=12)
    renderer = render.Renderer(SPEC, p.truth, 1, build_clutter(p.truth, 1))
    out = tmp_path_factory.mktemp("edge")
    rows = []
    for k, (x, y, h, q, t) in enumerate(EDGE_VIEWS):
        img = renderer.temperature((x, y, h), rotation_matrix(q), t, np.random.default_rng(k))
        lat, lon, _ = p.frame.to_global(x, y)
        path = out / f"{k}.png"
        path.write_bytes(render.encode_png(img, {"camera": SPEC.as_dict()}))
        r = {"id": k + 1, "system": 2, "image_index": k, "lat": lat, "lon": lon,
             "relative_alt": h, "alt": h, "q": list(q), "time_boot_ms": int(t * 1000),
             "file_path": str(path)}  # fmt: skip
        rows.append({**r, **analyse_image(path, r, CAMERA)})
    return p, rows


def test_the_sunny_side_of_a_cloud_shadow_edge_is_rejected(edge_rows, monkeypatch):
    p, rows = edge_rows
    layout = parse_layout(p.layout_doc)
    out = inspect_mission(rows, {}, CAMERA, layout)
    st = out["screening"]
    assert st["one_sided"] >= 2, st  # kept by the share of views alone (2 of 3)
    faint = [f for f in out["findings"] if f["delta_t_k"] < 3.6]
    assert not faint, [(f["kind"], f["delta_t_k"], f["detail"]) for f in faint]
    edge = [r for r in st["rejected"] if r["one_sided"]]
    assert all(r["reason"] == "inconsistent" and r["seen"] == 0 for r in edge), edge
    # the same candidates with the side test off: findings (what the bench counted as false)
    from gcs.payload import modules

    real = modules.ScreenParams
    monkeypatch.setattr(modules, "ScreenParams", lambda **kw: real(min_side_share=-math.inf, **kw))
    naive = inspect_mission(rows, {}, CAMERA, layout)["findings"]
    assert len([f for f in naive if f["delta_t_k"] < 3.6]) >= 2


def test_a_view_where_the_blob_is_one_sided_does_not_count_as_seen():
    """Pure screening: two of three views saw a faint blob, both one-sided: rejected; the same
    finding warmer than the glass on every side in both: kept, seen 2 of 3."""
    from shapely.geometry import box

    from tests.gcs.payload.test_modules import _one_module_layout

    layout = _one_module_layout()
    lon, lat = layout.frame.to_wgs84(0.2, 0.1)
    fps = {1: box(-9, -7, 9, 7), 2: box(-6, -7, 12, 7), 3: box(-12, -7, 6, 7)}
    at = {1: (0, 0), 2: (3, 0), 3: (-3, 0)}

    def finding(shares):
        return {"kind": "soiling", "lat": lat, "lon": lon, "delta_t_k": 2.0, "captures": [1, 2],
                "detail": {"side_share": [[1, shares[0]], [2, shares[1]]]}}  # fmt: skip

    kept, st = screen([finding((-0.3, 0.2))], fps, layout, ScreenParams(), positions=at)
    assert not kept and st["one_sided"] == 1 and st["rejected"][0]["seen"] == 0
    kept, st = screen([finding((0.9, 0.8))], fps, layout, ScreenParams(), positions=at)
    assert len(kept) == 1 and (kept[0]["detail"]["seen"], kept[0]["detail"]["views"]) == (2, 3)
    # one of the two one-sided: 1 of 3 viewpoints saw a defect, too few
    kept, st = screen([finding((0.9, 0.1))], fps, layout, ScreenParams(), positions=at)
    assert not kept and st["rejected"][0]["seen"] == 1 and st["one_sided"] == 1
