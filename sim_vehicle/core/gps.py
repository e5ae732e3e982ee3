"""Optional GPS noise: a slowly wandering bias (first-order Gauss-Markov) plus white noise.

Positions are ENU metres. Defaults resemble a consumer GNSS receiver without RTK: about
0.5 m horizontal / 0.8 m vertical bias wandering over ~60 s, plus 0.1 / 0.15 m white noise.
Velocity noise is white (0.05 m/s). Seeded per vehicle; advance with strictly increasing t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GpsNoiseParams:
    sigma_bias_h: float = 0.5
    sigma_bias_v: float = 0.8
    tau_bias: float = 60.0
    sigma_white_h: float = 0.1
    sigma_white_v: float = 0.15
    sigma_vel: float = 0.05


class GpsNoise:
    """Noisy position/velocity fixes for one vehicle."""

    def __init__(self, seed: int = 0, vehicle: int = 0, params: GpsNoiseParams | None = None):
        self.p = params or GpsNoiseParams()
        self.rng = np.random.default_rng([seed, vehicle, 7])
        sb = np.array([self.p.sigma_bias_h, self.p.sigma_bias_h, self.p.sigma_bias_v])
        self.sb = sb
        self.bias = self.rng.standard_normal(3) * sb
        self.t: float | None = None

    def _advance(self, t: float) -> None:
        if self.t is not None and t > self.t:
            a = math.exp(-(t - self.t) / self.p.tau_bias)
            self.bias = a * self.bias + math.sqrt(1.0 - a * a) * self.sb * self.rng.standard_normal(
                3
            )
        self.t = t

    def position(self, true_pos, t: float) -> tuple[float, float, float]:
        """Noisy position fix (m, ENU) at sim time t."""
        self._advance(t)
        p = self.p
        w = self.rng.standard_normal(3) * (p.sigma_white_h, p.sigma_white_h, p.sigma_white_v)
        return tuple(float(v) for v in np.asarray(true_pos, dtype=float) + self.bias + w)

    def velocity(self, true_vel) -> tuple[float, float, float]:
        """Noisy velocity (m/s, ENU)."""
        w = self.rng.standard_normal(3) * self.p.sigma_vel
        return tuple(float(v) for v in np.asarray(true_vel, dtype=float) + w)

    @property
    def eph(self) -> float:
        """Horizontal position accuracy estimate (m, 1 sigma), for GPS_RAW_INT-like reports."""
        return math.hypot(self.p.sigma_bias_h, self.p.sigma_white_h)

    @property
    def epv(self) -> float:
        """Vertical accuracy estimate (m, 1 sigma)."""
        return math.hypot(self.p.sigma_bias_v, self.p.sigma_white_v)
