"""Decode image files into arrays, optionally while the caller works on the top rows."""

from __future__ import annotations

import os
import threading

import numpy as np

from ..errors import ImageIOError
from .info import FORMAT_DTYPES, ImageInfo, clear_oiio_error, info_of, open_input

__all__ = ["ImageReader", "read_image", "read_pixels"]


class ImageReader:
    """Read an image's scanlines into one array, optionally in a background thread.

    Lets a caller start on the top of an image (e.g. the left eye of an
    over/under frame) while the bottom is still being decoded. OpenImageIO
    releases the GIL while it decodes.

    Parameters
    ----------
    path
        The image file (first subimage).
    chunk_rows
        Rows decoded per step.

    Attributes
    ----------
    info : ImageInfo
    pixels : ndarray
        ``(H, W, C)`` array being filled (uint8/uint16 for integer files,
        float32 otherwise); rows are valid once :meth:`wait_rows` returned.
    """

    def __init__(self, path: str | os.PathLike[str], chunk_rows: int = 256) -> None:
        self._path = os.fspath(path)
        self._inp = open_input(path)
        self.info = info_of(self._path, self._inp)
        stored = FORMAT_DTYPES.get(self.info.pixel_type)
        # Integers stay integers; every float type is read as float32 (the type
        # OpenCV resamples); anything else is converted to float32.
        self._fmt = self.info.pixel_type if stored in (np.uint8, np.uint16) else "float"
        dtype = np.uint8 if self._fmt == "uint8" else np.uint16 if self._fmt == "uint16" else np.float32
        spec = self._inp.spec()
        self._origin = (int(spec.y), int(spec.z))
        self.pixels = np.empty((self.info.height, self.info.width, spec.nchannels), dtype)
        # Tiled files are read whole (scanline access is refused for them).
        self._chunk = self.info.height if spec.tile_width else max(1, int(chunk_rows))
        self._tiled = bool(spec.tile_width)
        self._done = 0
        self._error: ImageIOError | None = None
        self._cancelled = False
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(H, W, C)`` of the image."""
        return self.pixels.shape  # type: ignore[return-value]

    def _run(self) -> None:
        h, nch = self.pixels.shape[0], self.pixels.shape[2]
        y0, z = self._origin
        try:
            for r0 in range(0, h, self._chunk):
                if self._cancelled:
                    raise ImageIOError(f"reading {self._path} was cancelled")
                r1 = min(h, r0 + self._chunk)
                if self._tiled:
                    rows = self._inp.read_image(0, 0, 0, nch, self._fmt)
                else:
                    rows = self._inp.read_scanlines(0, 0, y0 + r0, y0 + r1, z, 0, nch, self._fmt)
                if rows is None:
                    reason = (self._inp.geterror() or clear_oiio_error() or "read failed")
                    raise ImageIOError(
                        f"cannot read pixels of {self._path}: {reason.splitlines()[0]}"
                    )
                self.pixels[r0:r1] = np.asarray(rows).reshape(r1 - r0, -1, nch)
                with self._cond:
                    self._done = r1
                    self._cond.notify_all()
        except ImageIOError as exc:
            with self._cond:
                self._error = exc
                self._cond.notify_all()
        finally:
            self._inp.close()

    def start(self) -> ImageReader:
        """Start decoding in a background thread; returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="panoconv-read", daemon=True)
            self._thread.start()
        return self

    def wait_rows(self, stop: int) -> None:
        """Block until rows ``[0, stop)`` are decoded.

        Raises
        ------
        ImageIOError
            If decoding failed (e.g. a truncated file).
        """
        if self._thread is None:  # not started: decode here, synchronously
            self._thread = threading.current_thread()
            self._run()
        with self._cond:
            while self._done < stop and self._error is None:
                self._cond.wait()
            if self._error is not None:
                raise self._error

    def cancel(self) -> None:
        """Stop decoding at the next chunk (rows already decoded stay valid)."""
        self._cancelled = True

    def result(self) -> np.ndarray:
        """Wait for the whole image and return it."""
        self.wait_rows(self.pixels.shape[0])
        return self.pixels


def read_pixels(path: str | os.PathLike[str]) -> tuple[np.ndarray, ImageInfo]:
    reader = ImageReader(path)
    return reader.result(), reader.info


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """Read an image file into an array.

    Parameters
    ----------
    path
        Any file OpenImageIO reads (EXR, JPEG, PNG, TIFF, …); the first subimage.

    Returns
    -------
    ndarray
        ``(H, W, C)``: uint8 or uint16 for 8/16-bit integer files (values as
        stored, i.e. usually sRGB-encoded), float32 for half, float and every
        other type (values as stored, usually scene-linear).

    Raises
    ------
    ImageIOError
        If the file is missing, not an image, or truncated.
    """
    return read_pixels(path)[0]
