"""Encode arrays into image files, row band by row band, atomically."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import OpenImageIO as oiio

from .._typing import Image
from ..errors import ImageIOError
from .info import clear_oiio_error
from .paths import tmp_name

__all__ = ["ImageWriter", "output_format", "write_image", "write_images"]


def output_format(path: str | os.PathLike[str]) -> str:
    """OpenImageIO's format name for writing ``path`` (``"jpeg"``, ``"openexr"`` …), or ``""``."""
    out = oiio.ImageOutput.create(os.fspath(path))
    if out is None:
        clear_oiio_error()
        return ""
    return str(out.format_name())


def _spec_for(
    shape: tuple[int, ...],
    dtype: np.dtype,
    format_name: str,
    quality: int,
    attributes: Mapping[str, Any],
    channel_names: Sequence[str] | None,
) -> Any:
    height, width, channels = shape
    type_names = {np.uint8: "uint8", np.uint16: "uint16", np.float16: "half",
                  np.float32: "float", np.float64: "double"}
    type_name = type_names.get(dtype.type)
    if type_name is None:
        raise ImageIOError(f"cannot write pixel type {dtype}")
    spec = oiio.ImageSpec(width, height, channels, type_name)
    if channel_names is not None and len(channel_names) == channels:
        spec.channelnames = tuple(channel_names)
    for name, value in attributes.items():
        if isinstance(value, (tuple, list)):  # e.g. EXR chromaticities: float[8]
            spec.attribute(name, oiio.TypeDesc(f"float[{len(value)}]"), tuple(map(float, value)))
        else:
            spec.attribute(name, value)
    if format_name == "jpeg":
        spec.attribute("Compression", f"jpeg:{int(quality)}")
        spec.attribute("jpeg:subsampling", "4:4:4")
    elif format_name == "openexr" and "compression" not in attributes:
        spec.attribute("compression", "zip")
    return spec


