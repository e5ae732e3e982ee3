"""Mission planning core: pure functions of polygons, UAV starts and options (no I/O).

Entry point: :func:`gcs.planning.planner.plan` (``Scenario -> Plan``).
"""
