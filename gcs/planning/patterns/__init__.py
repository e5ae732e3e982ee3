"""Coverage patterns: one module each, one signature.

``cover(region, lane_width, prev_centroid, prev_point, spiral_finish) -> (m, 2) waypoints``:
``prev_centroid`` is the previous region's centroid (the UAVs' centroid for the first region),
``prev_point`` the last point of the route so far (the same centroid for the first region).
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Callable, Iterator

import numpy as np
from shapely.geometry import Polygon

from gcs.planning.patterns.boustrophedon import boustrophedon
from gcs.planning.patterns.spiral import spiral

Pattern = Callable[[Polygon, float, np.ndarray, np.ndarray, str], np.ndarray]

# True while the region handed to a pattern is a piece of a region less keep-out zones: what
# lies outside it may be a zone, so the spiral tries no chorded outlines there (spiral.py).
STAY_INSIDE = contextvars.ContextVar("stay_inside", default=False)


@contextlib.contextmanager
def inside_only() -> Iterator[None]:
    """Within this block the patterns cover the region they are given as before the chorded
    outlines (no legs over pockets outside it, no simplification inside the pattern)."""
    token = STAY_INSIDE.set(True)
    try:
        yield
    finally:
        STAY_INSIDE.reset(token)


def _spiral(region, lane_width, prev_centroid, prev_point, spiral_finish):
    return spiral(region, lane_width, prev_centroid, prev_point, spiral_finish)


def _boustrophedon(region, lane_width, prev_centroid, prev_point, spiral_finish):
    return boustrophedon(region, lane_width, prev_point)


PATTERNS: dict[str, Pattern] = {"spiral": _spiral, "boustrophedon": _boustrophedon}
