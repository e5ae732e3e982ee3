"""The assigner interface and the cost model of the paper (Eqs. 10-12)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gcs.planning.route import Route

Share = tuple[float, float] | None  # arc-length interval [a, b] of the route, None = UAV idle


@dataclass
class Assignment:
    """``shares[u]`` is UAV u's interval (UAVs in scenario order). The union of the shares is
    the whole route [0, L]; consecutive shares may touch (a cut waypoint belongs to both)."""

    shares: list[Share]
    info: dict[str, Any] = field(default_factory=dict)


Assigner = Callable[[Route, np.ndarray], Assignment]
