"""Apply a :class:`~panoconv.remap.RemapTable` to pixels with OpenCV.

An equirect eye is sampled in place with a wrapping border (the ±180° seam),
then the few output pixels near the poles are sampled again from a small pole
cap; a cube is first laid out as the padded 3 × 2 face atlas (:func:`pad_cube`).
One ``cv2.remap`` with the table's cached fixed-point maps does the bulk; all
channels are remapped together.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType

import cv2
import numpy as np

from ._typing import Image
from .errors import ShapeError, validate_choice
from .remap import RemapTable, _atlas_origin

__all__ = [
    "INTERPOLATIONS",
    "apply_remap",
    "pad_cube",
    "working_dtype",
]

INTERPOLATIONS: Mapping[str, int] = MappingProxyType(
    {
        "nearest": cv2.INTER_NEAREST,
        "bilinear": cv2.INTER_LINEAR,
        "bicubic": cv2.INTER_CUBIC,
        "lanczos": cv2.INTER_LANCZOS4,
    }
)
"""Interpolation names and the OpenCV flags they stand for."""

_CV_DTYPES = (np.uint8, np.uint16, np.int16, np.float32, np.float64)
_TILE = 16384  # OpenCV's remap needs output sides below SHRT_MAX; tile beyond this
_MAX_CHANNELS = 4


def working_dtype(dtype: np.dtype) -> np.dtype:
    """Return the dtype pixels are remapped in: the input's, or float32 for half.

    Raises
    ------
    ShapeError
        For dtypes panoconv cannot sample (bool, complex, 32/64-bit integers).
    """
    dtype = np.dtype(dtype)
    if dtype == np.float16:
        return np.dtype(np.float32)
    if dtype.type not in _CV_DTYPES:
        raise ShapeError(
            f"pixel type {dtype} is not supported; use uint8, uint16, float16, "
            "float32 or float64"
        )
    return dtype


def _padded_empty(shape: tuple[int, int], like: np.ndarray) -> np.ndarray:
    dtype = working_dtype(like.dtype)
    return np.empty(shape + like.shape[2:], dtype)


def _fill_padding(padded: np.ndarray, table: RemapTable) -> np.ndarray:
    flat = padded.reshape(padded.shape[0] * padded.shape[1], -1)
    flat[table.pad_dst] = flat[table.pad_src]
    return padded


def pad_cube(faces: Sequence[Image], table: RemapTable) -> np.ndarray:
    """Lay out six faces as a 3 × 2 atlas, each face padded with its neighbours.

    Parameters
    ----------
    faces
        Six ``(N, N[, C])`` faces in slot order (views are fine).
    table
        A cube-source table.

    Returns
    -------
    ndarray
        The padded atlas, ``table.padded_shape`` plus channels, working dtype.
    """
    n = table.source_size[0]
    if table.source != "cube" or len(faces) != 6 or any(
        f.shape[:2] != (n, n) for f in faces
    ):
        raise ShapeError(
            f"six {n}×{n} faces expected, got {[f.shape[:2] for f in faces]}",
            expected=f"6 × ({n}, {n})",
        )
    atlas = _padded_empty(table.padded_shape, faces[0])
    for slot, face in enumerate(faces):
        row, col = _atlas_origin(slot, n)
        atlas[row : row + n, col : col + n] = face
    # The atlas cells' unused gaps stay uninitialised; no map points there.
    return _fill_padding(atlas, table)


def _remap(src: np.ndarray, m1: np.ndarray, m2: np.ndarray, flag: int, dst: np.ndarray,
           border: int = cv2.BORDER_REPLICATE) -> None:
    """cv2.remap in tiles of at most _TILE per side, channels in groups of four."""
    rows, cols = m1.shape[:2]
    whole_m2 = m2.size == 0
    channels = 1 if src.ndim == 2 else src.shape[2]
    for r0 in range(0, rows, _TILE):
        for c0 in range(0, cols, _TILE):
            tile = (slice(r0, r0 + _TILE), slice(c0, c0 + _TILE))
            map2 = None if whole_m2 else m2[tile]
            if channels <= _MAX_CHANNELS:
                out = dst[tile]
                res = cv2.remap(src, m1[tile], map2, flag, dst=out, borderMode=border)
                if res is not out:  # OpenCV made a new array: copy it in
                    out[...] = res.reshape(out.shape)
                continue
            for k in range(0, channels, _MAX_CHANNELS):
                part = np.ascontiguousarray(src[..., k : k + _MAX_CHANNELS])
                res = cv2.remap(part, m1[tile], map2, flag, borderMode=border)
                target = dst[tile + (slice(k, k + _MAX_CHANNELS),)]
                target[...] = res.reshape(target.shape)


def _patch_poles(eye: np.ndarray, table: RemapTable, flag: int, out: np.ndarray,
                 rows: slice) -> None:
    """Resample the output pixels near the poles from the pole cap (see remap)."""
    cols = table.shape[1]
    out_rows = table.patch_dst // cols
    sel = (out_rows >= rows.start) & (out_rows < rows.stop)
    if not sel.any():
        return
    w = table.source_size[1]
    cap = eye[table.cap_src // w, table.cap_src % w]  # (cap rows, cap cols[, C])
    xs = np.ascontiguousarray(table.patch_x[sel][None, :])
    ys = np.ascontiguousarray(table.patch_y[sel][None, :])
    values = np.empty((1, xs.shape[1]) + eye.shape[2:], eye.dtype)
    m1, m2 = cv2.convertMaps(xs, ys, cv2.CV_16SC2, nninterpolation=flag == cv2.INTER_NEAREST)
    _remap(cap, m1, m2 if m2 is not None else np.zeros(0, np.uint16), flag, values)
    out[out_rows[sel] - rows.start, table.patch_dst[sel] % cols] = values[0]


def apply_remap(
    source: np.ndarray,
    table: RemapTable,
    interp: str = "bilinear",
    out: np.ndarray | None = None,
    rows: slice | None = None,
) -> np.ndarray:
    """Sample a source at the table's coordinates.

    Parameters
    ----------
    source
        For an equirect table, the ``(H, W[, C])`` eye itself (a view is fine);
        for a cube table, the atlas from :func:`pad_cube`.
    table
        The remap table.
    interp
        One of :data:`INTERPOLATIONS`.
    out
        Optional array of the output's shape (+ channels) and the working dtype
        to write into (a view into a larger image is fine).
    rows
        Only compute this band of output rows (a slice with step 1).

    Returns
    -------
    ndarray
        ``table.shape`` (or the band of it) plus the source's channel axis, in
        the working dtype (float16 sources are sampled as float32).
    """
    validate_choice("interpolation", interp, tuple(INTERPOLATIONS))
    if source.shape[:2] != table.padded_shape:
        raise ShapeError(
            f"source of shape {table.padded_shape} expected, got {source.shape[:2]}",
            expected=str(table.padded_shape),
            actual=source.shape,
        )
    dtype = working_dtype(source.dtype)
    if source.dtype != dtype:
        source = source.astype(dtype)
    rows = slice(0, table.shape[0]) if rows is None else slice(*rows.indices(table.shape[0])[:2])
    shape = (rows.stop - rows.start, table.shape[1]) + source.shape[2:]
    if out is None:
        out = np.empty(shape, dtype)
    elif out.shape != shape or out.dtype != dtype:
        raise ShapeError(
            f"out must be {shape} {dtype}, got {out.shape} {out.dtype}",
            expected=str(shape),
            actual=out.shape,
        )
    m1, m2 = table.fixed_point_maps(nearest=interp == "nearest")
    flag = INTERPOLATIONS[interp]
    wrap = table.source == "equirect"
    _remap(source, m1[rows], m2[rows] if m2.size else m2, flag, out,
           cv2.BORDER_WRAP if wrap else cv2.BORDER_REPLICATE)
    if wrap:
        _patch_poles(source, table, flag, out, rows)
    return out
