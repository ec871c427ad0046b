"""Whole reprojections of arrays: equirect ⇄ cube, composing layouts, remap and sampling."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from ._typing import Image
from .errors import OptionError, ShapeError, check_positive_int, validate_choice
from .geometry import CUBE_CONVENTIONS
from .layouts import (
    CUBE_EYE_ORDER,
    CUBE_LAYOUTS,
    STEREO_PACKINGS,
    cube_eye_slices,
    cube_face_slices,
    cube_shape,
    detect_cube_layout,
    detect_equirect_packing,
    equirect_eye_slices,
    equirect_shape,
)
from .remap import cube_to_equirect_table, equirect_to_cube_table
from .sampling import INTERPOLATIONS, apply_remap, pad_cube, working_dtype

__all__ = ["cube2equi", "equi2cube", "equi2cube_bands"]


def _check_image(image: Image, ndims: tuple[int, ...] = (2, 3)) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim not in ndims or 0 in image.shape:
        raise ShapeError(
            f"image must be an array of shape (H, W) or (H, W, C), got {image.shape}",
            expected="(H, W[, C])",
            actual=image.shape,
        )
    working_dtype(image.dtype)
    return image


def equi2cube(
    image: Image,
    *,
    stereo: str | None = None,
    face_size: int = 1536,
    layout: str = "strip",
    convention: str = "gearvr",
    interp: str = "bilinear",
) -> np.ndarray:
    """Convert an equirect panorama (mono or stereo) to a packed cube.

    Parameters
    ----------
    image
        ``(H, W[, C])`` equirect: 2:1 mono, or two 2:1 eyes packed as ``stereo``
        says. uint8, uint16, float16, float32 or float64; values are resampled
        as they are (no colour conversion).
    stereo
        ``None`` for mono, else the packing: ``"tb"`` (left eye on top),
        ``"bt"``, ``"lr"`` (left eye on the left) or ``"rl"``.
    face_size
        Face edge ``N``, pixels (the Gear VR app wants 1536).
    layout
        ``"strip"`` (vertical, N × 6N per eye), ``"hstrip"`` (6N × N per eye) or
        ``"faces"``.
    convention
        ``"gearvr"`` (default), ``"lefthanded"`` or ``"kartavr"``; see
        CONVENTIONS.md.
    interp
        ``"nearest"``, ``"bilinear"``, ``"bicubic"`` or ``"lanczos"``.

    Returns
    -------
    ndarray
        Same dtype and channels as ``image``. Strip: ``(6N·e, N[, C])``; hstrip:
        ``(N, 6N·e[, C])``; faces: ``(6e, N, N[, C])``; e = 2 for stereo, with the
        right eye's six faces first whatever the input's eye order.

    Raises
    ------
    LayoutError
        If the shape does not fit the packing (or mono 2:1 when ``stereo`` is None).
    OptionError
        For unknown option values or a face size ≤ 0.

    Examples
    --------
    >>> equi = np.zeros((8, 16, 3), np.float32)
    >>> equi2cube(equi, face_size=4).shape
    (24, 4, 3)
    """
    image = _check_image(image)
    n = check_positive_int("face_size", face_size)
    validate_choice("cube layout", layout, CUBE_LAYOUTS)
    validate_choice("cube convention", convention, tuple(CUBE_CONVENTIONS))
    validate_choice("interpolation", interp, tuple(INTERPOLATIONS))
    if stereo is not None:
        validate_choice("stereo packing", stereo, STEREO_PACKINGS)
    height, width = image.shape[:2]
    packing = detect_equirect_packing(
        height, width, stereo=stereo is not None, packing=stereo
    )
    packed_layout = "strip" if layout == "faces" else layout
    out = np.empty(cube_shape(n, packed_layout, packing is not None) + image.shape[2:],
                   working_dtype(image.dtype))
    for _ in equi2cube_bands(image, out, packing=packing, face_size=n, layout=packed_layout,
                             convention=convention, interp=interp):
        pass
    if layout == "faces":
        out = out.reshape((6 * (2 if packing else 1), n, n) + image.shape[2:])
    return out.astype(image.dtype, copy=False)


def equi2cube_bands(
    image: np.ndarray,
    out: np.ndarray,
    *,
    packing: str | None,
    face_size: int,
    layout: str = "strip",
    convention: str = "gearvr",
    interp: str = "bilinear",
    ready: Callable[[int], None] | None = None,
    prepare: Callable[[np.ndarray], np.ndarray] | None = None,
    band_rows: int | None = None,
) -> Iterator[tuple[int, int]]:
    """Fill a packed cube band by band, yielding finished output rows in order.

    The streaming core of :func:`equi2cube`: a caller can encode and write rows
    ``[r0, r1)`` of ``out`` as soon as they are yielded, while later bands are
    still being resampled. Eyes are processed in the order their source rows
    become available, so with ``ready`` the left eye of an over/under frame is
    resampled while its bottom half is still being decoded.

    Parameters
    ----------
    image
        ``(H, W[, C])`` equirect with the given ``packing`` (already checked).
    out
        ``cube_shape(face_size, layout, stereo)`` (+ channels) array of the
        working dtype, filled in place.
    packing, face_size, layout, convention, interp
        As for :func:`equi2cube` (``layout`` is ``"strip"`` or ``"hstrip"``).
    ready
        ``ready(stop)`` blocks until rows ``[0, stop)`` of ``image`` are valid.
    prepare
        ``prepare(eye) -> eye`` turns each eye's view into working pixels before
        it is sampled (repair NaN/Inf, decode to linear light); the result's dtype
        must be ``out``'s.
    band_rows
        Output rows per band; default one eye's whole block (fastest: OpenCV
        parallelises large remaps better). Streaming callers pass smaller bands.

    Yields
    ------
    tuple of int
        ``(r0, r1)``: rows of ``out`` complete, contiguous and in order.
    """
    height, width = image.shape[:2]
    eyes = equirect_eye_slices(height, width, packing)
    rows, cols = next(iter(eyes.values()))
    table = equirect_to_cube_table(cols.stop - cols.start, rows.stop - rows.start, face_size,
                                   layout, convention)
    blocks = cube_eye_slices(face_size, layout, packing is not None)
    needed = np.zeros(out.shape[0], np.int16)  # eyes covering each output row
    for block_rows, _ in blocks.values():
        needed[block_rows] += 1
    got = np.zeros_like(needed)
    emitted = 0
    band_rows = table.shape[0] if band_rows is None else max(1, int(band_rows))
    for eye in sorted(blocks, key=lambda e: eyes[e][0].stop):
        if ready is not None:
            ready(eyes[eye][0].stop)
        source = image[eyes[eye]]
        if prepare is not None:
            source = prepare(source)
        block_rows, block_cols = blocks[eye]
        for r0 in range(0, table.shape[0], band_rows):
            band = slice(r0, min(table.shape[0], r0 + band_rows))
            target = out[block_rows.start + band.start : block_rows.start + band.stop, block_cols]
            apply_remap(source, table, interp, out=target, rows=band)
            got[block_rows.start + band.start : block_rows.start + band.stop] += 1
            frontier = emitted
            while frontier < len(got) and got[frontier] == needed[frontier]:
                frontier += 1
            if frontier > emitted:
                yield emitted, frontier
                emitted = frontier


def _cube_faces(
    image: np.ndarray, layout: str, stereo: bool | None
) -> tuple[dict[str, list[np.ndarray]], int]:
    """Split a packed cube into per-eye lists of six face views."""
    if layout == "faces":
        if image.ndim not in (3, 4) or image.shape[0] not in (6, 12) or (
            image.shape[1] != image.shape[2]
        ):
            raise ShapeError(
                f"a face set must be (6 or 12, N, N[, C]), got {image.shape}",
                expected="(6e, N, N[, C])",
                actual=image.shape,
            )
        is_stereo = image.shape[0] == 12
        if stereo is not None and stereo != is_stereo:
            want = "12 faces (stereo)" if stereo else "6 faces (mono)"
            raise ShapeError(f"{want} expected, got {image.shape[0]}", actual=image.shape)
        n = image.shape[1]
        eyes = CUBE_EYE_ORDER if is_stereo else ("mono",)
        return {e: [image[6 * k + s] for s in range(6)] for k, e in enumerate(eyes)}, n
    image = _check_image(image)
    found = detect_cube_layout(image.shape[0], image.shape[1], layout=layout, stereo=stereo)
    n = found.face_size
    faces = {}
    for eye, block in cube_eye_slices(n, found.layout, found.stereo).items():
        eye_block = image[block]
        faces[eye] = [eye_block[s] for s in cube_face_slices(n, found.layout)]
    return faces, n


def cube2equi(
    image: Image,
    *,
    stereo: bool | None = None,
    out_stereo: str = "tb",
    width: int | None = None,
    layout: str = "strip",
    convention: str = "gearvr",
    interp: str = "bilinear",
) -> np.ndarray:
    """Convert a packed cube (mono or stereo) back to an equirect panorama.

    Parameters
    ----------
    image
        Strip ``(6N·e, N[, C])``, hstrip ``(N, 6N·e[, C])`` or face set
        ``(6e, N, N[, C])``; a stereo cube holds the right eye's faces first.
    stereo
        ``None`` to infer from the shape (12 faces = stereo), or ``True`` /
        ``False`` to require it.
    out_stereo
        Packing of a stereo output: ``"tb"`` (default, left eye on top), ``"bt"``,
        ``"lr"`` or ``"rl"``. Ignored for mono.
    width
        Width of one output eye, pixels, even; default ``4N``. Height is width/2.
    layout
        ``"strip"``, ``"hstrip"`` or ``"faces"`` (how ``image`` is packed).
    convention
        Cube convention of ``image``.
    interp
        ``"nearest"``, ``"bilinear"``, ``"bicubic"`` or ``"lanczos"``.

    Returns
    -------
    ndarray
        Equirect of the input's dtype and channels: ``(W/2, W[, C])`` mono, or two
        eyes packed as ``out_stereo`` says.

    Examples
    --------
    >>> strip = np.zeros((24, 4), np.uint8)
    >>> cube2equi(strip).shape
    (8, 16)
    """
    image = np.asarray(image)
    validate_choice("cube layout", layout, CUBE_LAYOUTS)
    validate_choice("cube convention", convention, tuple(CUBE_CONVENTIONS))
    validate_choice("interpolation", interp, tuple(INTERPOLATIONS))
    validate_choice("output stereo packing", out_stereo, STEREO_PACKINGS)
    working_dtype(image.dtype)
    faces, n = _cube_faces(image, layout, stereo)
    eye_w = 4 * n if width is None else width
    if isinstance(eye_w, bool) or int(eye_w) != eye_w or eye_w < 2 or eye_w % 2:
        raise OptionError(f"equirect width must be a positive even integer, got {width!r}")
    eye_w = int(eye_w)
    eye_h = eye_w // 2
    table = cube_to_equirect_table(n, eye_w, eye_h, convention)
    packing = out_stereo if "mono" not in faces else None
    channels = faces[next(iter(faces))][0].shape[2:]
    out_h, out_w = equirect_shape(eye_h, eye_w, packing)
    out = np.empty((out_h, out_w) + channels, working_dtype(image.dtype))
    slices = equirect_eye_slices(out_h, out_w, packing)
    for eye, eye_faces in faces.items():
        atlas = pad_cube(eye_faces, table)
        apply_remap(atlas, table, interp, out=out[slices[eye]])
        del atlas
    return out.astype(image.dtype, copy=False)
