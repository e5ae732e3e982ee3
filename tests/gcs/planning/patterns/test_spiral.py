"""The spiral pattern: Algorithm 2 on convex regions, offset rings on non-convex ones."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from gcs.planning.coverage import coverage_fractions
from gcs.planning.geometry import area_centroid, ring_array
from gcs.planning.patterns.spiral import POCKET_DEPTHS, spiral, spiral_convex
from tests.gcs.planning.strategies import convex_polygons, nonconvex_polygons

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FAR = np.array([-200.0, -200.0])


def _cov(poly, path, l, kind="square"):
    return coverage_fractions({"r": poly}, [path], l, kind)["r"]


def test_rectangle_by_hand():
    """40 x 30 m, l = 5: dc_min = 15 -> 3 rings at insets 2.5, 7.5, 12.5; start at the vertex
    nearest c0 = (0, 0) i.e. (0, 0); ring 1 enters on the last edge's boundary line (x = 0)."""
    rect = Polygon([(0, 0), (40, 0), (40, 30), (0, 30)])
    path = spiral(rect, 5.0, (-10.0, -10.0), (-10.0, -10.0), "none")
    expected = [
        (0, 2.5),
        (37.5, 2.5),
        (37.5, 27.5),
        (2.5, 27.5),  # ring 1
        (2.5, 7.5),
        (32.5, 7.5),
        (32.5, 22.5),
        (7.5, 22.5),  # ring 2 (step-in on x = 2.5)
        (7.5, 12.5),
        (27.5, 12.5),
        (27.5, 17.5),
        (12.5, 17.5),  # ring 3
    ]
    np.testing.assert_allclose(path, expected, atol=1e-9)
    closed = spiral(rect, 5.0, (-10.0, -10.0), (-10.0, -10.0), "close")
    np.testing.assert_allclose(closed[-1], (12.5, 12.5), atol=1e-9)  # last edge flown


def test_optimal_arrange_starts_nearest_previous_centroid():
    rect = Polygon([(0, 0), (40, 0), (40, 30), (0, 30)])
    for c0, corner in [((50, -5), (40, 0)), ((45, 40), (40, 30)), ((-3, 33), (0, 30))]:
        path = spiral(rect, 5.0, c0, c0, "none")
        assert np.linalg.norm(path[0] - np.asarray(corner)) < 5.0 * 0.75


@SETTINGS
@given(convex_polygons(), st.floats(2.0, 8.0))
def test_convex_ring_spacing_is_the_lane_width(poly, l):
    """Every corner of ring i lies at distance (i - 1/2) l from the two edge lines it joins."""
    pts = ring_array(poly)
    c = area_centroid(pts)
    path = spiral_convex(pts, l, c + 500.0, "none")
    edges = np.roll(pts, -1, axis=0) - pts
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
    depth = ((path[:, None, :] - pts[None, :, :]) * normals[None]).sum(axis=2)  # (m, n)
    for d in depth:
        # each waypoint is exactly on the parallels at half-lane insets of some edges
        k = (d / l) + 0.5
        on_lines = np.abs(k - np.round(k)) < 1e-6
        assert on_lines.sum() >= 1 or d.min() < 1e-6
    # consecutive distinct insets differ by exactly l
    levels = np.unique(np.round(depth.min(axis=1) / l - 0.5, 6))
    levels = levels[levels >= 0]
    assert np.allclose(np.diff(levels), 1.0) or len(levels) <= 1


@SETTINGS
@given(convex_polygons(), st.floats(2.0, 8.0), st.sampled_from(["none", "close", "core"]))
def test_convex_waypoints_inside_region(poly, l, finish):
    path = spiral(poly, l, (-50.0, -50.0), (-50.0, -50.0), finish)
    grown = poly.buffer(1e-6 * max(1.0, poly.length))
    assert all(grown.contains(Point(p)) for p in path)


@SETTINGS
@given(convex_polygons(min_angle_deg=60.0), st.floats(2.0, 6.0))
def test_core_finish_covers_convex_regions(poly, l):
    path = spiral(poly, l, FAR, FAR, "core")
    assert _cov(poly, path, l) >= 0.99
    faithful = spiral(poly, l, FAR, FAR, "none")
    assert _cov(poly, faithful, l) <= _cov(poly, path, l) + 1e-9


@pytest.mark.slow  # ~10-20 s: each region tries the chorded outlines too
@SETTINGS
@given(nonconvex_polygons(), st.floats(3.0, 6.0))
def test_nonconvex_regions_are_covered_from_inside(poly, l):
    """Waypoints lie in the region, or over the pockets the chorded outlines span: within the
    region's hull and at most the deepest pocket (POCKET_DEPTHS, lanes) from the region."""
    path = spiral(poly, l, FAR, FAR, "core")
    hull = poly.convex_hull.buffer(1e-3 * l)
    near = poly.buffer(POCKET_DEPTHS[-1] * l)
    assert all(hull.contains(Point(p)) and near.contains(Point(p)) for p in path)
    assert _cov(poly, path, l) >= 0.98
    # not wasteful: on these small shapes (a few rings) at most 60 % above the area bound
    assert LineString(path).length <= 1.6 * poly.area / l + 6 * l


def test_split_offsets_u_shape():
    """A U: the arms are thinner than two lanes, so the rings end in the arms' cores."""
    u = Polygon([(0, 0), (60, 0), (60, 50), (45, 50), (45, 15), (15, 15), (15, 50), (0, 50)])
    path = spiral(u, 5.0, FAR, FAR, "core")
    assert _cov(u, path, 5.0) >= 0.995


def test_thinner_than_a_lane_is_one_pass():
    strip = Polygon([(0, 0), (50, 0), (50, 3), (0, 3)])
    path = spiral(strip, 5.0, (-10.0, 0.0), (-10.0, 0.0), "none")
    assert len(path) == 2
    assert LineString(path).length == pytest.approx(50.0)
    assert _cov(strip, path, 5.0) == pytest.approx(1.0)
