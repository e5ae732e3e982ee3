"""gcs.geo: WGS84 <-> local ENU metres round trips, known distances, range errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod

from gcs.errors import PlanningError
from gcs.geo import LocalFrame, bbox_origin, check_lonlat, to_local, to_wgs84
from gcs.planning.types import Origin

GEOD = Geod(ellps="WGS84")
ORIGIN = Origin(lat=51.3478, lon=1.1027, alt=12.0)  # Owl's Hatch, Kent


def test_origin_maps_to_zero():
    frame = LocalFrame(ORIGIN)
    x, y = frame.to_local(ORIGIN.lon, ORIGIN.lat)
    assert isinstance(x, float) and isinstance(y, float)
    assert abs(x) < 1e-9 and abs(y) < 1e-9


def test_axes_point_east_and_north():
    frame = LocalFrame(ORIGIN)
    x, y = frame.to_local(ORIGIN.lon + 0.001, ORIGIN.lat)
    assert x > 0 and abs(y) < 0.01
    x, y = frame.to_local(ORIGIN.lon, ORIGIN.lat + 0.001)
    assert y > 0 and abs(x) < 1e-9


@pytest.mark.parametrize(
    ("lat", "metres"),
    [(0.0, 110.574), (45.0, 111.132), (51.3478, 111.26)],  # meridian arc per 0.001 deg
)
def test_0001_deg_latitude_is_about_111_m(lat, metres):
    frame = LocalFrame(Origin(lat=lat, lon=0.0))
    _, y = frame.to_local(0.0, lat + 0.001)
    assert y == pytest.approx(metres, abs=0.01)


def test_0001_deg_longitude_shrinks_with_cos_lat():
    frame = LocalFrame(Origin(lat=60.0, lon=10.0))
    x, _ = frame.to_local(10.001, 60.0)
    assert x == pytest.approx(111.32 * math.cos(math.radians(60.0)), rel=5e-3)


@pytest.mark.parametrize(
    ("dlon", "dlat"), [(0.01, 0.0), (0.0, -0.01), (0.007, 0.004), (-0.02, 0.015)]
)
def test_distances_from_origin_are_geodesic(dlon, dlat):
    """Azimuthal equidistant: distance from the origin equals the WGS84 geodesic distance."""
    frame = LocalFrame(ORIGIN)
    lon, lat = ORIGIN.lon + dlon, ORIGIN.lat + dlat
    x, y = frame.to_local(lon, lat)
    _, _, dist = GEOD.inv(ORIGIN.lon, ORIGIN.lat, lon, lat)
    assert math.hypot(x, y) == pytest.approx(dist, abs=1e-6)


def test_distances_between_plant_points_are_true_to_1e_5():
    frame = LocalFrame(ORIGIN)
    a = (ORIGIN.lon - 0.007, ORIGIN.lat - 0.005)
    b = (ORIGIN.lon + 0.008, ORIGIN.lat + 0.004)
    (xa, xb), (ya, yb) = frame.to_local([a[0], b[0]], [a[1], b[1]])
    _, _, dist = GEOD.inv(*a, *b)
    assert math.hypot(xb - xa, yb - ya) == pytest.approx(dist, rel=1e-5)


def test_vectorised_shapes():
    frame = LocalFrame(ORIGIN)
    lons = np.full((3, 4), ORIGIN.lon) + np.linspace(-0.01, 0.01, 12).reshape(3, 4)
    lats = np.full((3, 4), ORIGIN.lat)
    x, y = frame.to_local(lons, lats)
    assert x.shape == (3, 4) and y.shape == (3, 4)
    lon2, lat2 = frame.to_wgs84(x, y)
    np.testing.assert_allclose(lon2, lons, atol=1e-11)
    np.testing.assert_allclose(lat2, lats, atol=1e-11)
    xy = frame.points_to_local([(ORIGIN.lon, ORIGIN.lat, 30.0), (ORIGIN.lon + 0.001, ORIGIN.lat)])
    assert xy.shape == (2, 2)
    ll = frame.points_to_wgs84(xy)
    np.testing.assert_allclose(ll[0], [ORIGIN.lon, ORIGIN.lat], atol=1e-12)


def test_module_functions_match_the_frame():
    x, y = to_local(1.11, 51.35, ORIGIN)
    assert (x, y) == LocalFrame(ORIGIN).to_local(1.11, 51.35)
    lon, lat = to_wgs84(x, y, ORIGIN)
    assert lon == pytest.approx(1.11, abs=1e-12) and lat == pytest.approx(51.35, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    st.floats(-80, 80),
    st.floats(-179, 179),
    st.floats(-5000, 5000),
    st.floats(-5000, 5000),
)
def test_round_trip_local_wgs84_local_within_1mm(lat0, lon0, x, y):
    frame = LocalFrame(Origin(lat=lat0, lon=lon0))
    lon, lat = frame.to_wgs84(x, y)
    x2, y2 = frame.to_local(lon, lat)
    assert math.hypot(x2 - x, y2 - y) < 1e-3


@settings(max_examples=100, deadline=None)
@given(st.floats(-80, 80), st.floats(-179, 179), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_round_trip_wgs84_local_wgs84(lat0, lon0, dlat, dlon):
    frame = LocalFrame(Origin(lat=lat0, lon=lon0))
    lat, lon = lat0 + dlat, lon0 + dlon
    if abs(lon) > 180:
        return
    x, y = frame.to_local(lon, lat)
    lon2, lat2 = frame.to_wgs84(x, y)
    # 1e-8 deg is about 1 mm
    assert abs(lat2 - lat) < 1e-8 and abs(lon2 - lon) < 1e-8


@pytest.mark.parametrize(
    ("lon", "lat", "words"),
    [
        (0.0, 90.5, "latitude 90.5"),
        (0.0, -91.0, "latitude -91"),
        (180.5, 0.0, "longitude 180.5"),
        ([0.0, -200.0], [0.0, 0.0], "longitude -200"),
        (math.nan, 0.0, "finite"),
        (0.0, math.inf, "finite"),
        ("east", 0.0, "numbers"),
    ],
)
def test_out_of_range(lon, lat, words):
    with pytest.raises(PlanningError) as info:
        check_lonlat(lon, lat, field="features[2].start")
    assert info.value.field == "features[2].start"
    assert words in str(info.value)
    with pytest.raises(PlanningError):
        LocalFrame(ORIGIN).to_local(lon, lat)


def test_swapped_lat_lon_hint():
    with pytest.raises(PlanningError, match="order is lon, lat"):
        check_lonlat(51.3, 120.0)


def test_bad_origin_and_non_finite_local():
    with pytest.raises(PlanningError) as info:
        LocalFrame(Origin(lat=95.0, lon=0.0))
    assert info.value.field == "origin"
    with pytest.raises(PlanningError, match="finite"):
        LocalFrame(ORIGIN).to_wgs84(math.nan, 0.0)


def test_bbox_origin_is_the_centre():
    o = bbox_origin([1.0, 1.2, 1.1], [51.0, 51.4, 51.1], alt=5.0)
    assert o == Origin(lat=pytest.approx(51.2), lon=pytest.approx(1.1), alt=5.0)
    assert LocalFrame.around([1.0, 1.2], [51.0, 51.4]).origin.lat == pytest.approx(51.2)


def test_bbox_origin_across_the_antimeridian():
    o = bbox_origin([179.9, -179.9], [0.0, 0.2])
    assert abs(abs(o.lon) - 180.0) < 1e-9
    assert o.lat == pytest.approx(0.1)


def test_bbox_origin_needs_points():
    with pytest.raises(PlanningError):
        bbox_origin([], [])
