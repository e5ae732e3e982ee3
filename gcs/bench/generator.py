"""Seeded scenario generator of PAPER_NOTES 4.2 (the benchmark behind Tables I-IV).

Regions depend on (seed, M) only, so a column over k flies the same plant; the starts depend on
(seed, M, k). ``independent=True`` draws every cell on its own, as the paper seems to have done.
"""

from __future__ import annotations

import math

import numpy as np

from gcs.planning.types import UAV, PlanOptions, Region, Scenario


def _zone(rng: np.random.Generator, area: float, block: float) -> np.ndarray:
    """A convex zone of the given area centred on the origin (before rotation)."""
    aspect = rng.uniform(1.0, 1.8)
    a = math.sqrt(area * aspect)
    b = area / a
    cap = 0.8 * block
    if a > cap:  # keep the zone inside its block
        a, b = cap, min(area / cap, cap)
    shape = rng.choice(3, p=[0.4, 0.3, 0.3])
    if shape == 0:  # rectangle
        pts = [(-a / 2, -b / 2), (a / 2, -b / 2), (a / 2, b / 2), (-a / 2, b / 2)]
    elif shape == 1:  # trapezoid: top edge shortened
        cut = rng.uniform(0.05, 0.25) * a
        pts = [
            (-a / 2, -b / 2),
            (a / 2, -b / 2),
            (a / 2 - cut / 2, b / 2),
            (-a / 2 + cut / 2, b / 2),
        ]
    else:  # hexagon: two opposite corners cut
        c = rng.uniform(0.1, 0.3) * min(a, b)
        pts = [
            (-a / 2 + c, -b / 2),
            (a / 2, -b / 2),
            (a / 2, b / 2 - c),
            (a / 2 - c, b / 2),
            (-a / 2, b / 2),
            (-a / 2, -b / 2 + c),
        ]
    p = np.asarray(pts, dtype=float)
    # Rescale to the target area (trapezoid and hexagon lose some), within the block cap.
    x, y = p[:, 0], p[:, 1]
    cur = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    scale = math.sqrt(area / cur)
    scale = min(scale, cap / max(np.ptp(x), np.ptp(y)))
    return p * scale


def gen_scenario(
    seed: int,
    k: int,
    m: int,
    lane_width: float = 2.5,
    block: float = 100.0,
    grid: int | None = None,
    jitter: float = 0.2,
    independent: bool = False,
    options: PlanOptions | None = None,
) -> Scenario:
    """``k`` UAVs within 2 m of each other 10 m south of the plant, ``m`` convex zones of about
    ``l (1000 + 2000 / m)`` m^2 each, one per distinct block of a ``grid x grid`` plant."""
    if grid is None:
        grid = max(3, math.ceil(math.sqrt(m * 1.2)))
    rng = np.random.default_rng([seed, m, k] if independent else [seed, m])
    blocks = rng.choice(grid * grid, size=m, replace=False)
    regions = []
    for j, b in enumerate(blocks):
        centre = np.array([(b % grid + 0.5) * block, (b // grid + 0.5) * block])
        area = lane_width * (1000.0 + 2000.0 / m) * rng.uniform(1 - jitter, 1 + jitter)
        pts = _zone(rng, area, block)
        theta = math.radians(rng.uniform(-15.0, 15.0))
        rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
        poly = pts @ rot.T + centre
        regions.append(Region(f"Z{j + 1}", tuple((float(x), float(y)) for x, y in poly)))
    rng2 = np.random.default_rng([seed, m, k])
    base = np.array([rng2.uniform(0.0, grid * block), -10.0])
    uavs = []
    for i in range(k):
        r = 1.0 * math.sqrt(rng2.uniform())
        alpha = rng2.uniform(0.0, 2 * math.pi)
        p = base + r * np.array([math.cos(alpha), math.sin(alpha)])
        uavs.append(UAV(f"uav{i + 1}", (float(p[0]), float(p[1]))))
    return Scenario(lane_width, tuple(uavs), tuple(regions), None, options or PlanOptions())
