"""Thermal ground truth of a PV plant: module layout, module temperatures, seeded defects.

Pure (no I/O). Coordinates are the plant frame's ENU metres (x east, y north, flat ground at
z = 0); temperatures are kelvin. `build_truth(regions, seed, n_defects)` lays out, inside each
region polygon (inset by `margin`), rows of tables of modules along the region's long axis
(the long side of its minimum rotated rectangle): either 2 modules portrait across the row
(2P, 12 modules per table) or 3 landscape (3L, 8 per table), chosen per region by the seed.
Only whole tables lying inside the inset polygon are kept, so modules never leave the region
and never overlap.

A region's grid lives in its own frame: u along the rows, v across; row k spans
v in [v0 + k * row_pitch, + depth], table t spans u in [u0 + t * table_pitch, + table_len];
`lut[k, t]` is the id of the table's first module (-1: no table). Inside a table, module
(j across, i along) has id first + j * n_along + i. In-module coordinates (a along the module's
long side, b along its short side, metres from its corner) place the defects.

Temperatures: module = plant base (316 +- 3 K) + a static irradiance field (three plane waves,
wavelength 150-400 m, 0.6 K each) + a region offset (sigma 0.4 K) + per-module noise (sigma
0.3 K), clipped to 310.5-324.5 K; `drift_k(x, y, t)` adds a slow irradiance drift (+-0.8 K,
period 7 min, wavelength 300 m) on top at sim time t. Ground 295 K plus a texture (fine 0.15 m
grain and coarse 3 m patches), cooler (-3 K) in the 1.2 m shadow strip on the north side of
each table and (-2 K) under tables. Defects (N, on distinct modules): hot_spot (one cell of a
10 x 6 cell module, +8..+30 K), hot_module (+4..+10 K), substring (a third of the module's
short side, the full long side: one bypass-diode substring, +4..+8 K), soiling (an irregular
patch, +1.5..+3 K). Delta T is relative to the module's own temperature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.affinity import affine_transform
from shapely.geometry import Polygon

KINDS = ("hot_spot", "hot_module", "substring", "soiling")
KIND_WEIGHTS = (0.4, 0.2, 0.2, 0.2)
DELTA_T = {
    "hot_spot": (8.0, 30.0),
    "hot_module": (4.0, 10.0),
    "substring": (4.0, 8.0),
    "soiling": (1.5, 3.0),
}
CELLS_LONG, CELLS_SHORT = 10, 6  # cells of a 60-cell module along its long / short side
GROUND_K = 295.0
SHADOW_K = -3.0  # ground in a table's shadow strip
UNDER_TABLE_K = -2.0  # ground seen through the gaps of a table
SHADOW_W = 1.2  # m
DRIFT_AMP, DRIFT_PERIOD, DRIFT_WAVELENGTH = 0.8, 420.0, 300.0  # K, s, m
FINE_RES, FINE_N = 0.05, 1024  # m per texel, texels (tile 51.2 m)
COARSE_RES, COARSE_N = 1.0, 256  # tile 256 m


@dataclass(frozen=True)
class Layout:
    """Module and table geometry (metres)."""

    module_long: float = 1.7
    module_short: float = 1.0
    gap: float = 0.02  # between modules of a table
    table_gap: float = 0.6  # between tables of a row
    gcr: float = 0.55  # ground cover ratio: table depth / row pitch
    margin: float = 1.0  # inset of the region polygon


@dataclass
class RegionGrid:
    """The module grid of one region (see the module docstring for the frames)."""

    number: int  # the region's number (its `region` property, or its position)
    cx: float
    cy: float
    cos: float
    sin: float
    portrait: bool
    n_along: int
    n_across: int
    along: float  # module extent along the row (m)
    across: float  # module extent across the row (m)
    gap: float
    table_len: float
    depth: float
    table_pitch: float
    row_pitch: float
    u0: float
    v0: float
    lut: np.ndarray  # (rows, tables) int32: first module id, -1 none
    shadow_sign: int  # +1: shadow beyond the table (larger v), -1: before it
    row_base: int  # plant-wide number of row 0
    bbox: tuple[float, float, float, float]  # plant-frame ENU bounds of the region

    def to_grid(self, x, y):
        """Plant-frame ENU -> (u, v) in this grid's frame (arrays or floats)."""
        dx, dy = x - self.cx, y - self.cy
        return dx * self.cos + dy * self.sin, -dx * self.sin + dy * self.cos

    def to_plant(self, u, v):
        return self.cx + u * self.cos - v * self.sin, self.cy + u * self.sin + v * self.cos


