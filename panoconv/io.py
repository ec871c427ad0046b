"""Image files through OpenImageIO; the only module that imports it.

Reads EXR (half/float, scanline or tiled, any compression), JPEG, PNG, TIFF and
whatever else OpenImageIO reads; writes JPEG, PNG, TIFF, EXR and more. Writes
are atomic: a temporary file in the target folder, renamed over the target
only once complete, so a killed process never leaves a half-written output.
"""

from __future__ import annotations

import contextlib
import functools
import os
import secrets
import threading
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import OpenImageIO as oiio

from ._typing import Image
from .errors import ImageIOError

__all__ = [
    "ImageInfo",
    "ImageReader",
    "ImageWriter",
    "atomic_path",
    "check_output_path",
    "ocio_apply",
    "ocio_chromaticities",
    "ocio_config",
    "ocio_describe",
    "ocio_display_colorspace",
    "ocio_resolve",
    "output_format",
    "read_image",
    "read_image_info",
    "write_image",
    "write_images",
]

# Attributes that still describe an image after reprojection; everything else
# (resolution, tiling, compression details, thumbnails, projection metadata)
# no longer applies and is dropped.
_CARRIED_ATTRIBUTES = (
    "Artist",
    "Copyright",
    "DateTime",
    "DocumentName",
    "HostComputer",
    "ImageDescription",
    "Make",
    "Model",
    "Exif:DateTimeOriginal",
    "Exif:DateTimeDigitized",
    "capDate",
    "owner",
    "comments",
    "framesPerSecond",
    "timeCode",
    "smpte:TimeCode",
    "chromaticities",
)
_FORMAT_DTYPES = {
    "uint8": np.uint8,
    "uint16": np.uint16,
    "half": np.float16,
    "float": np.float32,
    "double": np.float64,
}


@dataclass(frozen=True)
class ImageInfo:
    """What a file holds, without its pixels.

    Attributes
    ----------
    path
        The file.
    width, height
        Pixels.
    channels
        Channel names, e.g. ``("R", "G", "B", "A")``.
    pixel_type
        OpenImageIO's name of the stored type: ``"uint8"``, ``"uint16"``,
        ``"half"``, ``"float"`` …
    file_format
        OpenImageIO's format name: ``"openexr"``, ``"jpeg"``, ``"png"``, ``"tiff"``.
    colorspace
        The ``oiio:ColorSpace`` attribute, or ``""`` if the file names none.
    attributes
        Every other metadata attribute, name → value.
    """

    path: str
    width: int
    height: int
    channels: tuple[str, ...]
    pixel_type: str
    file_format: str
    colorspace: str
    attributes: Mapping[str, Any] = field(default_factory=dict)

    @property
    def is_float(self) -> bool:
        """True for half, float and double files."""
        return self.pixel_type in ("half", "float", "double")

    def carried_attributes(self) -> dict[str, Any]:
        """Return the attributes that still apply after a reprojection."""
        return {k: self.attributes[k] for k in _CARRIED_ATTRIBUTES if k in self.attributes}


def _clear_oiio_error() -> str:
    return str(oiio.geterror()).strip()


def _open(path: str | os.PathLike[str]) -> Any:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise ImageIOError(f"no such file: {path}")
    if os.path.isdir(path):
        raise ImageIOError(f"is a folder, not an image: {path}")
    inp = oiio.ImageInput.open(path)
    if inp is None:
        reason = _clear_oiio_error().splitlines()
        raise ImageIOError(f"cannot read {path} as an image: {reason[0] if reason else 'unknown format'}")
    return inp


def _info(path: str, inp: Any) -> ImageInfo:
    spec = inp.spec()
    attributes = {p.name: p.value for p in spec.extra_attribs}
    return ImageInfo(
        path=path,
        width=int(spec.width),
        height=int(spec.height),
        channels=tuple(spec.channelnames),
        pixel_type=str(spec.format),
        file_format=str(inp.format_name()),
        colorspace=str(attributes.pop("oiio:ColorSpace", "")),
        attributes=attributes,
    )


def read_image_info(path: str | os.PathLike[str]) -> ImageInfo:
    """Read a file's size, channels, pixel type and metadata, not its pixels.

    Raises
    ------
    ImageIOError
        If the file is missing or not an image OpenImageIO can read.
    """
    inp = _open(path)
    try:
        return _info(os.fspath(path), inp)
    finally:
        inp.close()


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
        self._inp = _open(path)
        self.info = _info(self._path, self._inp)
        stored = _FORMAT_DTYPES.get(self.info.pixel_type)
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
                    reason = (self._inp.geterror() or _clear_oiio_error() or "read failed")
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


def _read(path: str | os.PathLike[str]) -> tuple[np.ndarray, ImageInfo]:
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
    return _read(path)[0]


