"""Tracking of a square spiral and a back-and-forth path (Algorithm 1 + controller + wind)."""

import pytest

CASES = [
    ("spiral", "asmc", "none"),
    ("spiral", "asmc", "strong"),
    ("bnf", "asmc", "none"),
    ("bnf", "asmc", "strong"),
]


@pytest.mark.parametrize(("path", "controller", "wind"), CASES)
def test_asmc_tracks_within_half_metre(paths, fly, path, controller, wind):
    r = fly(paths[path], controller, wind, seed=1)
    assert r["rms"] < 0.5, r["rms"]
    assert r["max"] < 1.5
    assert r["cross_track_rms"] < 0.5
    assert r["max_tilt"] < 0.6
    end = r["follower"].waypoints[-1]
    assert abs(r["pos"][-1] - end).max() < 0.5


@pytest.mark.parametrize("path", ["spiral", "bnf"])
def test_pid_bounded_and_asmc_better_in_wind(paths, fly, path):
    # first 60 s of the path in strong wind: enough for several turns and a gust or two
    pid = fly(paths[path], "pid", "strong", seed=2, duration=60.0)
    asmc = fly(paths[path], "asmc", "strong", seed=2, duration=60.0)
    assert pid["rms"] < 1.0 and pid["max"] < 2.5
    assert asmc["rms"] < pid["rms"]
