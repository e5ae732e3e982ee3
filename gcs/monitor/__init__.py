"""Live fleet state, mission progress, alerts and an async event subscription."""

from gcs.monitor.monitor import Monitor
from gcs.monitor.progress import Progress, progress_along
from gcs.monitor.state import VehicleState, mode_name

__all__ = ["Monitor", "Progress", "VehicleState", "mode_name", "progress_along"]