def _tmp_name(path: str) -> str:
    folder, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    return os.path.join(folder, f".{stem}.panoconv-{secrets.token_hex(4)}{ext}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[str]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    The temporary file keeps the extension (writers pick formats by it) and is
    removed if the block raises or the process is interrupted.
    """
    target = os.fspath(path)
    tmp = _tmp_name(target)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)


def check_output_path(
    path: str | os.PathLike[str], inputs: Sequence[str | os.PathLike[str]] = ()
) -> str:
    """Check that ``path`` can be written, before any work is done.

    Raises
    ------
    ImageIOError
        If its folder does not exist, no writer knows its extension, or it is
        the same file as one of ``inputs``.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ImageIOError(f"output folder does not exist: {folder}")
    if os.path.isdir(path):
        raise ImageIOError(f"output is a folder, not a file name: {path}")
    for other in inputs:
        other = os.fspath(other)
        same = os.path.realpath(path) == os.path.realpath(other)
        if not same and os.path.exists(path) and os.path.exists(other):
            same = os.path.samefile(path, other)
        if same:
            raise ImageIOError(f"output would overwrite the input: {path}")
    out = oiio.ImageOutput.create(path)
    if out is None:
        _clear_oiio_error()
        ext = os.path.splitext(path)[1] or "(none)"
        raise ImageIOError(f"no image writer for extension {ext} of {path}")
    return path


# ---- OpenColorIO through OpenImageIO (its wheel carries OCIO and ocio://default) ----


@functools.lru_cache(maxsize=4)
def ocio_config(name: str) -> Any:
    """Load an OCIO config (a path or a built-in ``ocio://`` URI), cached.

    Raises
    ------
    ImageIOError
        If it cannot be loaded.
    """
    config = oiio.ColorConfig(name)
    error = config.geterror() if hasattr(config, "geterror") else ""
    if error or config.getNumColorSpaces() == 0:
        raise ImageIOError(f"cannot load OCIO config {name!r}: {error or 'no colour spaces'}")
    return config


def ocio_describe(name: str) -> dict[str, Any]:
    """Colour spaces (with aliases), displays and their views, and roles of a config."""
    config = ocio_config(name)
    spaces = list(config.getColorSpaceNames())
    return {
        "config": name,
        "colorspaces": {s: list(config.getAliases(s)) for s in spaces},
        "linear": [s for s in spaces if config.isColorSpaceLinear(s)],
        "displays": {d: list(config.getViewNames(d)) for d in config.getDisplayNames()},
        "default_display": config.getDefaultDisplayName(),
        "roles": {r: config.getColorSpaceNameByRole(r) for r in config.getRoles()},
    }


def ocio_resolve(name: str, colorspace: str) -> str:
    """The canonical name of a colour space, alias or role in a config, or ``""``."""
    config = ocio_config(name)
    resolved = str(config.resolve(colorspace))
    return resolved if resolved in config.getColorSpaceNames() else ""


def ocio_display_colorspace(name: str, display: str, view: str) -> str:
    """The colour space a display/view produces, or ``""`` if the config names none."""
    try:
        return str(ocio_config(name).getDisplayViewColorSpaceName(display, view))
    except Exception:  # configs without display colour spaces
        return ""


def ocio_chromaticities(name: str, colorspace: str) -> tuple[float, ...]:
    """(rx, ry, gx, gy, bx, by, wx, wy) of a colour space, or () if it has none."""
    values = ocio_config(name).get_chromaticities(colorspace)
    return tuple(float(v) for v in values) if values else ()


def ocio_apply(
    pixels: np.ndarray,
    config: str,
    source: str,
    target: str = "",
    display: str = "",
    view: str = "",
) -> np.ndarray:
    """Apply an OCIO colour-space conversion, or a display/view transform, to float pixels.

    Parameters
    ----------
    pixels
        ``(H, W, C)`` float32, C ≥ 3 (channels past the third are left alone).
    config, source
        OCIO config and the pixels' colour space.
    target
        Destination colour space, or
    display, view
        a display and view.

    Returns
    -------
    ndarray
        float32, same shape.
    """
    pixels = np.ascontiguousarray(pixels, np.float32)
    buf = oiio.ImageBuf(pixels)
    roi = oiio.ROI(0, pixels.shape[1], 0, pixels.shape[0], 0, 1, 0, 3)
    if display:
        out = oiio.ImageBufAlgo.ociodisplay(buf, display, view, source, unpremult=False,
                                            colorconfig=config, roi=roi)
    else:
        out = oiio.ImageBufAlgo.colorconvert(buf, source, target, unpremult=False,
                                             colorconfig=config, roi=roi)
    if out.has_error:
        raise ImageIOError(f"OCIO transform failed: {out.geterror()}")
    result = pixels.copy()
    result[..., :3] = np.asarray(out.get_pixels(oiio.FLOAT)).reshape(pixels.shape[:2] + (-1,))[..., :3]
    return result


def output_format(path: str | os.PathLike[str]) -> str:
    """OpenImageIO's format name for writing ``path`` (``"jpeg"``, ``"openexr"`` …), or ``""``."""
    out = oiio.ImageOutput.create(os.fspath(path))
    if out is None:
        _clear_oiio_error()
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
        self._tmp = _tmp_name(self.path)
        self._row = 0
        self._closed = False
        self._committed = False
        out = oiio.ImageOutput.create(self.path)
        if out is None:
            _clear_oiio_error()
            raise ImageIOError(f"no image writer for {self.path}")
        fmt = str(out.format_name())
        if fmt == "jpeg" and self.dtype != np.uint8:
            raise ImageIOError(f"JPEG stores 8-bit pixels; got {self.dtype} for {self.path}")
        spec = _spec_for(self.shape, self.dtype, fmt, quality, attributes or {}, channel_names)
        if not out.open(self._tmp, spec):
            reason = out.geterror() or _clear_oiio_error()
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
            reason = self._out.geterror() or _clear_oiio_error()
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
            reason = self._out.geterror() or _clear_oiio_error()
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
