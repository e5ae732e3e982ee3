"""Sans-IO sortie queues (issue 11): per UAV the sorties still to fly, what a landing means,
when a battery swap is done, and the mission status the queues add up to.

No I/O and no clock of its own: the driver (:mod:`gcs.service.sortie_run`) feeds
:class:`Telemetry` snapshots with ``now`` (monotonic s) and acts on what comes back.

A UAV's queue goes ``ready`` -> ``uploading`` -> ``flying`` -> (landed) ``waiting`` (for its
battery swap, seen in telemetry or confirmed by the operator) -> ``ready`` -> ... -> ``done``,
or ``lost`` (link silent past the grace period, or disarmed away from home). A landing before
the sortie's last waypoint was reached (battery failsafe RTL, operator RTL / land / mode
change) puts the unflown rest, from the last waypoint reached, at the front of the queue as a
new sortie. Waypoints are local ENU metres; distances m; battery percent.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

Point = tuple[float, float]

HOME_RADIUS_M = 30.0  # disarmed within this of its launch point: landed at home
SWAP_PCT = 95.0  # battery at or above this while disarmed at home: swapped (or full anyway)
STATES = ("ready", "uploading", "flying", "waiting", "done", "lost")


@dataclass(frozen=True)
class Telemetry:
    """One look at a vehicle: ``alive`` (its link), ``armed``, ``home_dist_m`` (horizontal,
    None without a position), ``battery_pct`` (None unknown), ``current_item`` (MISSION_CURRENT
    seq), ``mission_state`` (``ACTIVE``, ``COMPLETE``, ...), ``mission_known`` (a MISSION_CURRENT
    was heard: ``current_item`` and ``mission_state`` are the vehicle's, not defaults)."""

    alive: bool
    armed: bool
    home_dist_m: float | None
    battery_pct: float | None
    current_item: int
    mission_state: str = "UNKNOWN"
    mission_known: bool = True


def reached_waypoints(seqs: Sequence[int], max_item: int, complete: bool = False) -> int:
    """How many waypoints of a sortie (mission seqs ``seqs``) were reached when the highest
    current item seen was ``max_item`` (the item flown to: those before it were reached);
    all of them when the mission reported COMPLETE or went past the last one."""
    if complete or (seqs and max_item > seqs[-1]):
        return len(seqs)
    return sum(1 for s in seqs if s < max_item)


def rest_of(waypoints: Sequence[Point], reached: int) -> list[Point]:
    """The unflown rest of a sortie: from the last waypoint reached (the leg after it was
    left unfinished) to the end; [] when every waypoint was reached."""
    if reached >= len(waypoints):
        return []
    return [tuple(p) for p in waypoints[max(reached - 1, 0) :]]


def polyline_m(points: Sequence[Point]) -> float:
    """Length of a polyline (m)."""
    return sum(math.dist(a, b) for a, b in itertools.pairwise(points))


@dataclass
class UAVQueue:
    """The sorties of one UAV. ``k``: the sortie being flown or last flown (1-based, 0 before
    the first); ``n``: how many it has in all (grows with early returns and re-splits)."""

    uav: str
    home: Point
    pending: list[list[Point]]
    grace_s: float = 30.0
    swap_pct: float = SWAP_PCT
    state: str = "ready"
    current: list[Point] | None = None
    seqs: list[int] = field(default_factory=list)
    k: int = 0
    n: int = 0
    reason: str | None = None  # why it waits, or was lost
    max_item: int = 0
    armed_seen: bool = False
    lost_work: list[list[Point]] = field(default_factory=list)
    hold: bool = False  # waits for the operator (a refused start), not for telemetry
    launch: Point | None = None  # where it stood at its last start: it lands there (RTL)
    resumed: bool = False  # restored after a restart: it may have landed while unobserved
    _silent_since: float | None = None
    _unplaced_since: float | None = None  # disarmed, without a position (or mission state) since
    _geo: Any = field(default=None, repr=False, compare=False)  # to_dict's waypoints, cached

    def __post_init__(self) -> None:
        self.pending = [list(map(tuple, p)) for p in self.pending if len(p) > 0]
        self.n = self.n or len(self.pending)

    # -- the life of one sortie ---------------------------------------------------------------
    def begin(self) -> list[Point] | None:
        """The next sortie's waypoints (now ``uploading``), or None (now ``done``)."""
        if not self.pending:
            self.state, self.current = "done", None
            return None
        self.current = self.pending.pop(0)
        self.k += 1
        self.state, self.reason = "uploading", None
        return self.current

    def started(self, seqs: Sequence[int]) -> None:
        """The sortie was uploaded (waypoints at mission seqs ``seqs``) and started."""
        self.state, self.seqs = "flying", list(seqs)
        self.max_item, self.armed_seen, self._silent_since = 0, False, None
        self._unplaced_since = None
        self.resumed = False

    def observe(self, t: Telemetry, now: float) -> str | None:
        """Fold one look at the flying vehicle in; returns ``"complete"`` (landed at home with
        every waypoint reached), ``"early"`` (landed at home before: the rest is queued first),
        ``"lost"`` (:meth:`lose` was called) or None (still flying)."""
        if self.state != "flying":
            return None
        if not t.alive:
            self._silent_since = now if self._silent_since is None else self._silent_since
            if now - self._silent_since >= self.grace_s:
                self.lose(f"link silent for more than {self.grace_s:g} s")
                return "lost"
            return None
        self._silent_since = None
        if t.armed:
            self.armed_seen = True
            self.max_item = max(self.max_item, t.current_item)
            return None
        if not self.armed_seen:
            return None  # not off the ground yet
        # Disarmed. A restart hears the HEARTBEAT and the positions before the vehicle's
        # MISSION_CURRENT (1 Hz): judged before it, a sortie flown to its end while nobody
        # looked came back "early, 0 waypoints reached" and was queued to fly again. Wait for
        # what is missing (a position; after a restart, the mission's state too), as long as
        # for a silent link
        if t.home_dist_m is None or (self.resumed and not t.mission_known):
            self._unplaced_since = now if self._unplaced_since is None else self._unplaced_since
            if now - self._unplaced_since < self.grace_s:
                return None
        if self.resumed:  # landed while nobody looked: its current item says how far it came
            self.max_item = max(self.max_item, t.current_item)
        if t.home_dist_m is None or t.home_dist_m > HOME_RADIUS_M:
            where = "at an unknown place" if t.home_dist_m is None else f"{t.home_dist_m:.0f} m"
            self.lose(f"disarmed away from home ({where} from its launch point)")
            return "lost"
        reached = reached_waypoints(self.seqs, self.max_item, t.mission_state == "COMPLETE")
        rest = rest_of(self.current or [], reached)
        self.state, self.current = "waiting", None
        if len(rest) >= 2:
            self.pending.insert(0, rest)
            self.n += 1
            self.reason = f"came back early ({reached} of {len(self.seqs)} waypoints reached)"
            return "early"
        self.reason = None
        return "complete"

    def refused(self, why: str) -> None:
        """The sortie could not be uploaded or started: back at the front of the queue, and
        the UAV waits for the operator (:meth:`swapped` tries again)."""
        if self.current is not None:
            self.pending.insert(0, self.current)
            self.k -= 1
        self.state, self.current, self.reason, self.hold = "waiting", None, why, True

    def needs_swap(self) -> bool:
        """Waiting on the ground with more to fly."""
        return self.state == "waiting" and bool(self.pending)

    def swap_seen(self, t: Telemetry) -> bool:
        """The battery is back (>= ``swap_pct``) while disarmed at home: ready again."""
        if self.state != "waiting" or self.hold or t.armed or not t.alive:
            return False
        at_home = t.home_dist_m is not None and t.home_dist_m <= HOME_RADIUS_M
        if at_home and t.battery_pct is not None and t.battery_pct >= self.swap_pct:
            self.state, self.reason = "ready", None
            return True
        return False

    def swapped(self) -> None:
        """The operator confirmed the swap (or asks to try a refused start again)."""
        self.state, self.reason, self.hold = "ready", None, False

    def finished(self) -> bool:
        """Nothing more to fly: done, or waiting with an empty queue."""
        return self.state == "done" or (self.state == "waiting" and not self.pending)

    # -- kept across a restart ---------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The queue as JSON (what a restart needs to go on from here; points to the cm). The
        waypoint lists change only when a sortie does: their JSON form is kept (written once a
        second per UAV, a large plant's queue took ~0.1 s each time on the event loop)."""
        return {
            "uav": self.uav, "home": list(self.home), "state": self.state, "k": self.k,
            "n": self.n, "reason": self.reason, "hold": self.hold, "seqs": list(self.seqs),
            "max_item": self.max_item, "armed_seen": self.armed_seen,
            "launch": list(self.launch) if self.launch is not None else None,
            **self._geometry(),
        }  # fmt: skip

    def _geometry(self) -> dict[str, Any]:
        # the lists themselves are the key (held, so that their ids cannot be reused): a
        # sortie's list is replaced, never changed in place
        refs = (self.current, *self.pending, None, *self.lost_work)
        old = self._geo[0] if self._geo is not None else ()
        if len(old) == len(refs) and all(a is b for a, b in zip(old, refs, strict=True)):
            return self._geo[1]

        def pts(p: Sequence[Point]) -> list[list[float]]:
            return [[round(float(x), 2), round(float(y), 2)] for x, y in p]

        out = {
            "current": pts(self.current) if self.current is not None else None,
            "pending": [pts(p) for p in self.pending],
            "lost_work": [pts(p) for p in self.lost_work],
        }
        self._geo = (refs, out)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], grace_s: float = 30.0) -> UAVQueue:
        """A queue from :meth:`to_dict`, to go on after a restart. A flying sortie's start was
        acknowledged, so its vehicle armed: a landing at home is its end even if the armed
        state was never seen."""
        if d.get("state") not in STATES:
            raise ValueError(f"unknown sortie queue state {d.get('state')!r}")

        def pts(p: Iterable[Sequence[float]]) -> list[Point]:
            return [(float(x), float(y)) for x, y in p]

        q = cls(str(d["uav"]), tuple(map(float, d["home"])), [], grace_s)  # type: ignore[arg-type]
        q.pending = [pts(p) for p in d.get("pending") or []]
        q.state, q.k, q.n = str(d["state"]), int(d["k"]), int(d["n"])
        q.reason, q.hold = d.get("reason"), bool(d.get("hold"))
        q.current = pts(d["current"]) if d.get("current") is not None else None
        q.seqs, q.max_item = [int(x) for x in d.get("seqs") or []], int(d.get("max_item") or 0)
        q.armed_seen = bool(d.get("armed_seen")) or q.state == "flying"
        q.lost_work = [pts(p) for p in d.get("lost_work") or []]
        launch = d.get("launch")
        q.launch = (float(launch[0]), float(launch[1])) if launch else None
        q.resumed = q.state == "flying"
        return q

    # -- losing and receiving work ------------------------------------------------------------
    def lose(self, why: str) -> list[list[Point]]:
        """The vehicle is lost: its remaining work (the rest of the current sortie from the
        last waypoint reached, then the queue) is taken from it and returned."""
        work = []
        if self.current is not None and self.state in ("flying", "uploading"):
            reached = reached_waypoints(self.seqs, self.max_item) if self.state == "flying" else 0
            rest = rest_of(self.current, reached)
            if len(rest) >= 2:
                work.append(rest)
        work.extend(self.pending)
        self.pending, self.current = [], None
        self.state, self.reason, self.lost_work = "lost", why, work
        return work

    def add(self, sorties: Iterable[Sequence[Point]]) -> int:
        """Append sorties moved to this UAV; returns how many."""
        new = [list(map(tuple, s)) for s in sorties if len(s) >= 2]
        self.pending.extend(new)
        self.n += len(new)
        if new and self.state == "done":
            self.state = "waiting"  # it has flown: a fresh pack first
        return len(new)


