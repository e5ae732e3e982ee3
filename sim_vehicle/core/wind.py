"""Wind: mean wind + Dryden turbulence (MIL-F-8785C, low altitude) + 1-cosine gusts, seeded.

Output is the air velocity in the world ENU frame (m/s; x east, y north, z up), which the
dynamics turn into drag through ``v_rel = v - v_wind`` (PAPER_NOTES §3.4).

* Mean: ``mean_speed`` towards ``mean_heading`` (rad from +x east, counter-clockwise; None ->
  drawn per vehicle from the seed), constant with altitude.
* Dryden, altitude h in ft (clamped to 10..1000 ft): ``L_w = h``,
  ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``, ``sigma_w = 0.1 W20``,
  ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``; airspeed ``V = max(|v_rel|, 2)``.
  u is along the mean-wind heading, v to its left, w up. The filters are realised in
  normalised form (unit-variance states scaled by the sigmas): ``H_u`` as an exact AR(1),
  ``H_v``/``H_w`` as two cascaded first-order lags with the exact Dryden spectrum shape, so
  the stationary standard deviations are the MIL sigmas (the intent of the standard's
  one-sided spectra) and a changing V or h never excites the states. V is the speed relative
  to the mean wind (CHOICE), clipped to 2..30 m/s.
* Gusts: ``g(t) = V_m/2 (1 - cos(pi tau/T_g))`` during the rise, ``V_m`` for ``T_hold``,
  then the mirror-image decay; onsets Poisson with rate ``gust_rate`` (1/s), horizontal,
  direction uniform.

The model is updated every ``every`` physics steps (Ts = every*dt, default 20 ms): the
turbulence bandwidth (V/L < 1 rad/s) is far below 25 Hz, so the updates are exact in
distribution and cost 1/10 of a per-step update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

FT = 0.3048
SQRT3 = math.sqrt(3.0)
INV_SQRT2 = 1.0 / math.sqrt(2.0)
NOISE_BLOCK = 512


@dataclass(frozen=True)
class WindPreset:
    """Wind parameters: mean (m/s, rad), turbulence W20 (m/s), gusts (m/s, s, 1/s)."""

    mean_speed: float = 0.0
    mean_heading: float | None = None
    w20: float = 0.0
    gust_amplitude: float = 0.0
    gust_rise: float = 3.0
    gust_hold: float = 2.0
    gust_rate: float = 1.0 / 30.0

    def scaled(self, k: float) -> WindPreset:
        """The same wind with mean, turbulence and gust amplitudes multiplied by ``k``."""
        return replace(
            self,
            mean_speed=self.mean_speed * k,
            w20=self.w20 * k,
            gust_amplitude=self.gust_amplitude * k,
        )


PRESETS = {
    "none": WindPreset(),
    "light": WindPreset(mean_speed=1.0, w20=2.5, gust_amplitude=1.5),
    "medium": WindPreset(mean_speed=2.0, w20=5.0, gust_amplitude=3.0),
    "strong": WindPreset(mean_speed=2.0, w20=10.0, gust_amplitude=6.0),
}


def resolve(wind) -> WindPreset:
    """A preset name or a :class:`WindPreset` -> :class:`WindPreset`."""
    if isinstance(wind, WindPreset):
        return wind
    try:
        return PRESETS[wind]
    except KeyError:
        raise ValueError(f"unknown wind {wind!r}; choose one of {sorted(PRESETS)}") from None


def dryden_scales(h_m, w20, B):
    """MIL-F-8785C low-altitude scale lengths (m) and sigmas (m/s) at altitude ``h_m`` (m).

    Returns ``(L_u, L_w, sigma_u, sigma_w)``; L_v = L_u and sigma_v = sigma_u.
    """
    h = B.clip(h_m / FT, 10.0, 1000.0)
    k = 0.177 + 0.000823 * h
    lu = h / k**1.2 * FT
    lw = h * FT
    sw = 0.1 * w20
    return lu, lw, sw / k**0.4, sw


class Wind:
    """Wind state of ``n`` vehicles (indices ``ids`` in the fleet) on one backend."""

    def __init__(self, presets, ids, seed: int, backend, ts: float):
        self.B, self.ts, self.ids = backend, ts, list(ids)
        self.scalar = backend.name == "scalar"
        self.presets = [resolve(p) for p in presets]
        n = len(self.ids)
        self.active = any(p != PRESETS["none"] for p in self.presets)
        self._rng = [np.random.default_rng([seed, i, 1]) for i in self.ids]
        self._gust_rng = [np.random.default_rng([seed, i, 2]) for i in self.ids]
        heads = []
        for i, p in zip(self.ids, self.presets, strict=True):
            h = p.mean_heading
            if h is None:
                h = float(np.random.default_rng([seed, i, 3]).uniform(-math.pi, math.pi))
            heads.append(h)
        arr = np.array
        self.ch = arr([math.cos(h) for h in heads])
        self.sh = arr([math.sin(h) for h in heads])
        self.w0 = arr([p.mean_speed for p in self.presets])
        self.w20 = arr([p.w20 for p in self.presets])
        self.t_g = arr([p.gust_rise for p in self.presets])
        self.t_h = arr([p.gust_hold for p in self.presets])
        # gust schedule: onset, amplitude components
        self.g0 = np.zeros(n)
        self.gx = np.zeros(n)
        self.gy = np.zeros(n)
        self.gend = np.zeros(n)
        self.tu = np.zeros(n)
        self.tv = np.zeros((2, n))
        self.tw = np.zeros((2, n))
        self._block = None
        self._k = NOISE_BLOCK
        if self.scalar:
            for name in ("ch", "sh", "w0", "w20", "t_g", "t_h", "g0", "gx", "gy", "gend", "tu"):
                setattr(self, name, float(getattr(self, name)[0]))
            self.tv = [0.0, 0.0]
            self.tw = [0.0, 0.0]
        for j in range(n):
            self._next_gust(j, 0.0)
        self.vx, self.vy, self.vz = self.mean()

    def mean(self):
        return self.w0 * self.ch, self.w0 * self.sh, 0.0 * self.w0

    def _set(self, name, j, v):
        if self.scalar:
            setattr(self, name, v)
        else:
            getattr(self, name)[j] = v

    def _next_gust(self, j: int, after: float) -> None:
        p, rng = self.presets[j], self._gust_rng[j]
        if p.gust_amplitude <= 0.0 or p.gust_rate <= 0.0:
            g0 = math.inf
        else:
            g0 = after + float(rng.exponential(1.0 / p.gust_rate))
        beta = float(rng.uniform(-math.pi, math.pi))
        self._set("g0", j, g0)
        self._set("gx", j, p.gust_amplitude * math.cos(beta))
        self._set("gy", j, p.gust_amplitude * math.sin(beta))
        self._set("gend", j, g0 + 2.0 * p.gust_rise + p.gust_hold)

    def _noise(self):
        if self._k >= NOISE_BLOCK:
            blocks = [r.standard_normal((NOISE_BLOCK, 3)) for r in self._rng]
            if self.scalar:
                self._block = blocks[0].tolist()
            else:
                self._block = np.stack(blocks, axis=1)  # (block, n, 3)
            self._k = 0
        k = self._k
        self._k += 1
        return self._block[k]

    def update(self, t: float, z, vx, vy, vz):
        """Advance by Ts to sim time ``t`` for vehicles at altitude z (m) with velocity v."""
        if not self.active:
            return self.vx, self.vy, self.vz
        B = self.B
        n = self._noise()
        n0, n1, n2 = (n[0], n[1], n[2]) if self.scalar else n.T
        # airspeed relative to the mean wind (CHOICE: turbulence and gusts do not feed back
        # into their own time scale)
        rx, ry = vx - self.w0 * self.ch, vy - self.w0 * self.sh
        v = B.clip(B.sqrt(rx * rx + ry * ry + vz * vz), 2.0, 30.0)
        lu, lw, su, sw = dryden_scales(z, self.w20, B)
        self.tu = self._ou(self.tu, v / lu, n0)
        tv = self._second_order(self.tv, v / lu, n1)
        tw = self._second_order(self.tw, v / lw, n2)
        # gusts
        if self.scalar:
            if t > self.gend:
                self._next_gust(0, self.gend)
        else:
            for j in np.nonzero(t > self.gend)[0]:
                self._next_gust(int(j), float(self.gend[j]))
        tau = t - self.g0
        r = B.clip(tau / self.t_g, 0.0, 1.0)
        f = B.clip((tau - self.t_g - self.t_h) / self.t_g, 0.0, 1.0)
        prof = 0.5 * (B.cos(math.pi * f) - B.cos(math.pi * r))
        ch, sh, lon, lat = self.ch, self.sh, self.w0 + su * self.tu, su * tv
        self.vx = lon * ch - lat * sh + prof * self.gx
        self.vy = lon * sh + lat * ch + prof * self.gy
        self.vz = sw * tw
        return self.vx, self.vy, self.vz

    def _ou(self, x, rate, noise):
        """Unit-variance first-order Dryden state (time constant 1/rate), exact AR(1)."""
        a = self.B.exp(-rate * self.ts)
        return a * x + self.B.sqrt(1.0 - a * a) * noise

    def _second_order(self, x, rate, noise):
        """Unit-variance output of the Dryden v/w shape (1 + sqrt3 T s)/(1 + T s)^2.

        Realised as two cascaded first-order lags z1 (unit-variance OU) -> z2, output
        ``(sqrt3 z1 + (1 - sqrt3) z2) / sqrt2`` (exact spectrum, variance 1): a normalised
        form whose states stay bounded when T = L/V changes. ``x`` = [z1, z2], in place.
        """
        a = self.B.exp(-rate * self.ts)
        z1, z2 = x[0], x[1]
        x[1] = a * z2 + (1.0 - a) * z1
        x[0] = z1 = a * z1 + self.B.sqrt(1.0 - a * a) * noise
        return (SQRT3 * z1 + (1.0 - SQRT3) * x[1]) * INV_SQRT2
