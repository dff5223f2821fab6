"""Comparing screenshots with golden images, perceptually.

The measure (:func:`image_difference`): both images are converted to CIELAB (sRGB, D65)
and a pixel *differs* when its colour is farther than ``delta_e`` (ΔE*ab, CIE76; 2.3 is
the just-noticeable difference, the default 10 is a clearly visible one) from **every**
pixel within ``shift`` px of the same place in the other image, both ways round. The
result is the fraction of pixels that differ. So anti-aliasing noise and a drawing moved
by up to ``shift`` px (SwiftShader and font rendering vary that much between machines)
count as nothing, while a node that is missing, moved farther, or recoloured does.

:func:`assert_image_close` fails when that fraction exceeds ``tolerance``, and then writes
the actual image and a diff image (differing pixels in red over a faded copy of the
golden) beside the calling test file, naming both in the message.
"""

from __future__ import annotations

import inspect
import io
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ImageDifference", "assert_image_close", "decode_png", "encode_png_rgb",
           "image_difference", "png_pixels"]

#: Defaults of the comparison (see the module's docstring for the measure).
DEFAULT_TOLERANCE = 0.002
DEFAULT_DELTA_E = 10.0
DEFAULT_SHIFT = 1


@dataclass(frozen=True)
class ImageDifference:
    """The result of :func:`image_difference`."""

    fraction: float          # share of pixels that differ (0..1)
    pixels: int              # how many differ
    mask: np.ndarray         # (h, w) bool, True where a pixel differs
    max_delta_e: float       # the largest per-pixel ΔE*ab after the shift allowance


def decode_png(data: bytes) -> np.ndarray:
    """Pixels of a PNG as (h, w, 3) uint8 RGB: Pillow when installed, else
    :func:`png_pixels` (slow, pure numpy and zlib)."""
    try:
        from PIL import Image
    except ImportError:
        px = png_pixels(data)
        return px[..., :3] if px.shape[2] >= 3 else np.repeat(px[..., :1], 3, axis=2)
    with Image.open(io.BytesIO(data)) as img:
        return np.asarray(img.convert("RGB"))


def png_pixels(data: bytes) -> np.ndarray:
    """Decode an 8-bit RGB/RGBA/grey PNG (non-interlaced) into an (h, w, c) uint8 array.

    A tiny decoder: zlib for the data, numpy for the Up filter, plain loops for the rest.
    """
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        raise ValueError("PNG without IHDR")
    width, height, depth, color, _, _, interlace = header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace:
        raise ValueError(f"unsupported PNG: depth {depth}, colour type {color}, "
                         f"interlace {interlace}")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    out = np.zeros((height, stride), dtype=np.uint8)
    prev = bytearray(stride)
    bpp = channels
    for y in range(height):
        start = y * (stride + 1)
        ftype = raw[start]
        line = bytearray(raw[start + 1:start + 1 + stride])
        if ftype == 1:    # Sub
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 0xFF
        elif ftype == 2:  # Up
            line = bytearray(((np.frombuffer(line, np.uint8).astype(np.uint16)
                               + np.frombuffer(prev, np.uint8)) & 0xFF).astype(np.uint8))
        elif ftype == 3:  # Average
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 0xFF
        elif ftype == 4:  # Paeth
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 0xFF
        elif ftype != 0:
            raise ValueError(f"bad PNG filter type {ftype} in row {y}")
        out[y] = np.frombuffer(bytes(line), np.uint8)
        prev = line
    return out.reshape(height, width, channels)


def encode_png_rgb(pixels: np.ndarray) -> bytes:
    """A PNG of (h, w, 3) uint8 RGB ``pixels`` (filter None: small code, not small files)."""
    px = np.ascontiguousarray(pixels, dtype=np.uint8)
    h, w, c = px.shape
    if c != 3:
        raise ValueError(f"expected (h, w, 3) RGB pixels, got {px.shape}")
    raw = b"".join(b"\x00" + px[y].tobytes() for y in range(h))

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def to_lab(rgb: np.ndarray) -> np.ndarray:
    """(…, 3) uint8 sRGB → CIELAB (D65 white), float."""
    c = np.asarray(rgb, dtype=float) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124564, 0.3575761, 0.1804375],
                  [0.2126729, 0.7151522, 0.0721750],
                  [0.0193339, 0.1191920, 0.9503041]])
    xyz = lin @ m.T / np.array([0.95047, 1.0, 1.08883])
    eps = 216 / 24389
    f = np.where(xyz > eps, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], axis=-1)


