"""What :mod:`gcs.payload.detect` takes and gives: its parameters (:class:`DetectParams`) and
one warm blob (:class:`Detection`), in pixels per the camera contract (u right, v down, origin
at the top-left pixel's corner) and kelvin."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["DetectParams", "Detection"]


@dataclass(frozen=True)
class DetectParams:
    """Parameters of :func:`detect` (kelvin, pixels, metres). The defaults suit a 640 x 512
    radiometric camera at 1-5 cm/px over ~1 x 1.7 m modules with ~0.05-0.3 K noise."""

    # Otsu classes must differ by this much to be panel/ground: panels in the sun are ~15-25 K
    # above the ground, whose own texture and table shadows span ~5 K (with 3 K, images over
    # bare ground split into "warm ground" = panel, and its texture became soiling findings)
    panel_contrast_k: float = 8.0
    panel_min_fraction: float = 0.02  # ... and the smaller class must hold this pixel share
    unimodal: str = "ground"  # a unimodal image is all "ground" or all "panel"
    block_px: int = 16  # tile of the first (robust) background scale
    block_min_fraction: float = 0.25  # tiles with fewer panel pixels give no background sample
    window_m: float = 4.0  # second background scale when gsd is known (> a module)
    window_px: int = 144  # ... when it is not
    smooth_px: int = 3  # box smoothing of the residual before thresholding (1 = none)
    seed_sigma: float = 5.0  # seed threshold in robust sigmas of the panel residual
    seed_min_k: float = 2.0  # ... and at least this many kelvin (warm modules reach +1.5 K)
    grow_sigma: float = 4.0  # hysteresis (grow) threshold in pixel-noise sigmas
    grow_min_k: float = 0.5  # ... and kelvin
    local_sigma: float = 6.0  # faint small blobs: contrast to their ring in pixel-noise sigmas
    local_min_k: float = 1.0  # ... and at least this many kelvin
    local_max_m2: float = 0.6  # "small": at most this area (with gsd) ...
    local_max_px: int = 900  # ... or pixels (without)
    ring_px: tuple[int, int] = (3, 8)  # the ring around a blob: from, to (pixels)
    area_fraction: float = 0.5  # a blob is its grown pixels at >= this fraction of its peak ΔT
    nested_margin_px: int = 3  # rim of a hot blob ignored when searching its component again
    border_min_width_px: float = 3.0  # blobs at the image border narrower than this are dropped
    min_area_px: int = 4
    min_area_m2: float = 0.005  # with gsd: smaller blobs are dropped (a cell is ~0.025 m²)
    max_area_m2: float | None = 12.0  # with gsd: larger blobs are background failures

    def __post_init__(self) -> None:
        if self.unimodal not in ("panel", "ground"):
            raise ValueError(f"unimodal must be 'panel' or 'ground', not {self.unimodal!r}")
        if self.block_px < 2 or self.window_px < self.block_px or self.smooth_px % 2 == 0:
            raise ValueError("need block_px >= 2, window_px >= block_px and an odd smooth_px")


@dataclass
class Detection:
    """One warm blob. Pixel coordinates per the module docstring; ΔT in kelvin over the local
    panel background; lengths of the equivalent rectangle (sqrt(12 x second moment))."""

    u: float  # centroid, px
    v: float
    bbox: tuple[int, int, int, int]  # (u0, v0, u1, v1) pixel edges: columns u0..u1-1
    area_px: int
    area_m2: float | None  # area_px x gsd², None without gsd
    peak_dt_k: float  # maximum of the smoothed residual
    mean_dt_k: float  # mean of the raw residual over the blob
    background_k: float  # local background temperature at the centroid
    major_px: float  # length of the blob's long axis (equivalent rectangle), px
    minor_px: float
    elongation: float  # major / minor (>= 1)
    orientation_deg: float  # long axis angle from +u towards +v, (-90, 90]
    fill: float  # area / (major x minor) of the moments' rectangle: 1 rectangle, 1.05 disc
    box_fill: float  # area / its oriented box (extents along the axes): 1 rectangle, 0.79 disc
    touches_border: bool  # the blob reaches the image edge (partly outside the view)
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The detection as stored in a capture's analysis (JSON)."""
        # field by field (dataclasses.asdict deep-copies recursively: 0.3 ms per detection,
        # a detection per glint on a cluttered image); the same dict
        d = {f.name: getattr(self, f.name) for f in _FIELDS}
        d["bbox"] = list(self.bbox)
        d["extra"] = copy.deepcopy(self.extra)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Detection:
        """From :meth:`to_dict` output; unknown keys are ignored (older rows: box_fill = fill)."""
        names = {f.name for f in fields(cls)}
        args = {k: v for k, v in d.items() if k in names}
        args["bbox"] = tuple(int(x) for x in args["bbox"])
        args.setdefault("box_fill", min(float(args.get("fill", 1.0)), 1.0))
        return cls(**args)


_FIELDS = fields(Detection)
