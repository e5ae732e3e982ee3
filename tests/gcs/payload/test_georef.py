"""Pixel <-> ground for the camera convention of CONTRACTS.md section 4, by hand-computed
corners, tilts and round trips through LocalFrame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import Polygon

from gcs.geo import LocalFrame
from gcs.payload.georef import (
    GeorefError,
    euler_from_quaternion,
    footprint,
    ground_to_pixel,
    nadir_quaternion,
    pixel_rays,
    pixel_to_ground,
    quaternion_from_euler,
    quaternion_multiply,
    rotation_matrix,
)
from gcs.planning.camera import Camera
from gcs.planning.types import Origin

CAM = Camera("vue", 640, 512, 10.88, 8.704, 13.0)
LAT, LON, ALT = 51.2, -0.8, 40.0
W, H = CAM.footprint(ALT)  # 33.48 m across, 26.78 m along
CORNERS_U = np.array([0.0, 640.0, 640.0, 0.0])  # top-left, top-right, bottom-right, bottom-left
CORNERS_V = np.array([0.0, 0.0, 512.0, 512.0])


def local(lat, lon):
    """(east, north) metres from the camera position."""
    x, y = LocalFrame(Origin(LAT, LON)).to_local(np.asarray(lon), np.asarray(lat))
    return np.asarray(x), np.asarray(y)


def test_level_forward_is_north_and_nadir_rotation():
    assert rotation_matrix((1, 0, 0, 0)) @ [1, 0, 0] == pytest.approx([1, 0, 0])
    r = rotation_matrix(nadir_quaternion(0.0))
    assert r @ [1, 0, 0] == pytest.approx([0, 0, 1])  # optical axis down
    assert r @ [0, 1, 0] == pytest.approx([0, 1, 0])  # image right = east
    assert r @ [0, 0, 1] == pytest.approx([-1, 0, 0])  # image down = south (top = forward)
    ray = pixel_rays(CAM, nadir_quaternion(0.0), 320.0, 256.0)
    assert ray == pytest.approx([0, 0, 1])


def test_nadir_heading_0_corners():
    lat, lon = pixel_to_ground(CAM, nadir_quaternion(0.0), LAT, LON, ALT, CORNERS_U, CORNERS_V)
    e, n = local(lat, lon)
    # top-left = forward-left = north-west ... (w across = east-west, h along = north-south)
    assert e == pytest.approx([-W / 2, W / 2, W / 2, -W / 2], abs=1e-6)
    assert n == pytest.approx([H / 2, H / 2, -H / 2, -H / 2], abs=1e-6)
    assert pytest.approx(33.4769, abs=1e-4) == W


def test_nadir_heading_90_corners():
    lat, lon = pixel_to_ground(CAM, nadir_quaternion(90.0), LAT, LON, ALT, CORNERS_U, CORNERS_V)
    e, n = local(lat, lon)
    # flying east: forward = east, right = south; top-left = forward-left = east-north
    assert e == pytest.approx([H / 2, H / 2, -H / 2, -H / 2], abs=1e-6)
    assert n == pytest.approx([W / 2, -W / 2, -W / 2, W / 2], abs=1e-6)


def test_scalar_in_scalar_out_centre_below_camera():
    lat, lon = pixel_to_ground(CAM, nadir_quaternion(37.0), LAT, LON, ALT, 320.0, 256.0)
    assert isinstance(lat, float) and isinstance(lon, float)
    assert (lat, lon) == pytest.approx((LAT, LON), abs=1e-10)


@pytest.mark.parametrize("tilt_deg", [10.0, 30.0])
def test_tilted_forward_shifts_by_alt_tan(tilt_deg):
    q = quaternion_from_euler(0.0, math.radians(-90.0 + tilt_deg), 0.0)  # looks ahead of nadir
    lat, lon = pixel_to_ground(CAM, q, LAT, LON, ALT, 320.0, 256.0)
    e, n = local(lat, lon)
    assert n == pytest.approx(ALT * math.tan(math.radians(tilt_deg)), abs=1e-6)
    assert e == pytest.approx(0.0, abs=1e-6)
    ring = footprint(CAM, q, LAT, LON, ALT)
    poly = Polygon(np.column_stack(local(*np.asarray(ring)[:, ::-1].T)))
    assert poly.area > W * H  # a tilted image sees a trapezoid larger than the nadir rectangle


def test_vehicle_roll_shifts_body_fixed_footprint_sideways():
    roll = math.radians(8.0)  # right wing down, gimbal fixed to the body
    q = quaternion_multiply(quaternion_from_euler(roll, 0.0, math.radians(90.0)),
                            quaternion_from_euler(0.0, -math.pi / 2, 0.0))  # fmt: skip
    lat, lon = pixel_to_ground(CAM, q, LAT, LON, ALT, 320.0, 256.0)
    e, n = local(lat, lon)
    # right wing down: the belly, and a camera fixed to it, look left: north when heading east
    assert n == pytest.approx(ALT * math.tan(roll), abs=1e-6)
    assert e == pytest.approx(0.0, abs=1e-6)


def test_footprint_ring_closed_ccw_with_area():
    ring = footprint(CAM, nadir_quaternion(25.0), LAT, LON, ALT, edge_samples=3)
    assert ring[0] == ring[-1] and len(ring) == 4 * 4 + 1
    xy = np.column_stack(local(*np.asarray(ring)[:, ::-1].T))
    poly = Polygon(xy)
    assert poly.exterior.is_ccw
    assert poly.area == pytest.approx(W * H, rel=1e-6)


def test_round_trip_with_a_plant_frame():
    frame = LocalFrame(Origin(51.205, -0.81))  # a plant origin ~1 km away
    q = quaternion_from_euler(0.03, math.radians(-80.0), math.radians(200.0))
    u = np.array([0.0, 17.5, 320.0, 639.0, 640.0])
    v = np.array([0.0, 500.0, 256.0, 1.0, 512.0])
    lat1, lon1 = pixel_to_ground(CAM, q, LAT, LON, ALT, u, v)
    lat2, lon2 = pixel_to_ground(CAM, q, LAT, LON, ALT, u, v, frame=frame)
    e1, n1 = local(lat1, lon1)
    e2, n2 = local(lat2, lon2)
    assert np.hypot(e1 - e2, n1 - n2).max() < 1e-4  # same ground points within 0.1 mm
    uu, vv = ground_to_pixel(CAM, q, LAT, LON, ALT, lat1, lon1)
    assert uu == pytest.approx(u, abs=1e-6) and vv == pytest.approx(v, abs=1e-6)
    uu, vv = ground_to_pixel(CAM, q, LAT, LON, ALT, lat2, lon2, frame=frame)
    assert uu == pytest.approx(u, abs=1e-6) and vv == pytest.approx(v, abs=1e-6)


def test_rays_above_horizon_raise_or_clip():
    q = quaternion_from_euler(0.0, math.radians(-10.0), 0.0)  # nearly level: top rows see sky
    with pytest.raises(GeorefError, match="above the horizon"):
        footprint(CAM, q, LAT, LON, ALT)
    ring = footprint(CAM, q, LAT, LON, ALT, max_range=300.0, edge_samples=2)
    e, n = local(*np.asarray(ring)[:, ::-1].T)
    assert np.hypot(e, n).max() == pytest.approx(300.0, rel=1e-6)
    assert n.min() > 0  # all ahead of the vehicle
    with pytest.raises(GeorefError, match="above the ground"):
        pixel_to_ground(CAM, nadir_quaternion(0), LAT, LON, 0.0, 1.0, 1.0)
    with pytest.raises(GeorefError, match="quaternion is zero"):
        pixel_to_ground(CAM, (0, 0, 0, 0), LAT, LON, ALT, 1.0, 1.0)
    with pytest.raises(GeorefError, match="4 finite numbers"):
        pixel_to_ground(CAM, (1, 0, 0), LAT, LON, ALT, 1.0, 1.0)


def test_behind_the_camera_is_nan():
    u, v = ground_to_pixel(CAM, (1, 0, 0, 0), LAT, LON, ALT, [LAT - 0.001], [LON])
    assert np.isnan(u[0]) and np.isnan(v[0])


angles = st.floats(-3.1, 3.1)


@given(angles, st.floats(-1.5, 1.5), angles)
def test_euler_round_trip(roll, pitch, yaw):
    q = quaternion_from_euler(roll, pitch, yaw)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    r2 = rotation_matrix(quaternion_from_euler(*euler_from_quaternion(q)))
    assert r2 == pytest.approx(rotation_matrix(q), abs=1e-9)


def test_euler_gimbal_lock_keeps_the_rotation():
    q = quaternion_from_euler(0.4, -math.pi / 2, 1.0)
    roll, pitch, yaw = euler_from_quaternion(q)
    assert roll == 0.0 and pitch == pytest.approx(-math.pi / 2)
    assert rotation_matrix(quaternion_from_euler(roll, pitch, yaw)) == pytest.approx(
        rotation_matrix(q), abs=1e-7
    )


def test_same_convention_as_the_emulator_renderer():
    """The emulated camera renders every pixel from its ground point (sim_vehicle.camera):
    the GCS must put the same pixel on the same ground point, for any attitude."""
    from gcs.payload.georef import ground_offsets
    from gcs.planning.camera import PRESETS as GCS_PRESETS
    from sim_vehicle.camera.render import Renderer, euler_to_matrix, matrix_to_quaternion
    from sim_vehicle.camera.spec import PRESETS as SIM_PRESETS

    spec = SIM_PRESETS["vuepro640"]
    cam = GCS_PRESETS["vuepro640"]
    assert (spec.width, spec.height, spec.sensor_w_mm, spec.focal_mm) == (
        cam.width_px, cam.height_px, cam.sensor_w_mm, cam.focal_mm)  # fmt: skip
    renderer = Renderer(spec, None)
    for roll, pitch, yaw in [(0.0, -90.0, 0.0), (3.0, -75.0, 130.0), (-5.0, -95.0, -40.0)]:
        r = euler_to_matrix(*np.radians([roll, pitch, yaw]))
        q = matrix_to_quaternion(r)
        assert rotation_matrix(q) == pytest.approx(r, abs=1e-12)
        assert rotation_matrix(quaternion_from_euler(*np.radians([roll, pitch, yaw]))) == (
            pytest.approx(r, abs=1e-12))  # fmt: skip
        x, y, sky = renderer.ground_points((0.0, 0.0, ALT), r)
        assert not sky.any()
        rows, cols = np.array([0, 100, 511]), np.array([0, 320, 639])
        north, east = ground_offsets(cam, q, ALT, cols + 0.5, rows + 0.5)  # pixel centres
        assert east == pytest.approx(x[rows, cols], abs=2e-3)  # the renderer works in float32
        assert north == pytest.approx(y[rows, cols], abs=2e-3)


def test_footprint_orientation_and_position_checks_of_the_shortcuts():
    """georef's own shoelace and position check agree with gcs.planning / gcs.geo's."""
    from gcs.errors import PlanningError
    from gcs.payload import georef as G
    from gcs.planning.geometry import signed_area

    rng = np.random.default_rng(3)
    for _ in range(50):
        x, y = rng.normal(0, 20, 4), rng.normal(0, 20, 4)
        want = signed_area(np.column_stack([x, y]))
        assert G._signed_area(x, y) == pytest.approx(want, rel=1e-12, abs=1e-9)
    G._check_position(-4.2, 50.4)
    G._check_position(np.float64(180.0), -90)
    for lon, lat in [(float("nan"), 50.0), (-4.2, 91.0), (181.0, 0.0), ("x", 1.0), (0.0, np.inf)]:
        with pytest.raises(PlanningError):
            G._check_position(lon, lat)
