"""The fast 16-bit PNG reader against Pillow (an independent decoder), on the emulator's
Up-filtered images, on Sub / None / mixed rows, and on Pillow's own (Paeth) PNGs."""

from __future__ import annotations

import io
import json
import struct
import zlib

import numpy as np
import pytest
from PIL import Image, PngImagePlugin

from gcs.payload.images import ImageError, load_image
from gcs.payload.png16 import read_grey16
from sim_vehicle.camera.png_up import _chunk, encode_grey16
from sim_vehicle.camera.render import encode_png


def _scene(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)  # smooth rows with byte carries and the full range
    v = 29000 + np.cumsum(rng.integers(-300, 301, (37, 53)), axis=1)
    v[0, :3] = (0, 65535, 255)
    return np.clip(v, 0, 65535).astype(np.uint16)


def _pillow(data: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im, dtype=np.uint16)


def _filtered(values: np.ndarray, kinds: list[int]) -> bytes:
    """A PNG with row i filtered kinds[i] (0 None, 1 Sub, 2 Up)."""
    h, w = values.shape
    be = values.astype(">u2").view(np.uint8).reshape(h, 2 * w).astype(np.int32)
    rows = []
    for i, k in enumerate(kinds):
        left = np.concatenate([[0, 0], be[i, :-2]])
        up = be[i - 1] if i else np.zeros_like(be[i])
        rows.append(bytes([k]) + ((be[i] - (0, left, up)[k]) % 256).astype(np.uint8).tobytes())
    ihdr = struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"tEXt", b"capture\0{}")
            + _chunk(b"IDAT", zlib.compress(b"".join(rows))) + _chunk(b"IEND", b""))  # fmt: skip


def test_the_emulators_png_reads_the_same_as_pillow_reads_it():
    kelvin = _scene().astype(np.float64) / 100.0
    data = encode_png(kelvin, {"index": 7, "name": "été"})
    values, text = read_grey16(data)
    assert np.array_equal(values, _pillow(data)) and np.array_equal(values, _scene())
    assert json.loads(text["capture"]) == {"index": 7, "name": "été"}
    img, meta = load_image(data)
    assert img.dtype == np.float32 and meta == {"index": 7, "name": "été"}
    assert np.allclose(img, kelvin, atol=1e-3)


UP_RUNS = [1, 2, 2, 2, 0, 2, 2, 1, 1, 2] * 3 + [2] * 7  # runs of Up rows after Sub and None


@pytest.mark.parametrize(
    "kinds", [[0] * 37, [1] * 37, [2] * 37, [2, 1, 0] * 12 + [2], UP_RUNS, [0] + [2] * 36]
)
@pytest.mark.parametrize("inflate", ["libdeflate", "zlib"])
def test_none_sub_up_and_mixed_rows(kinds, inflate, monkeypatch):
    from gcs.payload import png16

    if inflate == "zlib":  # the fallback where the deflate package is not installed
        monkeypatch.setattr(png16, "_deflate", None)
    data = _filtered(_scene(1), kinds)
    values, _ = read_grey16(data)
    assert np.array_equal(values, _scene(1)) and np.array_equal(_pillow(data), _scene(1))


def test_pillows_adaptive_png_falls_back_to_pillow_with_the_same_result(tmp_path):
    info = PngImagePlugin.PngInfo()
    info.add_text("capture", '{"index": 3}')
    buf = io.BytesIO()
    Image.fromarray(_scene(2)).save(buf, format="PNG", pnginfo=info)
    assert read_grey16(buf.getvalue()) is None  # Paeth / Average rows
    path = tmp_path / "x.png"
    path.write_bytes(buf.getvalue())
    img, meta = load_image(path)
    assert meta == {"index": 3} and np.array_equal(np.rint(img * 100).astype(np.uint16), _scene(2))


def test_a_damaged_png_is_a_clear_error():
    data = encode_grey16(_scene(), {"capture": "{}"})
    with pytest.raises(ImageError, match="truncated"):
        load_image(data[: len(data) // 2])
    bad = bytearray(data)
    bad[20] ^= 0xFF  # inside IHDR: its CRC no longer matches
    with pytest.raises(ImageError, match="bad CRC"):
        load_image(bytes(bad))
    idat = data.index(b"IDAT")
    bad = bytearray(data)
    bad[idat + 40] ^= 0xFF
    with pytest.raises(ImageError, match="damaged"):
        load_image(bytes(bad))
    with pytest.raises(ImageError, match="cannot read"):
        load_image(b"not a png at all")
    rows38 = np.vstack([_scene(1), _scene(1)[:1]])  # more image data than the header's rows
    longer = _filtered(rows38, [0] * 38)
    ihdr = longer.index(b"IHDR") + 4
    hdr = bytearray(longer[ihdr : ihdr + 13])
    hdr[4:8] = (37).to_bytes(4, "big")
    bad = longer[:ihdr] + bytes(hdr) + zlib.crc32(b"IHDR" + hdr).to_bytes(4, "big")
    bad += longer[ihdr + 17 :]
    with pytest.raises(ImageError, match="bytes, not"):
        load_image(bad)


def test_the_panel_masks_histogram_is_numpys():
    from gcs.payload.detect_background import _histogram

    centi = _scene(3)
    kelvin = load_image(encode_grey16(centi, {}))[0].ravel()  # centi-kelvin steps: fast path
    for sample in (kelvin, kelvin.astype(np.float64), kelvin + np.float32(1e-3)):  # and not
        lo, hi = float(sample.min()), float(sample.max())
        counts, edges = _histogram(sample, lo, hi)
        want, want_edges = np.histogram(sample, bins=256, range=(lo, hi))
        assert np.array_equal(counts, want) and np.array_equal(edges, want_edges)
