"""Proven lower bounds on the mission cost C (PAPER_NOTES 4.4; disk footprint of diameter l).

- A connected path whose footprint covers region R is at least A(R)/l - pi l/4 long.
- Transit: the legs between region visits of the k paths, all rooted at the starts S, form a
  connected graph spanning S and the regions, so their length is at least the MST weight with
  w(Ra, Rb) = max(0, d(Ra, Rb) - l) and w(S, R) = max(0, min_k |p_k - R| - l/2).
- Total: L_tot >= sum A/l - M pi l/4 + T_MST when every gap weight >= pi l/4, else
  sum A/l - k pi l/4 (k curves of total length L cover at most l L + k pi l^2/4).
- Min-max: C >= max(L_tot / k, max_r [w(S, R_r) + A_r/(k l) - pi l/4]).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Polygon


def lower_bound(regions: list[Polygon], starts: np.ndarray, lane_width: float) -> dict:
    """Returns {'lower_bound': LB_C, 'total': LB_tot, 'coverage': sum A/l, 'transit': T_MST}."""
    l = float(lane_width)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    k, m = len(starts), len(regions)
    areas = np.array([r.area for r in regions])
    cov = float((areas / l).sum())
    geoms = np.array(regions, dtype=object)
    pts = shapely.points(starts)
    # w(S, R): nearest start to each region, minus the half footprint.
    d_start = shapely.distance(pts[:, None], geoms[None, :]).min(axis=0) if m else np.array([])
    w_start = np.maximum(0.0, d_start - l / 2)
    graph = nx.Graph()
    graph.add_node(-1)
    for j in range(m):
        graph.add_edge(-1, j, weight=float(w_start[j]))
    if m > 1:
        d_rr = shapely.distance(geoms[:, None], geoms[None, :])
        w_rr = np.maximum(0.0, d_rr - l)
        iu, ju = np.triu_indices(m, 1)
        graph.add_weighted_edges_from(
            zip(iu.tolist(), ju.tolist(), w_rr[iu, ju].tolist(), strict=True)
        )
        w_min = min(float(w_start.min()), float(w_rr[iu, ju].min()))
    else:
        w_min = float(w_start.min()) if m else 0.0
    t_mst = float(nx.minimum_spanning_tree(graph).size(weight="weight")) if m else 0.0
    quarter = math.pi * l / 4
    if w_min >= quarter:
        total = cov - m * quarter + t_mst
    else:
        total = cov - k * quarter
    total = max(0.0, total)
    per_region = (w_start + areas / (k * l) - quarter) if m else np.array([0.0])
    lb = max(total / k, float(per_region.max()), 0.0)
    return {"lower_bound": lb, "total": total, "coverage": cov, "transit": t_mst}