class ImageWriter:
    """Write an image row band by row band into a temporary file; commit renames it.

    Rows must come in order, top to bottom. Nothing appears under ``path``
    until :meth:`commit`; :meth:`abort` (or leaving a ``with`` block by an
    exception) removes the temporary file.

    Parameters
    ----------
    path
        Target file; the extension picks the format.
    shape
        ``(H, W, C)`` of the whole image.
    dtype
        Stored type: uint8, uint16, float16 (half), float32, float64.
    quality
        JPEG quality 1–100 (JPEGs are written with 4:4:4 chroma).
    attributes
        Metadata attributes to set, name → value.
    channel_names
        Channel names for formats that store them (EXR).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        shape: tuple[int, int, int],
        dtype: np.dtype | type,
        *,
        quality: int = 95,
        attributes: Mapping[str, Any] | None = None,
        channel_names: Sequence[str] | None = None,
    ) -> None:
        self.path = os.fspath(path)
        self.shape = tuple(int(v) for v in shape)
        self.dtype = np.dtype(dtype)
        self._tmp = tmp_name(self.path)
        self._row = 0
        self._closed = False
        self._committed = False
        out = oiio.ImageOutput.create(self.path)
        if out is None:
            clear_oiio_error()
            raise ImageIOError(f"no image writer for {self.path}")
        fmt = str(out.format_name())
        if fmt == "jpeg" and self.dtype != np.uint8:
            raise ImageIOError(f"JPEG stores 8-bit pixels; got {self.dtype} for {self.path}")
        spec = _spec_for(self.shape, self.dtype, fmt, quality, attributes or {}, channel_names)
        if not out.open(self._tmp, spec):
            reason = out.geterror() or clear_oiio_error()
            with contextlib.suppress(FileNotFoundError):
                os.remove(self._tmp)
            raise ImageIOError(f"cannot write {self.path}: {reason}")
        self._out = out

    def write_rows(self, rows: Image) -> None:
        """Append the next ``(n, W[, C])`` rows."""
        if self._closed:
            raise ImageIOError(f"{self.path}: writer already closed")
        rows = np.asarray(rows)
        if rows.ndim == 2:
            rows = rows[:, :, None]
        n = rows.shape[0]
        if rows.shape[1:] != self.shape[1:] or rows.dtype != self.dtype or (
            self._row + n > self.shape[0]
        ):
            self.abort()
            raise ImageIOError(
                f"rows {rows.shape} {rows.dtype} do not fit {self.path} "
                f"({self.shape} {self.dtype}, {self._row} rows written)"
            )
        if not self._out.write_scanlines(self._row, self._row + n, 0,
                                         np.ascontiguousarray(rows)):
            reason = self._out.geterror() or clear_oiio_error()
            self.abort()
            raise ImageIOError(f"cannot write {self.path}: {reason}")
        self._row += n

    def finish(self) -> None:
        """Close the temporary file (all rows must be written); the target is untouched."""
        if self._closed:
            return
        if self._row != self.shape[0]:
            self.abort()
            raise ImageIOError(f"{self.path}: {self._row} of {self.shape[0]} rows written")
        ok = self._out.close()
        self._closed = True
        if not ok:
            reason = self._out.geterror() or clear_oiio_error()
            self.abort()
            raise ImageIOError(f"cannot write {self.path}: {reason}")

    def commit(self) -> None:
        """Finish, then move the complete file into place (atomic rename)."""
        self.finish()
        os.replace(self._tmp, self.path)
        self._committed = True

    def abort(self) -> None:
        """Discard everything written so far (no effect after :meth:`commit`)."""
        if self._committed:
            return
        if not self._closed:
            self._closed = True
            with contextlib.suppress(Exception):
                self._out.close()
        with contextlib.suppress(FileNotFoundError):
            os.remove(self._tmp)

    def __enter__(self) -> ImageWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if not self._committed:  # an exception, or no commit: discard
            self.abort()


def write_images(
    paths: Sequence[str | os.PathLike[str]],
    images: Sequence[Image],
    *,
    quality: int = 95,
    attributes: Mapping[str, Any] | None = None,
    channel_names: Sequence[str] | None = None,
) -> None:
    """Write several images all-or-nothing: every file is complete, or none is replaced.

    Parameters
    ----------
    paths
        Target files; the extension picks the format.
    images
        ``(H, W[, C])`` arrays, one per path; the dtype is the stored type (uint8,
        uint16, float16 → half, float32, float64). Pixel values are written as
        given: no colour conversion here.
    quality, attributes, channel_names
        As for :class:`ImageWriter`.

    Raises
    ------
    ImageIOError
        If any file cannot be written (nothing is replaced then).
    """
    if len(paths) != len(images):
        raise ValueError("one image per path")
    writers: list[ImageWriter] = []
    try:
        for path, image in zip(paths, images):
            image = np.asarray(image)
            shape = image.shape if image.ndim == 3 else image.shape + (1,)
            writer = ImageWriter(path, shape, image.dtype, quality=quality,
                                 attributes=attributes, channel_names=channel_names)
            writers.append(writer)
            writer.write_rows(image)
            writer.finish()
        for writer in writers:
            writer.commit()
    except BaseException:
        for writer in writers:
            writer.abort()
        raise


def write_image(
    path: str | os.PathLike[str],
    image: Image,
    *,
    quality: int = 95,
    attributes: Mapping[str, Any] | None = None,
    channel_names: Sequence[str] | None = None,
) -> None:
    """Write an image atomically (see :func:`write_images` for the parameters).

    Examples
    --------
    >>> import tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "grey.png")
    >>> write_image(path, np.full((2, 4, 3), 128, np.uint8))
    >>> read_image(path)[0, 0].tolist()
    [128, 128, 128]
    """
    write_images([path], [image], quality=quality, attributes=attributes,
                 channel_names=channel_names)