@dataclass
class Defect:
    kind: str
    module: int
    delta_t_k: float
    # in-module box (a0, b0, a1, b1) for hot_spot / substring / hot_module; soiling: centre
    # (a0, b0), radius r0 and two harmonics (h1, p1, h2, p2) of its outline r(theta)
    box: tuple[float, float, float, float]
    soil: tuple[float, ...] = ()

    def outline_ab(self, n: int = 32) -> np.ndarray:
        """The defect's outline in in-module (a, b) metres, clipped to the module for soiling."""
        a0, b0, a1, b1 = self.box
        if self.kind != "soiling":
            return np.array([(a0, b0), (a1, b0), (a1, b1), (a0, b1)])
        th = np.linspace(0, 2 * np.pi, n, endpoint=False)
        r = soiling_radius(self.soil, th)
        ca, cb = self.soil[0], self.soil[1]
        return np.stack([ca + r * np.cos(th), cb + r * np.sin(th)], axis=1)


def soiling_radius(p: tuple[float, ...], theta):
    """Outline radius (m) of a soiling patch at angle theta (rad, from the +a axis)."""
    _, _, r0, h1, p1, h2, p2 = p
    return r0 * (1.0 + h1 * np.sin(3 * theta + p1) + h2 * np.sin(5 * theta + p2))


@dataclass
class PlantTruth:
    """Modules, their temperatures and the defects of one plant, plus the ground texture."""

    seed: int
    layout: Layout
    regions: list[RegionGrid]
    m_region: np.ndarray  # per module: index into `regions`
    m_k: np.ndarray  # row in its region
    m_t: np.ndarray  # table in its row
    m_j: np.ndarray  # across position in its table
    m_i: np.ndarray  # along position in its table
    temp_k: np.ndarray  # float64 per module, without defects or drift
    defects: list[Defect]
    defect_of: np.ndarray  # int32 per module: index into `defects`, -1 none
    fine: np.ndarray = field(repr=False)  # ground texture tiles (K offsets)
    coarse: np.ndarray = field(repr=False)
    drift_phase: tuple[float, float, float] = (0.0, 1.0, 0.0)  # phase, unit direction

    @property
    def n_modules(self) -> int:
        return len(self.temp_k)

    def module_temp_k(self, with_defects: bool = True) -> np.ndarray:
        """Module temperatures (K), a hot_module defect included when asked."""
        t = self.temp_k.copy()
        if with_defects:
            for d in self.defects:
                if d.kind == "hot_module":
                    t[d.module] += d.delta_t_k
        return t

    def drift_k(self, x: float, y: float, t: float) -> float:
        """Irradiance drift (K) at plant-frame (x, y) metres and sim time t seconds."""
        ph, ux, uy = self.drift_phase
        s = (x * ux + y * uy) / DRIFT_WAVELENGTH + t / DRIFT_PERIOD
        return DRIFT_AMP * math.sin(2 * math.pi * s + ph)

    def module_rects(self, ids=None) -> np.ndarray:
        """(n, 4, 2) plant-frame ENU corners of modules `ids` (all by default), CCW."""
        ids = np.arange(self.n_modules) if ids is None else np.asarray(ids)
        out = np.empty((len(ids), 4, 2))
        for r_idx, g in enumerate(self.regions):
            sel = np.nonzero(self.m_region[ids] == r_idx)[0]
            if not len(sel):
                continue
            m = ids[sel]
            u_lo = g.u0 + self.m_t[m] * g.table_pitch + self.m_i[m] * (g.along + g.gap)
            v_lo = g.v0 + self.m_k[m] * g.row_pitch + self.m_j[m] * (g.across + g.gap)
            us = np.stack([u_lo, u_lo + g.along, u_lo + g.along, u_lo], axis=1)
            vs = np.stack([v_lo, v_lo, v_lo + g.across, v_lo + g.across], axis=1)
            x, y = g.to_plant(us, vs)
            out[sel, :, 0], out[sel, :, 1] = x, y
        return out

    def ab_to_plant(self, module: int, ab: np.ndarray) -> np.ndarray:
        """In-module (a, b) metres of `module` -> plant-frame ENU (n, 2)."""
        g = self.regions[self.m_region[module]]
        u_lo = g.u0 + self.m_t[module] * g.table_pitch + self.m_i[module] * (g.along + g.gap)
        v_lo = g.v0 + self.m_k[module] * g.row_pitch + self.m_j[module] * (g.across + g.gap)
        a, b = ab[:, 0], ab[:, 1]
        u, v = (u_lo + b, v_lo + a) if g.portrait else (u_lo + a, v_lo + b)
        x, y = g.to_plant(u, v)
        return np.stack([x, y], axis=1)

    def module_row(self, ids) -> np.ndarray:
        """Plant-wide row number of modules `ids`."""
        ids = np.asarray(ids)
        base = np.array([g.row_base for g in self.regions])
        return base[self.m_region[ids]] + self.m_k[ids]


