"""Two numeric backends for the same flight-core code: plain floats and numpy arrays.

Every model in this package is written once, per component (x, y, z, ... as separate values),
using only arithmetic operators and the functions of a backend. With :data:`SCALAR` the values
are Python floats (one vehicle; by far the fastest for a single vehicle because numpy's
per-call overhead dominates tiny arrays); with :data:`VECTOR` they are numpy arrays of shape
(N,), one entry per vehicle, so a whole fleet advances with a fixed number of numpy calls.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _where(c, a, b):
    return a if c else b


SCALAR = SimpleNamespace(
    name="scalar",
    sin=math.sin,
    cos=math.cos,
    tanh=math.tanh,
    sqrt=math.sqrt,
    atan2=math.atan2,
    asin=math.asin,
    exp=math.exp,
    fabs=abs,
    clip=_clip,
    where=_where,
    maximum=max,
    minimum=min,
)


def _np_clip(x, lo, hi):
    return np.minimum(np.maximum(x, lo), hi)


VECTOR = SimpleNamespace(
    name="vector",
    sin=np.sin,
    cos=np.cos,
    tanh=np.tanh,
    sqrt=np.sqrt,
    atan2=np.arctan2,
    asin=np.arcsin,
    exp=np.exp,
    fabs=np.abs,
    clip=_np_clip,
    where=np.where,
    maximum=np.maximum,
    minimum=np.minimum,
)


def wrap_pi(a):
    """Wrap an angle (float or array) to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
