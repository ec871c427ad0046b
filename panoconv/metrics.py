"""Image quality measures for panoramas: PSNR and solid-angle-weighted PSNR.

A plain PSNR over an equirect overweights the poles (every row has as many
pixels as the equator); WS-PSNR weights each pixel by the solid angle it covers
(Sun et al., "Weighted-to-Spherically-Uniform Quality Evaluation for
Omnidirectional Video", 2017): cos φ per equirect row, and
(1 + u² + v²)^(−3/2) per cube texel.
"""

from __future__ import annotations

import numpy as np

from . import geometry
from ._typing import FloatArray
from .errors import ShapeError

__all__ = ["psnr", "ws_psnr_cube", "ws_psnr_equirect"]


def _weighted_psnr(a: FloatArray, b: FloatArray, weight: np.ndarray, peak: float) -> float:
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    if a.shape != b.shape:
        raise ShapeError(f"images differ in shape: {a.shape} and {b.shape}", actual=a.shape)
    err = (a - b) ** 2
    if err.ndim == 3:
        err = err.mean(axis=2)
    w = np.broadcast_to(weight, err.shape)
    mse = float((err * w).sum() / w.sum())
    return float("inf") if mse == 0 else float(10 * np.log10(peak**2 / mse))


def psnr(a: FloatArray, b: FloatArray, peak: float = 1.0) -> float:
    """Peak signal-to-noise ratio, dB.

    Parameters
    ----------
    a, b
        Images of one shape, ``(H, W[, C])``.
    peak
        Peak value (1.0 for normalised float, 255 for 8-bit).

    Returns
    -------
    float
        ``10·log10(peak² / MSE)``; inf for identical images.
    """
    return _weighted_psnr(a, b, np.ones(np.shape(a)[:2]), peak)


def ws_psnr_equirect(a: FloatArray, b: FloatArray, peak: float = 1.0) -> float:
    """Solid-angle-weighted PSNR of two equirect images of one eye (weights cos φ)."""
    h = np.shape(a)[0]
    _, lat = geometry.pixel_to_lonlat(0.0, np.arange(h), 2 * h, h)
    return _weighted_psnr(a, b, np.cos(lat)[:, None], peak)


def ws_psnr_cube(a: FloatArray, b: FloatArray, peak: float = 1.0) -> float:
    """Solid-angle-weighted PSNR of two vertical strips (faces of N×N stacked).

    Each texel is weighted by the solid angle it subtends, ∝ (1 + u² + v²)^(−3/2).
    """
    h, n = np.shape(a)[:2]
    if h % n:
        raise ShapeError(f"a strip of square faces expected, got {np.shape(a)}", actual=np.shape(a))
    c = 2 * (np.arange(n) + 0.5) / n - 1
    face = (1 + c[None, :] ** 2 + c[:, None] ** 2) ** -1.5
    return _weighted_psnr(a, b, np.tile(face, (h // n, 1)), peak)
