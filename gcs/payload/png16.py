"""A fast reader of the camera's 16-bit grey PNGs (docs/CONTRACTS.md section 4) for the common
case, in numpy: non-interlaced, grey, 16 bits, every row filtered with None, Sub or Up (what an
encoder that favours speed writes: the emulator's camera, many embedded cameras). Those filters
undo with vectorised byte additions; Average and Paeth depend on the left neighbour within a
row and cannot, so :func:`read_grey16` answers None for them (and for any other kind of PNG)
and the caller falls back to Pillow. Twice as fast as Pillow on the camera's images (inflate
~3 ms, unfiltering ~1.5 ms at 640 x 512, against ~8-10 ms), the same pixels bit for bit."""

from __future__ import annotations

import struct
import zlib

import numpy as np

try:
    import deflate as _deflate
except ImportError:  # optional: zlib does the same, slower
    _deflate = None

__all__ = ["PNG_SIGNATURE", "read_grey16"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class _Bad(ValueError):
    """The PNG is damaged (truncated, bad CRC or data): the caller says so."""


def read_grey16(data: bytes) -> tuple[np.ndarray, dict[str, str]] | None:
    """(uint16 (H, W) values (big-endian), tEXt chunks {keyword: text}) of a 16-bit grey PNG
    whose rows are all filtered None, Sub or Up; None for any other PNG (Pillow reads those). Raises
    ValueError for a damaged one."""
    if not data.startswith(PNG_SIGNATURE):
        return None
    pos, n = 8, len(data)
    idat: list[bytes] = []
    text: dict[str, str] = {}
    hdr = None
    while True:
        if pos + 8 > n:
            raise _Bad("the PNG is truncated (no IEND chunk)")
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        end = pos + 12 + length
        if end > n:
            raise _Bad(f"the PNG is truncated (in its {kind!r} chunk)")
        body = data[pos + 8 : end - 4]
        if kind == b"IDAT":  # the image data's integrity is zlib's adler32 (checked on inflate)
            idat.append(body)
        else:
            (crc,) = struct.unpack(">I", data[end - 4 : end])
            if zlib.crc32(kind + body) != crc:
                raise _Bad(f"the PNG's {kind.decode('latin-1')} chunk has a bad CRC")
            if kind == b"IHDR":
                hdr = struct.unpack(">IIBBBBB", body)
            elif kind == b"tEXt":
                key, _, value = body.partition(b"\0")
                text[key.decode("latin-1")] = value.decode("latin-1")
            elif kind == b"IEND":
                break
            elif kind in (b"iTXt", b"zTXt") or (kind[0] & 0x20 == 0 and kind != b"PLTE"):
                return None  # UTF-8 or compressed text, or an unknown critical chunk: Pillow
        pos = end
    if hdr is None or not idat:
        raise _Bad("the PNG has no IHDR or no IDAT chunk")
    w, h, depth, colour, method, filt, interlace = hdr
    if (depth, colour, method, filt, interlace) != (16, 0, 0, 0, 0) or not w or not h:
        return None
    stride = 2 * w + 1
    raw = _inflate(b"".join(idat), h * stride)
    if len(raw) != h * stride:
        raise _Bad(f"the PNG's image data is {len(raw)} bytes, not {h * stride}")
    rows = np.frombuffer(raw, np.uint8).reshape(h, stride)
    kinds = rows[:, 0]
    if int(kinds.max()) > 2:
        return None  # Average or Paeth rows
    if (kinds == 2).all():  # every row Up (the emulator's camera): one running sum
        return _running_sum(rows[:, 1:]).view(">u2"), text
    px = rows[:, 1:].copy()  # (H, 2W) big-endian bytes
    if (kinds == 1).any():  # Sub: each byte plus the same byte of the pixel to its left
        sub = np.flatnonzero(kinds == 1)
        px[sub] = np.cumsum(px[sub].reshape(len(sub), w, 2), axis=1, dtype=np.uint8).reshape(
            len(sub), 2 * w
        )
    up = np.flatnonzero(kinds == 2)
    if len(up):  # Up: plus the byte above (decoded): a running sum down each run of Up rows
        starts = up[np.r_[True, np.diff(up) > 1]]
        ends = up[np.r_[np.diff(up) > 1, True]] + 1
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            px[a:b] = _running_sum(px[a:b])
            if a > 0:
                px[a:b] += px[a - 1]
    return px.view(">u2"), text  # big-endian uint16: numpy converts it on the first use


def _running_sum(x: np.ndarray) -> np.ndarray:
    """Inclusive running sum of the rows of ``x`` (uint8, modulo 256): log2(rows) whole-array
    additions (Hillis-Steele), 3x faster than a row at a time at 512 rows; the same bytes."""
    x = x.copy()
    y = np.empty_like(x)
    k = 1
    while k < len(x):
        y[:k] = x[:k]
        np.add(x[k:], x[:-k], out=y[k:])
        x, y = y, x
        k *= 2
    return x


def _inflate(data: bytes, size: int) -> bytes | bytearray:
    """The zlib stream's bytes (``size`` expected): libdeflate (the ``deflate`` package, 2x
    faster than zlib: 1.4 against 3.1 ms at 640 x 512) where installed, else zlib. Both
    check the stream's adler32."""
    if _deflate is not None:
        try:
            return _deflate.zlib_decompress(data, size)
        except _deflate.DeflateError:
            pass  # longer than expected, or damaged: zlib says which
    try:
        return zlib.decompress(data)
    except zlib.error as exc:
        raise _Bad(f"the PNG's image data is damaged ({exc})") from None
