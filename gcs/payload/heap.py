"""The C heap's policy for the image analysis: keep freed image-sized blocks for the next image.

Each image's analysis makes a few dozen temporary arrays of the image's size (1.3 MB of float32
at 640 x 512). glibc's malloc gives blocks above its mmap threshold their own pages and, when
the top of its heap has more than its trim threshold free, hands those pages back to the
kernel; both thresholds follow the last large block freed (1.3 MB and 2.6 MB here), so after
every image the heap was trimmed and the next image's arrays touched fresh pages again: ~2,000
minor page faults per detection, a fifth to a third of its CPU time on a virtual machine
(measured on the conditions bench's images: detection 9.5 -> 6.6 ms on an image without
defects, 13.8 -> 11.4 ms on a cluttered one; the results are the same bits).

:func:`keep_freed_blocks` fixes the thresholds instead: blocks up to ``mmap_mb`` come from the
heap, and up to ``trim_mb`` of free memory stay at its top (per malloc arena, i.e. per thread
that allocates: the analysis threads). The process keeps that much more resident after a
burst of images; nothing else changes. A no-op where the C library has no ``mallopt`` (not
glibc) or ``GCS_MALLOC_KEEP=0`` is set.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os

__all__ = ["keep_freed_blocks"]

_M_TRIM_THRESHOLD = -1  # glibc's malloc.h
_M_MMAP_THRESHOLD = -3
_done: bool | None = None


def keep_freed_blocks(mmap_mb: int = 32, trim_mb: int = 64) -> bool:
    """Set glibc's mmap and trim thresholds once per process (later calls do nothing); True
    when they are set (now or before)."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if os.environ.get("GCS_MALLOC_KEEP", "1") == "0":
        return False
    with contextlib.suppress(OSError, AttributeError, TypeError):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
        mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
        ok = mallopt(_M_MMAP_THRESHOLD, mmap_mb << 20) == 1
        _done = ok and mallopt(_M_TRIM_THRESHOLD, trim_mb << 20) == 1
    return _done