def mission_status(queues: Iterable[UAVQueue]) -> tuple[str, str | None]:
    """(status, reason) the queues add up to: ``flying`` while any vehicle uploads or flies,
    ``waiting`` while work remains and every working vehicle waits (swap or operator),
    ``completed`` when nothing is left, ``failed`` when work is left and no vehicle to fly it."""
    qs = list(queues)
    if any(q.state in ("uploading", "flying", "ready") for q in qs):
        return "flying", None
    waiting = [q for q in qs if q.needs_swap()]
    if waiting:
        names = "; ".join(
            f"{q.uav} (sortie {q.k + 1} of {q.n}): {q.reason if q.hold else 'battery swap'}"
            for q in waiting
        )
        return "waiting", f"waiting for {names}"
    orphaned = [q for q in qs if q.state == "lost" and q.lost_work]
    if orphaned:
        lost = ", ".join(f"{q.uav}: {q.reason}" for q in orphaned)
        return "failed", f"no vehicle left to fly the remaining work ({lost})"
    return "completed", None


def remaining_s(
    q: UAVQueue, speed: float, overhead_s: float, swap_s: float, current_eta_s: float | None = None
) -> float:
    """Seconds until ``q``'s vehicle lands from its last sortie: the current sortie's ETA
    (``current_eta_s``; 0 when on the ground), a swap before each queued sortie, and each
    queued sortie flown at ``speed`` with ``overhead_s`` (climb, landing) added."""
    t = current_eta_s or 0.0
    for wps in q.pending:
        out = math.dist(q.home, wps[0]) + math.dist(wps[-1], q.home)
        t += swap_s + overhead_s + (out + polyline_m(wps)) / speed
    return t
