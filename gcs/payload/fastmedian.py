"""``np.median`` of a 1-D array of finite numbers, the same value for a third of the work.

For an even count ``np.median`` partitions around the two middle ranks at once, and numpy's
partition with two ranks falls back from its vectorised selection to a scalar one: 0.29 ms
for the 20,000 samples of a 640 x 512 image's robust levels, against 0.03 ms for one rank.
Here the upper middle value is selected alone and the lower one is the largest of the values
below it; the two are averaged by ``np.mean`` as ``np.median`` does (same dtype, same
order), so the result is the same number (it may differ from ``np.median`` only in the sign
of a zero when the middle values are zeros of both signs).
"""

from __future__ import annotations

import numpy as np

__all__ = ["median"]


def median(values: np.ndarray, overwrite: bool = False) -> np.floating:
    """Median of the finite values of a 1-D array (as ``np.median``: float64 for integers,
    else the array's dtype). ``overwrite``: ``values`` may be reordered (saves a copy)."""
    a = np.asarray(values)
    n = a.size
    if a.ndim != 1 or n == 0:
        return np.median(a)
    k = n // 2
    part = a if overwrite else a.copy()
    part.partition(k)
    if n % 2:
        return np.mean(part[k : k + 1])
    return np.mean(np.array([part[:k].max(), part[k]], dtype=part.dtype))
