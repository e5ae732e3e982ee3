"""MAVLink quadrotor emulator: the paper's dynamics and ASMC behind an autopilot's wire protocol."""

__version__ = "0.1.0"
