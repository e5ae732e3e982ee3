"""The set-point a controller tracks: desired position, velocity, acceleration and yaw."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Reference:
    """Desired state, world ENU (x east, y north, z up), SI units.

    pos (m), vel (m/s), acc (m/s²) are the x_d, dx_d, ddx_d of the Eq. 5 reference model;
    yaw (rad, from +x east, counter-clockwise; any unwrapped value) and yaw_rate (rad/s).
    """

    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acc: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    yaw_rate: float = 0.0

    def components(self) -> tuple[float, ...]:
        """The 11 controller reference components (see :mod:`.controller`)."""
        (x, y, z), (vx, vy, vz), (ax, ay, az) = self.pos, self.vel, self.acc
        return (
            float(x),
            float(y),
            float(z),
            float(vx),
            float(vy),
            float(vz),
            float(ax),
            float(ay),
            float(az),
            float(self.yaw),
            float(self.yaw_rate),
        )

    @staticmethod
    def hold(pos, yaw: float = 0.0) -> Reference:
        """Hover at ``pos`` with heading ``yaw``."""
        return Reference(pos=tuple(float(v) for v in pos), yaw=float(yaw))
