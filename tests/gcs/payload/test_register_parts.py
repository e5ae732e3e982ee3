"""The registration's numerical parts against plain reference implementations (random data)."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.payload import register as reg
from gcs.payload import register_obs as robs
from gcs.payload import register_scores as rs


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_blocks_are_the_block_means_bit_for_bit(k):
    rng = np.random.default_rng(k)
    a = rng.integers(-3, 4, (6 * k, 10 * k)) / rng.integers(1, 4, (6 * k, 10 * k))
    a = a.astype(np.float32)
    ref = a.reshape(6, k, 10, k).mean(axis=(1, 3))
    out = rs.blocks(a, k)
    assert out.dtype == np.float32 and out.shape == (6, 10)
    assert np.array_equal(out, ref)


def _window_max_reference(acc, d):
    """The brute force: every offset of the (2d + 1)^2 window in (a, b) order, strict >."""
    n0, n1 = acc.shape
    best = np.full_like(acc, -np.inf)
    arg = np.zeros(acc.shape, np.int32)
    pad = np.pad(acc, d, constant_values=-np.inf)
    for a in range(-d, d + 1):
        for b in range(-d, d + 1):
            cand = pad[d + a : d + a + n0, d + b : d + b + n1]
            better = cand > best
            best = np.where(better, cand, best)
            arg = np.where(better, (a + d) * (2 * d + 1) + (b + d), arg)
    return best, arg


@pytest.mark.parametrize("d", [1, 2, 4])
def test_window_max_equals_the_brute_force_ties_included(d):
    rng = np.random.default_rng(d)
    for acc in (rng.normal(size=(17, 23)), rng.integers(0, 3, (17, 23)).astype(float)):
        best, arg = rs.window_max(acc, d)
        ref_best, ref_arg = _window_max_reference(acc, d)
        assert np.array_equal(best, ref_best)
        assert np.array_equal(arg, ref_arg)  # the integer case has many ties


def test_the_kept_mask_gives_the_samples_of_the_full_mask(tmp_path):
    rng = np.random.default_rng(5)
    mask = rng.random((61, 83)) > 0.5  # a width that is no multiple of 8
    path = tmp_path / "7.png"
    robs.save_mask(path, mask)
    row = {"id": 7, "file_path": str(path), "analysis": {"size_px": [83, 61]}}
    for s in (2, 3):
        shape, samples = robs.image_samples(row, None, s)
        assert shape == (61, 83)
        assert np.array_equal(samples, mask[s // 2 :: s, s // 2 :: s])


def test_the_kept_mask_reader_equals_np_load_and_falls_back_for_other_arrays(tmp_path):
    rng = np.random.default_rng(6)
    packed = np.packbits(rng.random((37, 90)) > 0.5, axis=1)
    np.save(tmp_path / "a.npy", packed)
    out = robs.load_packed(tmp_path / "a.npy")
    assert out.dtype == np.uint8 and np.array_equal(out, packed)
    other = rng.random((3, 4, 5)).astype(np.float32)  # not a kept mask: np.load reads it
    np.save(tmp_path / "b.npy", other)
    assert np.array_equal(robs.load_packed(tmp_path / "b.npy"), other)
    (tmp_path / "c.npy").write_bytes((tmp_path / "a.npy").read_bytes()[:-5])  # cut short
    with pytest.raises(ValueError):
        robs.load_packed(tmp_path / "c.npy")


def test_local_positions_in_one_call_equal_the_row_by_row_ones():
    from gcs.geo import LocalFrame

    fr = LocalFrame.around([-4.25, -4.24], [50.44, 50.45])
    rows = [{"lon": -4.245, "lat": 50.443}, {"lon": None, "lat": 50.4}, {"lat": 1.0},
            {"lon": "-4.241", "lat": 50.449}]  # fmt: skip
    got = reg._local_positions(rows, fr)
    assert sorted(got) == [0, 3]
    for n in (0, 3):
        assert got[n] == tuple(map(float, fr.to_local(float(rows[n]["lon"]),
                                                      float(rows[n]["lat"]))))  # fmt: skip
    assert reg._local_positions([{"lon": 200.0, "lat": 0.0}], fr) == {}  # out of range


@pytest.mark.parametrize("roll, pitch, heading", [(0.0, -90.0, 0.0), (3.0, -80.0, 37.0)])
def test_the_rays_meet_the_ground_where_georef_puts_the_pixels(roll, pitch, heading):
    import math

    from gcs.payload.georef import GeorefError, ground_offsets, quaternion_from_euler
    from gcs.planning.camera import Camera

    cam = Camera("boson640", 640, 512, 7.68, 6.144, 13.6)
    q = quaternion_from_euler(math.radians(roll), math.radians(pitch), math.radians(heading))
    rays = robs.Rays.of(cam, q, (512, 640), 3)
    east, north = rays.ground(35.0)
    u, v = np.meshgrid(np.arange(1, 640, 3) + 0.5, np.arange(1, 512, 3) + 0.5)
    ref_n, ref_e = ground_offsets(cam, q, 35.0, u, v)  # float64, normalised rays
    assert east.shape == (171, 213) and east.dtype == np.float32
    assert np.abs(east - ref_e).max() < 1e-4 and np.abs(north - ref_n).max() < 1e-4  # metres
    low = quaternion_from_euler(0.0, math.radians(-5.0), 0.0)  # the top rows see the sky
    with pytest.raises(GeorefError):
        robs.Rays.of(cam, low, (512, 640), 3)
    with pytest.raises(GeorefError):
        rays.ground(0.0)


def test_an_observation_bins_each_sample_into_its_cell():
    import math

    from gcs.payload.georef import quaternion_from_euler
    from gcs.payload.register import RegisterParams
    from gcs.planning.camera import Camera

    p = RegisterParams()
    cam = Camera("boson640", 640, 512, 7.68, 6.144, 13.6)
    q = quaternion_from_euler(0.0, -math.pi / 2, 0.4)
    rays = robs.Rays.of(cam, q, (512, 640), p.step_px)
    samples = np.random.default_rng(9).random((171, 213)) > 0.4
    x, y = 103.37, -41.21
    obs = robs.bin_samples(rays, samples, 30.0, x, y, p)
    # the reference: each sample's cell by plain float64 arithmetic, then the mean of +-1
    east, north = rays.ground(30.0)
    j = np.floor((x + east.astype(np.float64)) / p.fine_res).astype(int) - obs.j0
    i = np.floor((y + north.astype(np.float64)) / p.fine_res).astype(int) - obs.i0
    ref_sum = np.zeros(obs.raster.shape)
    ref_n = np.zeros(obs.raster.shape)
    np.add.at(ref_sum, (i, j), np.where(samples, 1.0, -1.0))
    np.add.at(ref_n, (i, j), 1.0)
    ref = ref_sum / np.maximum(ref_n, 1)
    # float32 cell arithmetic: a sample on a cell's edge may fall in the next one
    assert np.mean(np.abs(obs.raster - ref) < 1e-6) > 0.999
    assert obs.i0 % 2 == 0 and obs.j0 % 2 == 0 and obs.raster.shape[0] % 2 == 0


def test_a_mission_with_a_layout_and_no_usable_image_has_no_findings():
    from gcs.payload.pipeline import inspect_mission

    ring = [[-4.2440, 50.4430], [-4.2439, 50.4430], [-4.2439, 50.44302], [-4.2440, 50.44302],
            [-4.2440, 50.4430]]  # fmt: skip
    props = {"role": "module", "region": "A", "row": 1, "table": 1, "index": 1}
    geom = {"type": "Polygon", "coordinates": [ring]}
    doc = {"type": "FeatureCollection",
           "features": [{"type": "Feature", "geometry": geom, "properties": props}]}  # fmt: skip
    out = inspect_mission([], {}, None, doc)
    assert out["findings"] == [] and out["registrations"] == {}
    assert out["screening"] is not None and out["layout"] is not None
