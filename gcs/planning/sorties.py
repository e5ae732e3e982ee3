"""Sorties: a UAV's share of the route cut into flights that start and end at its launch point.

Frames and units: local ENU metres, arc length ``s`` along the global route (m), times in s.

A sortie flies ``[s, e]`` of the route: take off and climb (``climb_s``), straight out from the
launch point ``h`` to ``P(s)``, the route to ``P(e)``, straight back, land (``land_s``)::

    duration(s, e) = climb_s + land_s + (|h - P(s)| + (T(e) - T(s)) + |P(e) - h| + F) / speed

Turns (:mod:`gcs.planning.turns`): the autopilot stops at turns of 90 degrees or more and
slows at smaller ones. Each route corner gets its turn penalty as a distance (seconds x speed);
the "time arc" ``T(s) = s + penalties of the corners strictly inside``, so ``T(e) - T(s)`` is
``e - s`` plus the corners flown between. ``F`` bounds the ends: a start from rest at ``h``, a
full stop at ``P(s)`` and at ``P(e)`` (the RTL) and a stop at ``h``: ``3 v / a`` seconds.

It is within endurance when ``duration <= usable_s`` (endurance with the reserve taken off) and
within item capacity when the upload (:mod:`gcs.planning.items`) holds ``<= max_items`` items.

Cutting (:class:`SortieCutter`) is greedy: every sortie is extended as far as both limits allow.
The farthest end ``e(s)`` is non-decreasing in ``s`` (``s - |h - P(s)|`` and ``e + |P(e) - h|``
are non-decreasing, P being 1-Lipschitz), so the greedy cut uses the fewest sorties. The end
is found in closed form: on the route segment ``P0 + t d`` (``|d| = 1``, ``q = P0 - h``),
``t + |q + t d| = R`` gives ``t = (R^2 - |q|^2) / (2 (R + q.d))``. With turns ``T(e) + |P(e) - h|``
stays non-decreasing: inside a segment the closed form is unchanged, a corner is a jump.

Items are bounded per route vertex (a waypoint, its turn image, a section's trigger on and off)
with prefix sums, and the exact count of :func:`gcs.planning.items.item_count` is reported.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs.errors import PlanningError
from gcs.planning.geometry import dedupe
from gcs.planning.items import TURN_DEG, ItemModel, item_count
from gcs.planning.route import Route, polyline_length
from gcs.planning.turns import stop_penalty, vertex_penalties
from gcs.planning.vehicle import VehicleProfile

_EPS = 1e-9
MAX_CANDIDATES = 3000  # cut positions tried by SortieCutter.improve per share


@dataclass
class Sortie:
    """One flight. ``waypoints``: the coverage waypoints (what the upload flies between take-off
    and RTL); ``length``: their polyline length (m); ``transit_out``/``transit_back``: the
    straight legs from and to the launch point (m); ``start_s``/``end_s``: take-off and landing
    on the UAV's timeline (s from the mission start, swaps included); ``energy``: fraction of a
    full pack (None without an endurance)."""

    share: tuple[float, float]
    waypoints: list[tuple[float, float]]
    length: float
    transit_out: float
    transit_back: float
    duration_s: float
    items: int
    energy: float | None
    start_s: float = 0.0
    end_s: float = 0.0

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Sortie:
        """The sortie of its ``to_dict()`` form."""
        return cls(
            tuple(d["share"]), [tuple(p) for p in d["waypoints"]], d["length"],
            d["transit_out"], d["transit_back"], d["duration_s"], d["items"], d.get("energy"),
            d.get("start_s", 0.0), d.get("end_s", 0.0),
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        return {
            "waypoints": [list(p) for p in self.waypoints],
            "length": self.length,
            "duration_s": self.duration_s,
            "items": self.items,
            "energy": self.energy,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "transit_out": self.transit_out,
            "transit_back": self.transit_back,
            "share": list(self.share),
        }


def cut_arcs(route: Route, a: float, b: float) -> np.ndarray:
    """Arc lengths of the waypoints of ``route.cut(a, b, corners_only=True)`` (same points,
    same de-duplication)."""
    a = float(np.clip(a, 0.0, route.length))
    b = float(np.clip(b, a, route.length))
    mask = (route.cum > a) & (route.cum < b)
    if route.corner is not None:
        mask &= route.corner
    arcs = np.concatenate([[a], route.cum[mask], [b]])
    pts = route.point_at(arcs)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    return arcs[keep]


def leg_flags(route: Route, arcs: np.ndarray) -> np.ndarray:
    """Per leg between consecutive ``arcs``: True when it lies on a region's coverage path."""
    if len(arcs) < 2 or len(route.segment_region) == 0:
        return np.zeros(max(len(arcs) - 1, 0), dtype=bool)
    mid = 0.5 * (arcs[:-1] + arcs[1:])
    seg = np.clip(np.searchsorted(route.cum, mid, side="right") - 1, 0, len(route.cum) - 2)
    return route.segment_region[seg] >= 0


