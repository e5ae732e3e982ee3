"""A group of vehicles advanced together on one backend: the inner loop of :class:`Fleet`.

With the scalar backend a group is one vehicle of plain floats; with the vector backend it
is N vehicles whose every component is an (N,) array. One physics step is: controller ->
inverse mixer (rotor limits) -> optional motor lag -> RK4 of the rigid body with rotor speeds
and wind held -> ground contact; every ``wind_every`` steps the wind and the battery update.
"""

from __future__ import annotations

import math

import numpy as np

from .battery import Battery
from .controller import make_controller
from .dynamics import constants, forces, ground_contact_scalar, ground_contact_vector, mix, rk4
from .wind import Wind


class VehicleGroup:
    """State, controller, wind and battery of the vehicles ``ids`` (see module doc)."""

    def __init__(
        self, ids, params, controller, winds, seed, dt, backend, battery, gains, wind_every=10
    ):
        self.ids = list(ids)
        self.n = n = len(self.ids)
        self.B, self.p, self.dt = backend, params, dt
        self.scalar = backend.name == "scalar"
        self.c = constants(params)
        self.alpha = math.exp(-dt / params.motor_tau) if params.motor_tau > 0 else 0.0
        zero = (lambda: 0.0) if self.scalar else (lambda: np.zeros(n))
        self.s = [zero() for _ in range(12)]
        self.w = [zero() for _ in range(4)]
        self.ref = [zero() for _ in range(11)]
        self.enabled = zero()
        self.grounded = True if self.scalar else np.ones(n, dtype=bool)
        self.ctrl = make_controller(controller, n, params, backend, dt, gains)
        self.ctrl.hold = 1.0 if self.scalar else np.ones(n)
        self.wind_every = wind_every
        self.wind = Wind(winds, self.ids, seed, backend, wind_every * dt)
        self.wv = list(self.wind.mean())
        self.battery = Battery(n, backend, battery)
        self.p_acc = zero()
        self.k = 0
        self.steps = 0
        self.followers: dict = {}  # j (None for scalar) -> object with components_at(t)
        self._stack = None  # vector groups: concatenated follower grids, rebuilt on change
        self._stack_dirty = True

    # -- per-vehicle access (j: index in the group, None for a scalar group) --
    def get(self, comps, j) -> tuple[float, ...]:
        if j is None:
            return tuple(float(v) for v in comps)
        return tuple(float(v[j]) for v in comps)

    def state_of(self, j, lo: int, hi: int) -> tuple[float, ...]:
        """State components ``lo:hi`` of vehicle j."""
        return self.get(self.s[lo:hi], j)

    def set_reference(self, j, values) -> None:
        """The 11 reference components of vehicle j."""
        self.put(self.ref, j, values)

    def put(self, comps, j, values) -> None:
        for k, v in enumerate(values):
            if j is None:
                comps[k] = float(v)
            else:
                comps[k][j] = v

    def set_scalar(self, name, j, value) -> None:
        if j is None:
            setattr(self, name, value)
        else:
            getattr(self, name)[j] = value

    def run(self, n_steps: int) -> None:
        """Advance every vehicle of the group by ``n_steps`` physics steps."""
        B, c, h, ctrl = self.B, self.c, self.dt, self.ctrl
        contact = ground_contact_scalar if self.scalar else ground_contact_vector
        alpha, every = self.alpha, self.wind_every
        s, ref, en = self.s, self.ref, self.enabled
        w1, w2, w3, w4 = self.w
        wx, wy, wz = self.wv
        p_acc, k = self.p_acc, self.k
        fol = self.followers
        pull = None
        if fol:
            pull = fol[None].components_at if self.scalar else self._pull_references
        steps = self.steps
        for _ in range(n_steps):
            if pull is not None:
                ref = pull(steps * h) if self.scalar else pull(ref, steps * h)
            c1, c2, c3, c4 = mix(*ctrl.compute(s, ref), c, B)
            if alpha:
                w1 = c1 * en + (w1 - c1 * en) * alpha
                w2 = c2 * en + (w2 - c2 * en) * alpha
                w3 = c3 * en + (w3 - c3 * en) * alpha
                w4 = c4 * en + (w4 - c4 * en) * alpha
            else:
                w1, w2, w3, w4 = c1 * en, c2 * en, c3 * en, c4 * en
            u1, u2, u3, u4, omr = forces(w1, w2, w3, w4, c)
            new = rk4(s, u1, u2, u3, u4, omr, wx, wy, wz, c, B, h)
            s, g = contact(s, new)
            if self.scalar:
                ctrl.hold = 1.0 if g else 0.0
            else:
                ctrl.hold = g.astype(float)
            p_acc = p_acc + (w1 * w1 * w1 + w2 * w2 * w2 + w3 * w3 * w3 + w4 * w4 * w4)
            k += 1
            steps += 1
            if k == every:
                t = steps * h
                wx, wy, wz = self.wind.update(t, s[2], s[3], s[4], s[5])
                self.battery.update(c.d * p_acc / k, k * h)
                p_acc, k = 0.0 * p_acc, 0
        self.s, self.w, self.wv, self.ref = s, [w1, w2, w3, w4], [wx, wy, wz], ref
        self.p_acc, self.k, self.steps = p_acc, k, steps
        self.grounded = ctrl.hold > 0.5

    def attach(self, j, follower) -> None:
        """Vehicle j tracks ``follower.components_at(t)`` from now on (None: detach)."""
        if follower is None:
            self.followers.pop(j, None)
        else:
            self.followers[j] = follower
        self._stack_dirty = True

    def _pull_references(self, ref, t: float):
        """Reference components of the attached followers at sim time t (vector group)."""
        if self._stack_dirty:
            self._build_stack()
        idx, t0, ih, top, off, grid = self._stack
        if grid is None:  # generic followers: ask each one
            rows = np.array([f.components_at(t) for f in self.followers.values()])
        else:  # TrajectoryFollowers: one gather from their concatenated grids
            u = np.clip((t - t0) * ih, 0.0, top)
            k = np.minimum(u.astype(np.int64), top.astype(np.int64) - 1)
            f = (u - k)[:, None]
            r0 = grid[off + k]
            rows = r0 + f * (grid[off + k + 1] - r0)
        for c in range(11):
            ref[c][idx] = rows[:, c]
        return ref

    def _build_stack(self) -> None:
        fol = self.followers
        idx = np.array(list(fol), dtype=np.int64)
        grids = [getattr(f, "grid", None) for f in fol.values()]
        if any(g is None or not hasattr(f, "h") for g, f in zip(grids, fol.values(), strict=True)):
            data = (idx, None, None, None, None, None)
        else:
            sizes = np.array([len(g) for g in grids])
            off = np.concatenate([[0], np.cumsum(sizes)[:-1]])
            t0 = np.array([f.t0 for f in fol.values()])
            ih = np.array([1.0 / f.h for f in fol.values()])
            data = (idx, t0, ih, (sizes - 1).astype(float), off, np.concatenate(grids))
        self._stack = data
        self._stack_dirty = False
