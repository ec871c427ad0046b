"""The minimal colour path: sRGB encoding between scene-linear float and integers.

Rules (CONVENTIONS.md, "Colour"):

* float pixels are scene-linear; 8/16-bit integer pixels are sRGB-encoded;
* linear float → integer: the sRGB curve (IEC 61966-2-1), clipped to [0, 1];
* integer → float: the inverse curve, so a JPEG strip becomes linear light;
* integer → the same integer type: passed through unchanged;
* alpha is never curve-encoded, only rescaled.

The curve is the standard piecewise formula; tests check it against
colour-science's ``cctf_encoding``/``cctf_decoding`` (not imported here: it
costs ~0.9 s of start-up). Float → uint8 goes through a 65 536-entry table
indexed by the half-float bits of the value, which is exact to well under half
a code value and several times faster than evaluating the power function.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from ._typing import FloatArray, Image
from .errors import ShapeError

__all__ = [
    "convert_pixels",
    "linear_to_srgb",
    "srgb_to_linear",
]

_INT_MAX = {np.dtype(np.uint8): 255, np.dtype(np.uint16): 65535}


def linear_to_srgb(linear: FloatArray) -> FloatArray:
    """Encode linear values with the sRGB curve (no clipping).

    Parameters
    ----------
    linear
        Scene-linear values, any shape; 1.0 = display white.

    Returns
    -------
    ndarray
        Encoded values (0..1 for inputs in 0..1), float32 or the input's float type.
        Negative inputs are mirrored (odd extension).

    Examples
    --------
    >>> round(float(linear_to_srgb(np.float32(0.18))), 4)
    0.4614
    """
    x = np.asarray(linear, dtype=np.result_type(linear, np.float32))
    a = np.abs(x)
    y = np.where(a <= 0.0031308, 12.92 * a, 1.055 * np.power(a, 1 / 2.4) - 0.055)
    return np.copysign(y, x).astype(x.dtype, copy=False)


def srgb_to_linear(encoded: FloatArray) -> FloatArray:
    """Decode sRGB-encoded values (0..1) to linear light (the inverse of :func:`linear_to_srgb`).

    Examples
    --------
    >>> round(float(srgb_to_linear(np.float32(128 / 255))), 4)
    0.2159
    """
    x = np.asarray(encoded, dtype=np.result_type(encoded, np.float32))
    a = np.abs(x)
    y = np.where(a <= 0.04045, a / 12.92, np.power((a + 0.055) / 1.055, 2.4))
    return np.copysign(y, x).astype(x.dtype, copy=False)


@functools.lru_cache(maxsize=1)
def _half_to_srgb8() -> NDArray[np.uint8]:
    """uint8 sRGB code for every float16 bit pattern (NaN → 0, clipped to 0..255)."""
    values = np.arange(65536, dtype=np.uint32).astype(np.uint16).view(np.float16)
    values = np.nan_to_num(values.astype(np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    codes = np.rint(linear_to_srgb(np.clip(values, 0.0, 1.0)) * 255.0)
    lut = codes.astype(np.uint8)
    lut.setflags(write=False)
    return lut


@functools.lru_cache(maxsize=2)
def _decode_lut(dtype: np.dtype) -> NDArray[np.float32]:
    top = _INT_MAX[dtype]
    lut = srgb_to_linear(np.arange(top + 1, dtype=np.float64) / top).astype(np.float32)
    lut.setflags(write=False)
    return lut


def _encode_int(linear: np.ndarray, dtype: np.dtype) -> np.ndarray:
    if dtype == np.uint8:
        with np.errstate(over="ignore", invalid="ignore"):
            bits = np.asarray(linear, np.float32).astype(np.float16).view(np.uint16)
        return _half_to_srgb8()[bits]
    top = _INT_MAX[dtype]
    clipped = np.clip(np.nan_to_num(linear, nan=0.0), 0.0, 1.0)
    return np.rint(linear_to_srgb(clipped) * top).astype(dtype)


def _rescale_int(pixels: np.ndarray, dtype: np.dtype) -> np.ndarray:
    src_top, dst_top = _INT_MAX[pixels.dtype], _INT_MAX[dtype]
    scaled = np.rint(pixels.astype(np.float32) * (dst_top / src_top))
    return scaled.astype(dtype)


def convert_pixels(
    pixels: Image, out_dtype: np.dtype, *, alpha: int | None = None
) -> np.ndarray:
    """Convert pixels to ``out_dtype`` following the minimal colour path.

    Parameters
    ----------
    pixels
        ``(H, W[, C])``. Float = scene-linear; uint8/uint16 = sRGB-encoded.
    out_dtype
        uint8, uint16, float16, float32 or float64.
    alpha
        Index of an alpha channel (rescaled/clipped, never curve-encoded), or None.

    Returns
    -------
    ndarray
        Same shape, ``out_dtype``.
    """
    pixels = np.asarray(pixels)
    src, dst = pixels.dtype, np.dtype(out_dtype)
    src_int, dst_int = src in _INT_MAX, dst in _INT_MAX
    if not (src_int or src.kind == "f") or not (dst_int or dst.kind == "f"):
        raise ShapeError(f"cannot convert pixel type {src} to {dst}")
    if src == dst:
        return pixels
    if src_int and dst_int:
        return _rescale_int(pixels, dst)
    if src_int:  # encoded → linear float
        out = _decode_lut(src)[pixels].astype(dst, copy=False)
        if alpha is not None:
            out[..., alpha] = pixels[..., alpha] / np.float32(_INT_MAX[src])
        return out
    if not dst_int:  # float → float: values unchanged
        return pixels.astype(dst)
    out = _encode_int(pixels, dst)
    if alpha is not None:
        top = _INT_MAX[dst]
        a = np.clip(np.nan_to_num(pixels[..., alpha], nan=0.0), 0.0, 1.0)
        out[..., alpha] = np.rint(a * top).astype(dst)
    return out