def _vertex_weights(route: Route, model: ItemModel) -> np.ndarray:
    """Upper bound on the items route vertex i adds to a sortie flying through it: 1 for a
    corner's waypoint, +1 for its turn image, +2 for the trigger on/off of a section it opens."""
    n = len(route.points)
    corner = np.ones(n, bool) if route.corner is None else route.corner.astype(bool)
    w = corner.astype(float)
    if not model.camera or n < 3:
        return w
    lab = route.segment_region
    cov = lab >= 0
    d = np.diff(route.points, axis=0)
    ln = np.hypot(d[:, 0], d[:, 1])
    u = np.where(ln[:, None] > _EPS, d / np.maximum(ln, _EPS)[:, None], 0.0)
    # direction of the nearest non-zero leg before / after each vertex
    idx = np.where(ln > _EPS, np.arange(len(ln)), -1)
    prev_leg = np.maximum.accumulate(idx)
    nxt = np.where(ln > _EPS, np.arange(len(ln)), len(ln))
    next_leg = np.minimum.accumulate(nxt[::-1])[::-1]
    inner = np.arange(1, n - 1)
    pl, nl = prev_leg[inner - 1], next_leg[inner]
    ok = (pl >= 0) & (nl < len(ln))
    cos = np.where(ok, (u[np.maximum(pl, 0)] * u[np.minimum(nl, len(ln) - 1)]).sum(axis=1), 1.0)
    turn = ok & (cos < np.cos(np.radians(TURN_DEG))) & cov[inner - 1] & cov[inner]
    opens = cov[inner] & ~cov[inner - 1]
    w[inner] += corner[inner] * (turn * (1.0 if model.turn_images else 0.0) + 2.0 * opens)
    return w


def corner_penalties_m(route: Route, profile: VehicleProfile) -> np.ndarray:
    """Per route vertex: the turn penalty (:mod:`gcs.planning.turns`) of the corner the upload
    flies there, as metres at cruise (seconds x speed); 0 at added (collinear) points and at
    both ends. A sortie pays the penalties of the vertices strictly inside its interval."""
    pts = route.points
    corner = np.ones(len(pts), bool) if route.corner is None else route.corner.astype(bool)
    ci = np.flatnonzero(corner)
    pen = np.zeros(len(pts))
    pen[ci] = vertex_penalties(pts[ci], profile.speed, profile.accel) * profile.speed
    return pen


def sortie_stops_m(profile: VehicleProfile) -> float:
    """``F`` as metres at cruise: what every sortie pays for its stops whatever it flies (a
    start from rest at the launch point, a full stop at its first and last route point, a stop
    at the launch point: ``3 v / a`` seconds)."""
    v, a = profile.speed, profile.accel
    return (2.0 * stop_penalty(v, a) + 2.0 * (v / a)) * v


