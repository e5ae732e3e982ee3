"""Assigners split the global route among the UAVs (one module each, one interface).

An assigner is ``assign(route: Route, starts: np.ndarray (k, 2)) -> Assignment``.
"""
