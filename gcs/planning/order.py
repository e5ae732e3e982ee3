"""Visit order of the regions (PAPER_NOTES 2.2): a TSP over the UAVs' centroid and the region
centroids, solved with Christofides (networkx) and opened at the UAVs."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
from networkx.algorithms.approximation import christofides

from gcs.errors import PlanningError

EXACT_MAX_REGIONS = 9


def _open_path_length(nodes: np.ndarray, order: list[int]) -> float:
    seq = nodes[[0, *order]]
    return float(np.linalg.norm(np.diff(seq, axis=0), axis=1).sum())


def visit_order(uav_centroid, centroids, method: str = "christofides") -> list[int]:
    """Indices of ``centroids`` in visit order, as an open path starting at ``uav_centroid``.

    ``christofides``: cycle through node 0 (the UAVs) and the regions, rotated to start at 0;
    of the two edges at node 0 the longer is dropped (the mission does not return).
    ``exact``: brute force over all permutations (at most 9 regions), for ablations.
    """
    pts = np.asarray(centroids, dtype=float).reshape(-1, 2)
    m = len(pts)
    if m <= 1:
        return list(range(m))
    nodes = np.vstack([np.asarray(uav_centroid, dtype=float), pts])
    if method == "exact":
        if m > EXACT_MAX_REGIONS:
            raise PlanningError(
                f"exact visit order is limited to {EXACT_MAX_REGIONS} regions (got {m}); "
                "use order=christofides",
                field="options.order",
            )
        best = min(
            itertools.permutations(range(1, m + 1)),
            key=lambda perm: _open_path_length(nodes, list(perm)),
        )
        return [i - 1 for i in best]
    if method != "christofides":
        raise PlanningError(f"unknown order {method!r}", field="options.order")
    dist = np.linalg.norm(nodes[:, None, :] - nodes[None, :, :], axis=2)
    if m == 2:  # a triangle: both directions are the only candidates
        cycle = [0, 1, 2, 0]
    else:
        graph = nx.Graph()
        n = len(nodes)
        graph.add_weighted_edges_from(
            (i, j, float(dist[i, j])) for i in range(n) for j in range(i + 1, n)
        )
        cycle = christofides(graph, weight="weight")
    cycle = cycle[:-1] if cycle[0] == cycle[-1] else cycle
    k = cycle.index(0)
    rot = cycle[k:] + cycle[:k]  # 0, a, ..., z: drop edge (z, 0) -> 0 a .. z; or (0, a) -> 0 z .. a
    forward, backward = rot[1:], rot[1:][::-1]
    if dist[0, backward[0]] < dist[0, forward[0]] - 1e-12:
        # Dropping (0, a) keeps (z, 0): equivalently start with z and walk backwards.
        chosen = backward
    else:
        chosen = forward
    return [i - 1 for i in chosen]