class SortieCutter:
    """Cuts shares of one route into sorties for the UAVs launching at ``homes`` (k, 2) m."""

    def __init__(
        self,
        route: Route,
        homes: np.ndarray,
        profile: VehicleProfile,
        model: ItemModel | None = None,
    ):
        model = model if model is not None else ItemModel()
        self.route, self.profile, self.model = route, profile, model
        self.homes = np.asarray(homes, dtype=float).reshape(-1, 2)
        pts = route.points
        self.dist_v = np.linalg.norm(pts[None, :, :] - self.homes[:, None, :], axis=2)  # (k, n)
        # turn penalties (m) at the corners the upload flies, and their prefix: Q[i] = corners < i
        self.Q = np.concatenate([[0.0], np.cumsum(corner_penalties_m(route, profile))])
        self.fixed_m = sortie_stops_m(profile)
        # reach vertex i (its own penalty not yet paid): non-decreasing along the route
        self.phi = route.cum[None, :] + self.Q[None, :-1] + self.dist_v
        self.seg = np.diff(pts, axis=0)
        self.seg_len = np.diff(route.cum)
        self.W = np.cumsum(_vertex_weights(route, model))
        # items no vertex accounts for: fixed ones, the two end waypoints, a section already
        # open at the start (on + off), the gimbal
        self.item_room = profile.max_items - (model.fixed + 2 + (3 if model.camera else 0))
        self.flight_m = (profile.usable_s - profile.overhead_s) * profile.speed
        # a flight budget beyond this reaches the end of the route from anywhere
        self.big = 2.0 * (route.length + self.Q[-1] + float(self.dist_v.max())) + self.fixed_m + 1.0

    # --- reach -----------------------------------------------------------------------------

    def dist(self, u, s) -> np.ndarray:
        """|h_u - P(s)| (m), broadcasting ``u`` (UAV indices) against ``s`` (arc lengths)."""
        p = self.route.point_at(s)
        return np.linalg.norm(p - self.homes[u], axis=-1)

    def turn_m(self, s, e) -> np.ndarray:
        """Turn time of a sortie flying [s, e] as a distance (m): the corners strictly inside
        and the ends' bound ``F``. Broadcasts s, e."""
        cum = self.route.cum
        inner = self.Q[np.searchsorted(cum, e, side="left")]
        inner = inner - self.Q[np.searchsorted(cum, s, side="right")]
        return self.fixed_m + np.maximum(inner, 0.0)

    def end_within(self, u, s, budget_m) -> np.ndarray:
        """Largest e >= s with |h_u - P(s)| + (e - s) + turns + |P(e) - h_u| <= budget_m (s
        where no e is: the budget does not even reach P(s) and back). Broadcasts u, s, budget_m."""
        u, s, budget = np.broadcast_arrays(np.asarray(u), np.asarray(s, float), budget_m)
        u, s = u.reshape(-1).astype(int), s.reshape(-1)
        budget = np.minimum(budget.reshape(-1).astype(float), self.big)
        cum, pts = self.route.cum, self.route.points
        ds = self.dist(u, s)
        # want T(e) + |P(e) - h| <= c, T counting the corners after s
        c = budget - self.fixed_m - ds + s + self.Q[np.searchsorted(cum, s, side="right")]
        i = np.empty(len(s), dtype=int)
        for uu in np.unique(u):  # phi is non-decreasing per UAV
            m = u == uu
            i[m] = np.searchsorted(self.phi[uu], c[m], side="right") - 1
        full = i >= len(pts) - 1
        ii = np.clip(i, 0, len(self.seg_len) - 1)
        q = pts[ii] - self.homes[u]
        ln = self.seg_len[ii]
        d = self.seg[ii] / np.maximum(ln, _EPS)[:, None]
        r = c - cum[ii] - self.Q[ii + 1]  # vertex ii's penalty paid on its outgoing segment
        den = 2.0 * (r + (q * d).sum(axis=1))
        qq = (q * q).sum(axis=1)
        t = np.where(
            (den > _EPS) & (r * r > qq) & (r > 0), (r * r - qq) / np.maximum(den, _EPS), 0.0
        )
        e = np.where(full, self.route.length, cum[ii] + np.clip(t, 0.0, ln))
        ok = (2.0 * ds + self.fixed_m <= budget + 1e-9) & (i >= 0)
        return np.where(ok, np.maximum(e, s), s)

    def end_items(self, s) -> np.ndarray:
        """Largest e for which the upload of a sortie starting at s surely fits (items)."""
        s = np.asarray(s, float)
        cum = self.route.cum
        i0 = np.searchsorted(cum, s, side="right")  # first vertex strictly after s
        base = np.where(i0 > 0, self.W[np.maximum(i0 - 1, 0)], 0.0)
        j = np.searchsorted(self.W, base + self.item_room, side="right")  # first over budget
        return np.where(j >= len(cum), self.route.length, cum[np.minimum(j, len(cum) - 1)])

    def sortie_end(self, u, s, budget_s=None) -> np.ndarray:
        """End of the longest sortie from s within endurance (or within ``budget_s`` s of
        flight, if less) and within item capacity. Broadcasts u, s, budget_s."""
        flight = np.asarray(self.flight_m)
        if budget_s is not None:
            own = (np.asarray(budget_s, float) - self.profile.overhead_s) * self.profile.speed
            flight = np.minimum(flight, own)
        s = np.asarray(s, float)
        e = self.end_within(u, s, flight).reshape(np.broadcast_shapes(np.shape(u), s.shape))
        return np.minimum(e, self.end_items(s))

    def duration(self, u, s, e) -> np.ndarray:
        """Flight time (s) of UAV(s) ``u`` flying [s, e]: transits, route, turns, climb, landing."""
        dist = self.dist(u, s) + (np.asarray(e) - np.asarray(s)) + self.dist(u, e)
        dist = dist + self.turn_m(s, e)
        return self.profile.overhead_s + dist / self.profile.speed

    def reach_in(self, u, a, T) -> np.ndarray:
        """Farthest route point b such that UAV(s) ``u`` starting their parts at ``a`` fly
        [a, b] in greedy sorties and land from the last one within ``T`` s (``a`` = idle)."""
        u, a = np.broadcast_arrays(np.asarray(u), np.asarray(a, float))
        u, s = u.reshape(-1), a.reshape(-1).copy()
        L = self.route.length
        elapsed = np.zeros_like(s)
        out = s.copy()
        live = np.arange(len(s))
        swap = self.profile.swap_s
        while len(live):
            su, ss = u[live], s[live]
            e = self.sortie_end(su, ss)
            dur = self.duration(su, ss, e)
            fits = elapsed[live] + dur <= T + 1e-9
            stuck = e <= ss + _EPS
            # full sortie
            go = fits & ~stuck
            s[live[go]] = e[go]
            out[live[go]] = e[go]
            elapsed[live[go]] += dur[go] + swap
            # the last, partial one
            part = ~fits & ~stuck
            if part.any():
                lp = live[part]
                ep = self.sortie_end(su[part], ss[part], T - elapsed[lp])
                out[lp] = np.maximum(ss[part], np.minimum(ep, e[part]))
            done = ~go | (s[live] >= L - _EPS)
            live = live[~done]
        return out.reshape(a.shape)

    # --- cutting ---------------------------------------------------------------------------

    def cut(
        self, u: int, a: float, b: float, uav_id: str = "", candidates: int = MAX_CANDIDATES
    ) -> list[tuple[float, float]]:
        """Sorties covering [a, b] for UAV index ``u``: the greedy cut, then the cut points
        moved where they cost the least time (:meth:`improve`, among at most ``candidates``
        positions). PlanningError when a point of the share cannot be reached and returned
        from within the endurance."""
        greedy = self.greedy_cut(u, a, b, uav_id)
        return self.improve(u, greedy, candidates) if len(greedy) > 1 else greedy

    def improve(
        self, u: int, greedy: list[tuple[float, float]], candidates: int = MAX_CANDIDATES
    ) -> list[tuple[float, float]]:
        """The cut of ``greedy``'s interval that takes the least time: a shortest path over
        candidate cut points (route vertices, the greedy cut points), a sortie from x_i to x_j
        costing ``(c0 + sw) v + |h - P(x_i)| + |P(x_j) - h| + turns`` metres, allowed while x_j is
        within the farthest end from x_i (endurance and items). Never slower than greedy
        (its cuts are candidates); falls back to it if a sortie would break a limit."""
        a, b = greedy[0][0], greedy[-1][1]
        cum = self.route.cum
        inner = cum[(cum > a + _EPS) & (cum < b - _EPS)]
        if len(inner) > candidates:
            inner = inner[:: int(np.ceil(len(inner) / candidates))]
        xs = np.unique(np.concatenate([[a, b], inner, [e for _, e in greedy[:-1]]]))
        n = len(xs)
        d = self.dist(u, xs)
        reach = np.minimum(self.sortie_end(np.full(n, u), xs), b)
        last = np.searchsorted(xs, reach + 1e-9, side="right") - 1  # farthest candidate
        w = (self.profile.overhead_s + self.profile.swap_s) * self.profile.speed + self.fixed_m
        # the time arc just before (tm) and just after (tp) each candidate: T(x_j) - T(x_i)
        tm = xs + self.Q[np.searchsorted(cum, xs, side="left")]
        tp = xs + self.Q[np.searchsorted(cum, xs, side="right")]
        prev = _shortest_cut(w + d - tp, d + tm, last)
        if prev[-1] < 0:
            return greedy
        path, j = [], n - 1
        while j > 0:
            path.append((float(xs[prev[j]]), float(xs[j])))
            j = int(prev[j])
        out = path[::-1]
        t_new = sum(float(self.duration(u, s, e)) for s, e in out) + self.profile.swap_s * len(out)
        t_old = sum(float(self.duration(u, s, e)) for s, e in greedy)
        t_old += self.profile.swap_s * len(greedy)
        if t_new > t_old or any(
            float(self.duration(u, s, e)) > self.profile.usable_s + 1e-9 for s, e in out
        ):
            return greedy
        return out

    def greedy_cut(self, u: int, a: float, b: float, uav_id: str = "") -> list[tuple[float, float]]:
        """Greedy sorties covering [a, b]: each as long as the limits allow."""
        out = []
        s = float(a)
        while True:
            e = float(min(b, self.sortie_end(u, s)))
            if e <= s + _EPS and s < b - _EPS:
                far = float(self.dist(u, s))
                raise PlanningError(
                    f"UAV {uav_id or u}: the route point {far:.0f} m from its launch point "
                    f"cannot be flown to and back within the usable endurance "
                    f"({self.profile.usable_s / 60:.1f} min)",
                    "options.vehicle.endurance_min",
                )
            out.append((s, e))
            s = e
            if s >= b - _EPS:
                return out

    def sorties(
        self, u: int, a: float, b: float, uav_id: str = "", single: bool = False
    ) -> list[Sortie]:
        """The sorties of UAV index ``u`` flying [a, b], with figures and timeline
        (``single``: one sortie, not cut: the plan without a vehicle profile)."""
        out = []
        t = 0.0
        for s, e in [(a, b)] if single else self.cut(u, a, b, uav_id):
            arcs = cut_arcs(self.route, s, e)
            pts = dedupe(self.route.point_at(arcs))
            flags = leg_flags(self.route, arcs)
            t_out, t_back = float(self.dist(u, s)), float(self.dist(u, e))
            length = polyline_length(pts)
            turn = float(self.turn_m(s, e))
            dur = float(self.profile.duration_s(t_out + length + t_back + turn))
            items = item_count(pts, flags, self.model)
            wps = [(float(x), float(y)) for x, y in pts]
            out.append(
                Sortie((float(s), float(e)), wps, length, t_out, t_back, dur, items,
                       self.profile.energy(dur), t, t + dur)
            )  # fmt: skip
            t += dur + self.profile.swap_s
        return out


