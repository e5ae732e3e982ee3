"""Ground-control station for multi-UAV photovoltaic plant inspection."""

__version__ = "0.1.0"
