"""Flight core of the emulator: quadrotor dynamics, ASMC / PID, Algorithm 1, wind, battery.

Pure simulation (no sockets, no clock, no MAVLink). Frames: world ENU (x east, y north,
z up, metres, ground at z = 0), body FLU; yaw in rad from +x east, counter-clockwise. The
MAVLink adapter converts to NED/FRD at its boundary (helpers in :mod:`.frames`). SI units.

API::

    from sim_vehicle.core import Fleet, Reference, QuadParams, TrajectoryFollower

    fleet = Fleet(n=3, params=QuadParams(), controller="asmc",   # or "pid", or a list
                  wind="medium",            # "none"|"light"|"medium"|"strong", WindPreset, or list
                  seed=0, dt=0.002)
    fleet.reset(i, position=(x, y, z), yaw=0.0)   # landed if z <= 0, else hovering (motors on)
    fleet.set_reference(i, Reference(pos=(x, y, z), vel=(vx, vy, vz), acc=(ax, ay, az),
                                     yaw=psi, yaw_rate=0.0))
    fleet.set_motors_enabled(i, True)             # False: rotors stop; on the ground it sits still
    fleet.step(n_steps=1)                         # advance all vehicles by n_steps * dt
    fleet.t                                       # sim time (s)
    fleet.position(i), fleet.velocity(i)          # ENU m, m/s
    fleet.attitude(i)                             # (roll, pitch, yaw) rad
    fleet.angular_rates(i)                        # body FLU rates (p, q, r) rad/s
    fleet.battery(i)                  # .voltage .current .remaining (0..1) .consumed_mah
    fleet.on_ground(i)                            # bool
    fleet.wind_velocity(i)                        # ENU m/s
    fleet.rotor_speeds(i), fleet.reference(i), fleet.recharge(i), fleet.motors_enabled(i)
    fleet.set_battery(i, remaining=0.4, capacity_mah=None)   # swap / drop; battery_capacity(i)
    fleet.set_gains(i, ASMCGains(...) or PIDGains(...))   # from the next step, vehicle i only
    fleet.gains(i), fleet.controller(i)

    # Algorithm 1: waypoint polyline + cruise speed -> smoothed time-parametrised reference
    tf = TrajectoryFollower(waypoints=[(x0, y0, z0), ...], speed=2.0, t0=fleet.t)
    fleet.follow(i, tf)           # fastest: the fleet pulls tf's reference at every step
    fleet.set_reference(i, tf.reference_at(fleet.t))   # or push it yourself (detaches tf)
    tf.done(fleet.t)              # past the last stamp and the reference settled at the end
    tf = TrajectoryFollower.goto(fleet.position(i), target, speed=5.0, t0=fleet.t)  # go to point

Vehicles do not interact. Where the C extension is built (``_kernel.c``, see :mod:`.compiled`)
a Fleet steps all its ASMC vehicles in one compiled loop, bit for bit the Python flight;
otherwise it runs each vehicle as a plain-float "scalar" group when there are few (fastest for
one vehicle) and as one numpy batch ("vector") for many.
The pure single step is :func:`sim_vehicle.core.dynamics.step` (batch) /
:func:`~sim_vehicle.core.dynamics.step_one`.
"""

from .asmc import ASMCGains
from .battery import BatteryParams, BatteryState
from .fleet import Fleet
from .params import QuadParams
from .pid import PIDGains
from .reference import Reference
from .trajectory import TrajectoryFollower, saturate_heading
from .wind import PRESETS as WIND_PRESETS
from .wind import WindPreset

__all__ = [
    "WIND_PRESETS",
    "ASMCGains",
    "BatteryParams",
    "BatteryState",
    "Fleet",
    "PIDGains",
    "QuadParams",
    "Reference",
    "TrajectoryFollower",
    "WindPreset",
    "saturate_heading",
]