def finish_time(sorties: list[Sortie]) -> float:
    """When the UAV has landed from its last sortie (s); 0 for an idle UAV."""
    return sorties[-1].end_s if sorties else 0.0


def within_limits(s: Sortie, profile: VehicleProfile, tol_s: float = 1e-6) -> bool:
    return s.duration_s <= profile.usable_s + tol_s and s.items <= profile.max_items


def _shortest_cut(g: np.ndarray, c: np.ndarray, last: np.ndarray) -> list[int]:
    """Shortest path over candidates 0..n-1 in route order, from 0 to n-1: an edge i -> j
    (i < j <= ``last[i]``) costs ``g[i] + c[j]``. Returns each candidate's predecessor on its
    shortest path (-1: unreachable). Candidate j takes the cheapest ``best[i] + g[i]`` among the
    i whose reach covers it (a heap; an i whose reach ends before j never covers a later
    candidate, so it is dropped for good): O(n log n), where relaxing every edge is O(n^2).
    Ties go to the earliest i."""
    heap: list[tuple[float, int]] = []
    prev = [-1] * len(g)
    best = 0.0  # best[j] of the candidate just settled
    for j in range(len(g)):
        if j > 0:
            while heap and last[heap[0][1]] < j:
                heapq.heappop(heap)
            if not heap:
                continue  # unreachable: nothing pushed for it
            key, i = heap[0]
            best, prev[j] = key + float(c[j]), i
        if last[j] > j:
            heapq.heappush(heap, (best + float(g[j]), j))
    return prev
