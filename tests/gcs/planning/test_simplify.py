"""Waypoint economy: simplified coverage paths keep >= 99.5 % of every region covered."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs.planning.coverage import coverage_fractions
from gcs.planning.patterns import PATTERNS
from gcs.planning.simplify import (
    COVERAGE_FLOOR,
    JOIN_MARGIN,
    simplify_path,
    simplify_region_path,
)
from tests.gcs.planning.strategies import convex_polygons, l_shapes


def test_collinear_points_go_corners_stay():
    path = [(0, 0), (5, 0), (10, 0), (10, 5), (10, 10), (0, 10)]
    out = simplify_path(path, 1e-6)
    assert out.tolist() == [[0, 0], [10, 0], [10, 10], [0, 10]]


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.one_of(convex_polygons(), l_shapes()),
    st.sampled_from(list(PATTERNS)),
    st.floats(3.0, 10.0),
)
def test_simplified_paths_keep_coverage(poly, pattern, lane):
    start = np.asarray(poly.bounds[:2]) - 10.0
    path = np.asarray(PATTERNS[pattern](poly, lane, start, start, "core"))
    before = coverage_fractions({"r": poly}, [path], lane)["r"]
    out, info = simplify_region_path(poly, path, lane)
    after = coverage_fractions({"r": poly}, [out], lane)["r"]
    assert len(out) <= len(path)
    assert np.allclose(out[0], path[0]) and np.allclose(out[-1], path[-1])
    assert after >= min(0.995, before - 0.0005) - 1e-9
    assert info["vertices_after"] == len(out) and info["coverage_after"] == after
    # every kept vertex is a vertex of the original path
    d = np.min(np.linalg.norm(out[:, None] - path[None], axis=2), axis=1)
    assert d.max() < 1e-9


def test_a_detour_the_coverage_can_spare_goes_one_it_needs_stays():
    """A 40 x 10 m strip flown along its axis (l = 10): a detour over the strip itself adds
    nothing and goes; a detour over a 10 x 10 m annex (10 % of the area) stays."""
    from shapely.geometry import Polygon

    strip = Polygon([(0, 0), (40, 0), (40, 10), (0, 10)])
    path = np.array([(0, 5), (10, 5), (10, 8), (12, 8), (10, 5), (40, 5)], float)
    out, info = simplify_region_path(strip, path, 10.0)
    assert info["excursions_dropped"] == 1
    assert out.tolist() == [[0, 5], [40, 5]]
    annexed = Polygon([(0, 0), (40, 0), (40, 10), (25, 10), (25, 20), (15, 20), (15, 10), (0, 10)])
    path = np.array([(0, 5), (20, 5), (20, 15), (20, 5), (40, 5)], float)
    out, info = simplify_region_path(annexed, path, 10.0)
    assert info["excursions_dropped"] == 0
    assert info["coverage_after"] >= 0.995
    assert [20, 15] in out.tolist()


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(convex_polygons(), l_shapes()), st.floats(3.0, 10.0))
def test_simplifying_twice_stays_above_the_floor(poly, lane):
    """The spiral simplifies its paths and the planner simplifies them again for sorties: a
    path at or above the floor (plus the join margin) is never taken below it."""
    start = np.asarray(poly.bounds[:2]) - 10.0
    path = np.asarray(PATTERNS["spiral"](poly, lane, start, start, "core"))
    once, info = simplify_region_path(poly, path, lane)
    _, again = simplify_region_path(poly, once, lane)
    floor = COVERAGE_FLOOR + JOIN_MARGIN
    if info["coverage_before"] >= floor:
        assert info["coverage_after"] >= floor - 1e-9
        assert again["coverage_after"] >= floor - 1e-9
    assert again["coverage_after"] >= min(floor, again["coverage_before"] - 0.0005) - 1e-9
