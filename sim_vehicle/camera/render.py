"""Radiometric rendering of the plant's truth under one camera pose (vectorised numpy).

Ray convention (docs/CONTRACTS.md section 4): pixel (u right, v down, origin at the top-left
pixel's corner; pixel centres at +0.5) has the camera-frame ray d = (1, (u - cx) / f_px,
(v - cy) / f_px) in FRD with x the optical axis; `R` (3 x 3, camera FRD -> world NED) turns it
into the world; the ground is flat at z = 0 of the plant frame (the home altitude). Each pixel
is the temperature (K) at its ray's ground point, evaluated analytically from the module grid
(no raster), then a small Gaussian blur (optics, sigma ~0.6 px) and white sensor noise (NETD
0.05 K) are applied. `encode_png` writes the 16-bit grey PNG in centi-kelvin with a `capture`
text chunk.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
from PIL import Image, PngImagePlugin

from sim_vehicle.camera import truth as tm
from sim_vehicle.camera.spec import CameraSpec

NETD_K = 0.05
SKY_K = 240.0
BLUR = np.array([0.2, 0.6, 0.2], np.float32)  # ~Gaussian, sigma 0.6 px
MAX_RANGE = 2000.0  # m along a ray; beyond is treated as sky


def euler_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """ZYX Euler angles (rad) -> rotation matrix body FRD -> world NED."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
        math.sin(yaw),
    )  # fmt: skip
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix -> unit quaternion (w, x, y, z), w >= 0."""
    m = r
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    n = math.sqrt(sum(v * v for v in q))
    sign = 1.0 if q[0] >= 0 else -1.0
    return tuple(float(sign * v / n) for v in q)  # type: ignore[return-value]


class Renderer:
    """Renders one camera model over one plant truth (None: bare ground)."""

    def __init__(self, spec: CameraSpec, truth: tm.PlantTruth | None, seed: int = 0) -> None:
        self.spec, self.truth = spec, truth
        f = spec.f_px
        self.du = ((np.arange(spec.width, dtype=np.float32) + 0.5) - spec.width / 2) / f
        self.dv = ((np.arange(spec.height, dtype=np.float32) + 0.5) - spec.height / 2) / f
        if truth is not None:
            self.fine, self.coarse = truth.fine, truth.coarse
            self.temp = np.append(truth.module_temp_k(), np.nan).astype(np.float32)
            self.defect_of = np.append(truth.defect_of, -1)
        else:
            rng = np.random.default_rng([seed, 61])
            self.fine = tm._texture(rng, tm.FINE_N, 0.15 / tm.FINE_RES, 0.7)
            self.coarse = tm._texture(rng, tm.COARSE_N, 3.0, 1.2)

    def ground_points(self, pos, r: np.ndarray):
        """Plant-frame ENU (x, y) of every pixel's ray on the ground, and the sky mask.

        `pos` is the camera's plant-frame ENU position (m, z = height above the ground)."""
        du, dv = self.du[None, :], self.dv[:, None]
        r = r.astype(np.float32)
        d_n = r[0, 0] + r[0, 1] * du + r[0, 2] * dv
        d_e = r[1, 0] + r[1, 1] * du + r[1, 2] * dv
        d_d = r[2, 0] + r[2, 1] * du + r[2, 2] * dv
        h = np.float32(max(pos[2], 0.0))
        sky = d_d * MAX_RANGE <= h
        s = h / np.where(sky, np.float32(1.0), d_d)
        x = np.float32(pos[0]) + s * d_e
        y = np.float32(pos[1]) + s * d_n
        return x, y, sky

    def temperature(self, pos, r: np.ndarray, t: float = 0.0, rng=None) -> np.ndarray:
        """(height, width) float32 kelvin seen from `pos` with attitude `r` at sim time t.

        Without `rng`, no blur and no noise: the ideal radiometric scene."""
        x, y, sky = self.ground_points(pos, r)
        img = self._ground(x, y)
        tr = self.truth
        if tr is not None:
            ground = ~sky
            cx, cy = (float(x[ground].mean()), float(y[ground].mean())) if ground.any() else (0, 0)
            drift = np.float32(tr.drift_k(cx, cy, t))
            x0, x1, y0, y1 = float(x.min()), float(x.max()), float(y.min()), float(y.max())
            for g in tr.regions:
                b = g.bbox
                if b[0] > x1 or b[2] < x0 or b[1] > y1 or b[3] < y0:
                    continue
                self._region(g, x, y, img, drift)
        img[sky] = SKY_K
        if rng is None:
            return img
        img = _blur(img)
        img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(NETD_K)
        return img

    def _ground(self, x, y) -> np.ndarray:
        n, c = tm.FINE_N - 1, tm.COARSE_N - 1
        fx = np.floor(x * np.float32(1 / tm.FINE_RES)).astype(np.int32) & n
        fy = np.floor(y * np.float32(1 / tm.FINE_RES)).astype(np.int32) & n
        g = self.fine[fx, fy]
        cx = np.floor(x * np.float32(1 / tm.COARSE_RES)).astype(np.int32) & c
        cy = np.floor(y * np.float32(1 / tm.COARSE_RES)).astype(np.int32) & c
        g += self.coarse[cx, cy]
        g += np.float32(tm.GROUND_K)
        return g

    def _region(self, g: tm.RegionGrid, x, y, img, drift) -> None:
        co, si = np.float32(g.cos), np.float32(g.sin)
        dx, dy = x - np.float32(g.cx), y - np.float32(g.cy)
        u = dx * co + dy * si - np.float32(g.u0)
        v = -dx * si + dy * co - np.float32(g.v0)
        t = np.floor(u * np.float32(1 / g.table_pitch)).astype(np.int32)
        k = np.floor(v * np.float32(1 / g.row_pitch)).astype(np.int32)
        du = u - t * np.float32(g.table_pitch)
        dv = v - k * np.float32(g.row_pitch)
        rows, tabs = g.lut.shape
        inside = (t >= 0) & (t < tabs) & (k >= -1) & (k < rows)
        kc, tc = np.clip(k, 0, rows - 1), np.clip(t, 0, tabs - 1)
        first = np.where(inside & (k >= 0), g.lut[kc, tc], -1)
        along_run = du < g.table_len
        in_table = (first >= 0) & along_run & (dv < g.depth)
        # shadow strip north of each table: of row k (beyond it) or row k + 1 (before it)
        if g.shadow_sign > 0:
            shade = (first >= 0) & along_run & (dv >= g.depth) & (dv < g.depth + tm.SHADOW_W)
        else:
            nxt = np.where(inside & (k + 1 < rows), g.lut[np.clip(k + 1, 0, rows - 1), tc], -1)
            shade = (nxt >= 0) & along_run & (dv > g.row_pitch - tm.SHADOW_W)
        img[shade] += np.float32(tm.SHADOW_K)
        if not in_table.any():
            return
        img[in_table] += np.float32(tm.UNDER_TABLE_K)
        sa, sc = np.float32(g.along + g.gap), np.float32(g.across + g.gap)
        i = np.floor(du * (1 / sa)).astype(np.int32)
        j = np.floor(dv * (1 / sc)).astype(np.int32)
        ul, vl = du - i * sa, dv - j * sc
        on = in_table & (ul < g.along) & (vl < g.across)
        idx = np.nonzero(on)
        if not len(idx[0]):
            return
        m = first[idx] + j[idx] * g.n_along + i[idx]
        vals = self.temp[m] + drift
        d = self.defect_of[m]
        hit = np.nonzero(d >= 0)[0]
        if len(hit):
            a, b = (vl[idx][hit], ul[idx][hit]) if g.portrait else (ul[idx][hit], vl[idx][hit])
            vals[hit] += self._defects(d[hit], a, b)
        img[idx] = vals

    def _defects(self, d: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Delta T (K) of pixels at in-module (a, b) metres of modules with defects `d`."""
        out = np.zeros(len(d), np.float32)
        for di in np.unique(d):
            dfc = self.truth.defects[di]
            sel = d == di
            if dfc.kind == "hot_module":
                continue  # already in the module's temperature
            aa, bb = a[sel], b[sel]
            a0, b0, a1, b1 = dfc.box
            if dfc.kind == "soiling":
                ra, rb = aa - dfc.soil[0], bb - dfc.soil[1]
                inside = np.hypot(ra, rb) <= tm.soiling_radius(dfc.soil, np.arctan2(rb, ra))
            else:
                inside = (aa >= a0) & (aa < a1) & (bb >= b0) & (bb < b1)
            out[np.nonzero(sel)[0][inside]] = dfc.delta_t_k
        return out


def _blur(img: np.ndarray) -> np.ndarray:
    """Separable 3-tap blur with edge replication."""
    w0, w1 = BLUR[0], BLUR[1]
    p = np.pad(img, 1, mode="edge")
    h = p[:, :-2] * w0 + p[:, 1:-1] * w1 + p[:, 2:] * w0
    return h[:-2] * w0 + h[1:-1] * w1 + h[2:] * w0


def encode_png(kelvin: np.ndarray, meta: dict, compress_level: int = 1) -> bytes:
    """16-bit grey PNG, value = centi-kelvin, with the metadata JSON in a `capture` tEXt chunk."""
    ck = np.clip(np.rint(kelvin * 100.0), 0, 65535).astype(np.uint16)
    im = Image.fromarray(ck)  # uint16 -> mode I;16
    info = PngImagePlugin.PngInfo()
    info.add_text("capture", json.dumps(meta, separators=(",", ":")))
    buf = io.BytesIO()
    im.save(buf, format="PNG", pnginfo=info, compress_level=compress_level)
    return buf.getvalue()


def decode_png(data: bytes) -> tuple[np.ndarray, dict]:
    """(kelvin float array, metadata) of an image written by `encode_png`."""
    im = Image.open(io.BytesIO(data))
    meta = json.loads(im.text.get("capture", "{}"))
    return np.asarray(im, dtype=np.float64) / 100.0, meta