def _nearest_delta_e(a: np.ndarray, b: np.ndarray, shift: int) -> np.ndarray:
    """Per pixel of ``a``: the smallest ΔE*ab to a pixel of ``b`` within ``shift`` px."""
    h, w, _ = a.shape
    padded = np.pad(b, ((shift, shift), (shift, shift), (0, 0)), mode="edge")
    best = np.full((h, w), np.inf)
    for dy in range(2 * shift + 1):
        for dx in range(2 * shift + 1):
            d = np.sqrt(((a - padded[dy:dy + h, dx:dx + w]) ** 2).sum(axis=-1))
            np.minimum(best, d, out=best)
    return best


def image_difference(actual: np.ndarray | bytes, expected: np.ndarray | bytes, *,
                     delta_e: float = DEFAULT_DELTA_E,
                     shift: int = DEFAULT_SHIFT) -> ImageDifference:
    """How much ``actual`` differs from ``expected`` (PNG bytes or (h, w, 3) uint8).

    See the module's docstring for the measure; images of different sizes raise
    ValueError.
    """
    a = decode_png(actual) if isinstance(actual, bytes | bytearray) else np.asarray(actual)
    b = decode_png(expected) if isinstance(expected, bytes | bytearray) else np.asarray(expected)
    if a.shape != b.shape:
        raise ValueError(f"the images differ in size: {a.shape[1]}x{a.shape[0]} against "
                         f"{b.shape[1]}x{b.shape[0]} (width x height)")
    if shift < 0:
        raise ValueError(f"shift = {shift}: must be a number of pixels ≥ 0")
    la, lb = to_lab(a[..., :3]), to_lab(b[..., :3])
    d = np.maximum(_nearest_delta_e(la, lb, shift), _nearest_delta_e(lb, la, shift))
    mask = d > delta_e
    return ImageDifference(float(mask.mean()), int(mask.sum()), mask, float(d.max()))


def _caller_dir() -> Path:
    """The folder of the first caller outside this module (the test file)."""
    here = Path(__file__).resolve()
    for frame in inspect.stack()[1:]:
        path = Path(frame.filename).resolve()
        if path != here and path.exists():
            return path.parent
    return Path.cwd()


def diff_image(expected: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The golden image faded to 30 %, with the differing pixels in red."""
    out = (255 - 0.3 * (255 - expected[..., :3].astype(float))).astype(np.uint8)
    out[mask] = (230, 0, 0)
    return out


def assert_image_close(png: bytes, golden_path: str | Path, *,
                       tolerance: float = DEFAULT_TOLERANCE,
                       delta_e: float = DEFAULT_DELTA_E, shift: int = DEFAULT_SHIFT,
                       out_dir: str | Path | None = None) -> ImageDifference:
    """Fail unless ``png`` matches the golden image within ``tolerance``.

    ``tolerance`` is the largest fraction of differing pixels accepted (default 0.2 %),
    ``delta_e`` and ``shift`` define "differing" (module docstring). On failure the actual
    image and the diff image are written as ``<golden stem>.actual.png`` and
    ``<golden stem>.diff.png`` in ``out_dir`` (default: beside the calling test file), and
    the AssertionError names them with the measure. A missing golden image fails the same
    way, with the actual image written for you to check and keep (or make one with
    ``orbitland snapshot``). Returns the measure when it passes.
    """
    golden = Path(golden_path)
    where = Path(out_dir) if out_dir is not None else _caller_dir()
    actual_path = where / f"{golden.stem}.actual.png"
    if not golden.is_file():
        where.mkdir(parents=True, exist_ok=True)
        actual_path.write_bytes(png)
        raise AssertionError(f"no golden image at {golden}; the actual image is "
                             f"{actual_path} (copy it there once it looks right)")
    expected = decode_png(golden.read_bytes())
    actual = decode_png(png)
    if actual.shape != expected.shape:
        where.mkdir(parents=True, exist_ok=True)
        actual_path.write_bytes(png)
        raise AssertionError(f"{actual.shape[1]}x{actual.shape[0]} image against the "
                             f"{expected.shape[1]}x{expected.shape[0]} golden {golden}; "
                             f"actual image: {actual_path}")
    diff = image_difference(actual, expected, delta_e=delta_e, shift=shift)
    if diff.fraction > tolerance:
        where.mkdir(parents=True, exist_ok=True)
        actual_path.write_bytes(png)
        diff_path = where / f"{golden.stem}.diff.png"
        diff_path.write_bytes(encode_png_rgb(diff_image(expected, diff.mask)))
        raise AssertionError(
            f"the image differs from {golden}: {diff.pixels} pixels "
            f"({100 * diff.fraction:.3f} %, tolerance {100 * tolerance:.3f} %) are farther "
            f"than ΔE*ab {delta_e:g} from every pixel within {shift} px (largest "
            f"{diff.max_delta_e:.1f}); diff image: {diff_path}; actual image: {actual_path}")
    return diff
