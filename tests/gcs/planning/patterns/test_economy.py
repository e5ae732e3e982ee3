"""Waypoint economy of the spiral on real OSM plants (issue 11): few items, coverage kept.

Items are counted as the upload does with a camera (a waypoint each, a turn image at each turn
over 30 degrees: gcs.planning.items); coverage is measured after simplification, as planned."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon

from gcs.mission.scenario_io import plant_scenario
from gcs.planning.coverage import coverage_fractions
from gcs.planning.items import turn_count
from gcs.planning.patterns import PATTERNS
from gcs.planning.patterns.offsets import offset_levels
from gcs.planning.patterns.rings import chorded_levels
from gcs.planning.planner import build_route
from gcs.planning.simplify import simplify_region_path

FLOOR = 0.995


def _scenario(plant: int, pattern: str = "spiral"):
    return plant_scenario(
        plant, n_uavs=3, camera="boson640", altitude=30.0, overlap=(0.3, 0.6),
        options={"pattern": pattern, "spiral_finish": "core"},
    )  # fmt: skip


def _items(path) -> int:
    return len(path) + turn_count(path)


def test_many_vertex_osm_region_spiral_items_within_1_3_of_back_and_forth():
    """Gelliwern Isaf region 4 (58 vertices: an OSM staircase of table rows), lanes of the
    Boson 640 at 30 m: the spiral needed 117 items (2.66 x back-and-forth) before."""
    sc = _scenario(4)
    region, l = sc.regions[3].shape, sc.lane_width
    assert len(region.exterior.coords) - 1 >= 50
    start = np.asarray(region.bounds[:2]) - 50.0
    out = {}
    for pattern in ("spiral", "boustrophedon"):
        raw = PATTERNS[pattern](region, l, start, start, "core")
        path, info = simplify_region_path(region, raw, l)
        assert info["coverage_after"] >= FLOOR
        assert coverage_fractions({"r": region}, [path], l)["r"] >= FLOOR
        out[pattern] = _items(path)
    assert out["spiral"] <= 1.3 * out["boustrophedon"], out


@pytest.mark.parametrize("plant", [1, 2])
def test_every_region_of_a_bundled_plant_stays_covered_after_simplification(plant):
    """The plan's region paths (spiral, simplified as for sorties) cover >= 99.5 % of every
    region, measured on the paths themselves; and cost fewer items than 1.3 x back-and-forth
    over the plant."""
    items = {}
    for pattern in ("spiral", "boustrophedon"):
        sc = _scenario(plant, pattern)
        order, paths, _ = build_route(sc, simplify=True)
        for idx, path in zip(order, paths, strict=True):
            region = sc.regions[idx].shape
            cov = coverage_fractions({"r": region}, [path], sc.lane_width)["r"]
            assert cov >= FLOOR, (pattern, sc.regions[idx].id, cov)
        items[pattern] = sum(_items(p) for p in paths)
    assert items["spiral"] <= 1.3 * items["boustrophedon"], items


def test_chorded_rings_drop_the_staircase_after_the_first_ring():
    """A 120 x 80 m block whose east side is a staircase of 8 steps 10 m high and 5 m deep
    (pockets deeper than half a lane, so ring 1 follows them): the plain offsets repeat the
    16 step corners on every ring, the chorded rings only on the first."""
    pts = [(0.0, 0.0), (120.0, 0.0)]
    x, y = 120.0, 0.0
    for _ in range(8):
        y += 10.0
        pts.append((x, y))
        x -= 9.0
        pts.append((x, y))
    pts.append((0.0, y))
    block = Polygon(pts)
    levels, children = chorded_levels(block, 12.0)
    plain = offset_levels(block, 12.0, "mitre", 0.02)[0]
    sizes = [len(p.exterior.coords) - 1 for p in levels[1]]
    assert len(levels) >= 3 and len(sizes) == 1 and sizes[0] <= 5  # the steps chorded
    assert len(plain[1][0].exterior.coords) - 1 >= 12  # the plain ring 2 repeats them
    assert len(levels[0][0].exterior.coords) - 1 > 10  # ring 1 still steps (stays inside)
    for lv in range(len(levels) - 1):  # every ring lies inside the one before it
        for i, ring in enumerate(levels[lv]):
            for c in children[lv][i]:
                assert ring.buffer(1e-6).contains(levels[lv + 1][c])
