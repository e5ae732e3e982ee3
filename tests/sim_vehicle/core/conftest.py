"""Shared helpers of the flight-core tests: test paths and a flight recorder."""

from __future__ import annotations

import numpy as np
import pytest

from sim_vehicle.core import Fleet, TrajectoryFollower


def square_spiral(side=40.0, lane=4.0, z=20.0, origin=(0.0, 0.0)):
    """Inward square spiral with half-lane inset (PAPER_NOTES §2.3 geometry on a square)."""
    ox, oy = origin
    pts, prev = [], 0.0
    for i in range(1, int(side / 2 // lane) + 1):
        d = (i - 0.5) * lane
        pts += [(prev, d), (side - d, d), (side - d, side - d), (d, side - d)]
        prev = d
    return [(ox + x, oy + y, z) for x, y in pts]


def boustrophedon(side=40.0, lane=4.0, z=20.0, origin=(0.0, 0.0)):
    """Back-and-forth lanes parallel to x, lane centres at half-lane offsets."""
    ox, oy = origin
    pts = []
    for i in range(int(side // lane)):
        y = (i + 0.5) * lane
        xs = (0.0, side) if i % 2 == 0 else (side, 0.0)
        pts += [(xs[0], y), (xs[1], y)]
    return [(ox + x, oy + y, z) for x, y in pts]


def fly_path(path, controller="asmc", wind="none", seed=0, speed=2.0, duration=None):
    """Fly ``path`` with one vehicle; returns a dict of per-step records and metrics."""
    fleet = Fleet(1, controller=controller, wind=wind, seed=seed)
    fleet.reset(0, path[0], yaw=0.0)
    tf = TrajectoryFollower(path, speed, t0=0.0, initial_yaw=0.0)
    fleet.follow(0, tf)
    t_total = tf.t_end + 5.0 if duration is None else duration
    n = round(t_total / fleet.dt)
    every = 5
    pos, des, tilt, rotors = [], [], 0.0, 0.0
    for _ in range(n // every):
        fleet.step(every)
        pos.append(fleet.position(0))
        des.append(tf.components_at(fleet.t)[0:3])
        r, p, _ = fleet.attitude(0)
        tilt = max(tilt, abs(r), abs(p))
        rotors = max(rotors, *fleet.rotor_speeds(0))
    pos, des = np.array(pos), np.array(des)
    err = np.linalg.norm(pos - des, axis=1)
    return {
        "pos": pos,
        "des": des,
        "rms": float(np.sqrt(np.mean(err**2))),
        "max": float(err.max()),
        "cross_track_rms": float(np.sqrt(np.mean(tf.cross_track(pos) ** 2))),
        "max_tilt": tilt,
        "max_rotor": rotors,
        "fleet": fleet,
        "follower": tf,
    }


@pytest.fixture(scope="session")
def paths():
    return {"spiral": square_spiral(), "bnf": boustrophedon()}


@pytest.fixture(scope="session")
def fly():
    return fly_path
