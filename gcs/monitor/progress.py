"""Mission progress along a planned route: fraction flown, ETA, the remaining part (for a
hand-over to another UAV) and cross-track deviation. Local ENU metres throughout."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

Point = tuple[float, float]


XTRACK_WINDOW = 3  # legs either side of the current one


def _project(p: Point, a: Point, b: Point) -> tuple[float, float]:
    """(t in [0, 1] along a->b, distance of p from the segment)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    seg2 = dx * dx + dy * dy
    t = 0.0 if seg2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / seg2))
    qx, qy = a[0] + t * dx, a[1] + t * dy
    return t, math.hypot(p[0] - qx, p[1] - qy)


@dataclass
class Progress:
    fraction: float  # of the route length flown, 0..1
    flown_m: float
    remaining_m: float
    eta_s: float | None
    cross_track_m: float
    remaining_route: list[Point]  # from the current position on


def progress_along(
    route: Sequence[Point], position: Point, leg: int, speed: float | None = None
) -> Progress:
    """Progress of a vehicle at ``position`` flying leg ``leg`` (towards ``route[leg]``,
    from ``route[leg - 1]``). ``speed`` (m/s) gives the ETA."""
    if len(route) < 2:
        return Progress(1.0, 0.0, 0.0, 0.0, 0.0, [])
    leg = max(1, min(leg, len(route) - 1))
    lengths = [math.dist(route[i - 1], route[i]) for i in range(1, len(route))]
    total = sum(lengths)
    t, _ = _project(position, route[leg - 1], route[leg])
    # Cross-track: distance to the planned path around the current leg (three legs either
    # side): position and current item come in different messages, so near a turn one may
    # already name a later leg while the other is still on an earlier one (more so when the
    # vehicle is fast or simulated faster than real time).
    lo, hi = max(1, leg - XTRACK_WINDOW), min(len(route) - 1, leg + XTRACK_WINDOW)
    xtrack = min(_project(position, route[i - 1], route[i])[1] for i in range(lo, hi + 1))
    flown = sum(lengths[: leg - 1]) + t * lengths[leg - 1]
    remaining = total - flown
    a, b = route[leg - 1], route[leg]
    here = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    eta = remaining / speed if speed and speed > 0 else None
    rest = [tuple(p) for p in route[leg:]]
    remaining_route = rest if math.dist(here, rest[0]) < 1e-9 else [here, *rest]
    return Progress(flown / total if total else 1.0, flown, remaining, eta, xtrack, remaining_route)