def _grid(poly: Polygon, number: int, portrait: bool, lay: Layout, row_base: int):
    """The region's grid and its tables, or None when no table fits."""
    c = poly.centroid
    cx, cy = c.x, c.y
    ring = np.asarray(poly.minimum_rotated_rectangle.exterior.coords)
    edges = np.diff(ring[:3], axis=0)
    long_edge = edges[np.argmax(np.hypot(edges[:, 0], edges[:, 1]))]
    ang = math.atan2(long_edge[1], long_edge[0])
    ang = (ang + math.pi / 2) % math.pi - math.pi / 2  # one of the two directions, [-90, 90)
    co, si = math.cos(ang), math.sin(ang)
    rot = affine_transform(poly, [co, si, -si, co, -(cx * co + cy * si), cx * si - cy * co])
    inset = rot.buffer(-lay.margin)
    if inset.is_empty:
        return None
    if portrait:
        n_along, n_across, along, across = 12, 2, lay.module_short, lay.module_long
    else:
        n_along, n_across, along, across = 8, 3, lay.module_long, lay.module_short
    table_len = n_along * along + (n_along - 1) * lay.gap
    depth = n_across * across + (n_across - 1) * lay.gap
    row_pitch = depth / lay.gcr
    table_pitch = table_len + lay.table_gap
    umin, vmin, umax, vmax = inset.bounds
    n_rows = int((vmax - vmin - depth) // row_pitch) + 1
    n_tabs = int((umax - umin - table_len) // table_pitch) + 1
    if n_rows < 1 or n_tabs < 1:
        return None
    v0 = vmin + ((vmax - vmin) - ((n_rows - 1) * row_pitch + depth)) / 2
    u0 = umin + ((umax - umin) - ((n_tabs - 1) * table_pitch + table_len)) / 2
    kk, tt = np.meshgrid(np.arange(n_rows), np.arange(n_tabs), indexing="ij")
    ul = u0 + tt.ravel() * table_pitch
    vl = v0 + kk.ravel() * row_pitch
    boxes = shapely.box(ul, vl, ul + table_len, vl + depth)
    shapely.prepare(inset)
    inside = shapely.contains(inset, boxes).reshape(n_rows, n_tabs)
    if not inside.any():
        return None
    # the sun is south: shadows fall north; north in grid coordinates is (sin, cos)
    grid = RegionGrid(
        number, cx, cy, co, si, portrait, n_along, n_across, along, across, lay.gap,
        table_len, depth, table_pitch, row_pitch, u0, v0,
        np.full((n_rows, n_tabs), -1, np.int32), 1 if co >= 0 else -1, row_base,
        poly.bounds,
    )  # fmt: skip
    return grid, inside


def _texture(rng: np.random.Generator, n: int, sigma_px: float, amp: float) -> np.ndarray:
    """A periodic n x n tile of smooth noise (Gaussian spectrum), standard deviation `amp`."""
    f = np.fft.fftfreq(n)
    fx, fy = np.meshgrid(f, f, indexing="ij")
    spec = np.exp(-2 * (np.pi * sigma_px) ** 2 * (fx**2 + fy**2))
    tile = np.fft.ifft2(np.fft.fft2(rng.standard_normal((n, n))) * spec).real
    tile *= amp / (tile.std() or 1.0)
    return tile.astype(np.float32)


def build_truth(
    regions: list[tuple[int, Polygon]],
    seed: int = 0,
    n_defects: int = 0,
    layout: Layout | None = None,
) -> PlantTruth:
    """The plant's truth from (region number, plant-frame ENU polygon) pairs.

    ValueError when no module fits or more defects than modules are asked for.
    """
    lay = layout or Layout()
    rng = np.random.default_rng([seed, 61])
    grids: list[RegionGrid] = []
    cols: list[list[np.ndarray]] = [[], [], [], [], []]
    n_mod, row_base = 0, 0
    for number, poly in regions:
        portrait = bool(rng.random() < 0.5)
        got = _grid(poly, number, portrait, lay, row_base)
        if got is None:
            continue
        g, inside = got
        per = g.n_along * g.n_across
        ks, ts = np.nonzero(inside)  # row-major: row by row, tables along
        g.lut[ks, ts] = n_mod + np.arange(len(ks), dtype=np.int32) * per
        jj, ii = np.divmod(np.arange(per), g.n_along)
        r_idx = len(grids)
        cols[0].append(np.full(len(ks) * per, r_idx, np.int32))
        cols[1].append(np.repeat(ks, per).astype(np.int32))
        cols[2].append(np.repeat(ts, per).astype(np.int32))
        cols[3].append(np.tile(jj, len(ks)).astype(np.int32))
        cols[4].append(np.tile(ii, len(ks)).astype(np.int32))
        n_mod += len(ks) * per
        row_base += g.lut.shape[0]
        grids.append(g)
    if n_mod == 0:
        raise ValueError("no PV table fits inside the plant's regions")
    if n_defects > n_mod:
        raise ValueError(f"--defects {n_defects} is more than the plant's {n_mod} modules")
    m_region, m_k, m_t, m_j, m_i = (np.concatenate(c) for c in cols)
    truth = PlantTruth(
        seed, lay, grids, m_region, m_k, m_t, m_j, m_i, np.zeros(n_mod), [],
        np.full(n_mod, -1, np.int32),
        _texture(rng, FINE_N, 0.15 / FINE_RES, 0.7), _texture(rng, COARSE_N, 3.0, 1.2),
    )  # fmt: skip
    truth.temp_k = _temperatures(truth, rng)
    ph = rng.uniform(0, 2 * np.pi)
    d = rng.uniform(0, 2 * np.pi)
    truth.drift_phase = (float(ph), math.cos(d), math.sin(d))
    truth.defects = _defects(truth, np.random.default_rng([seed, 62]), n_defects)
    for i, dfc in enumerate(truth.defects):
        truth.defect_of[dfc.module] = i
    return truth


def _temperatures(truth: PlantTruth, rng: np.random.Generator) -> np.ndarray:
    base = 316.0 + rng.uniform(-3.0, 3.0)
    centres = truth.module_rects().mean(axis=1)
    field_k = np.zeros(truth.n_modules)
    for _ in range(3):
        wl, d, ph = rng.uniform(150, 400), rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi)
        s = (centres[:, 0] * math.cos(d) + centres[:, 1] * math.sin(d)) / wl
        field_k += 0.6 * np.sin(2 * np.pi * s + ph)
    region_off = rng.normal(0.0, 0.4, len(truth.regions))[truth.m_region]
    noise = rng.normal(0.0, 0.3, truth.n_modules)
    return np.clip(base + field_k + region_off + noise, 310.5, 324.5)


def _defects(truth: PlantTruth, rng: np.random.Generator, n: int) -> list[Defect]:
    lay = truth.layout
    L, W = lay.module_long, lay.module_short
    out = []
    modules = rng.choice(truth.n_modules, size=n, replace=False) if n else []
    for m in modules:
        kind = str(rng.choice(KINDS, p=KIND_WEIGHTS))
        lo, hi = DELTA_T[kind]
        dt = round(float(rng.uniform(lo, hi)), 2)
        soil: tuple[float, ...] = ()
        if kind == "hot_spot":
            ca, cb = int(rng.integers(CELLS_LONG)), int(rng.integers(CELLS_SHORT))
            sa, sb = L / CELLS_LONG, W / CELLS_SHORT
            box = (ca * sa, cb * sb, (ca + 1) * sa, (cb + 1) * sb)
        elif kind == "hot_module":
            box = (0.0, 0.0, L, W)
        elif kind == "substring":
            k = int(rng.integers(3))
            box = (0.0, k * W / 3, L, (k + 1) * W / 3)
        else:
            r0 = float(rng.uniform(0.15, 0.3))
            ca = float(rng.uniform(r0, L - r0))
            cb = float(rng.uniform(min(r0, W / 2), max(W - r0, W / 2)))
            soil = (ca, cb, r0, float(rng.uniform(0.1, 0.3)), float(rng.uniform(0, 6.3)),
                    float(rng.uniform(0.05, 0.15)), float(rng.uniform(0, 6.3)))  # fmt: skip
            rmax = r0 * (1 + soil[3] + soil[5])
            box = (max(ca - rmax, 0.0), max(cb - rmax, 0.0), min(ca + rmax, L), min(cb + rmax, W))
        out.append(Defect(kind, int(m), dt, box, soil))
    return out
