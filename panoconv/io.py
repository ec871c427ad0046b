"""Image files through OpenImageIO; the only module that imports it.

Reads EXR (half/float, scanline or tiled, any compression), JPEG, PNG, TIFF and
whatever else OpenImageIO reads; writes JPEG, PNG, TIFF, EXR and more. Writes
are atomic: a temporary file in the target folder, renamed over the target
only once complete, so a killed process never leaves a half-written output.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import OpenImageIO as oiio

from ._typing import Image
from .errors import ImageIOError

__all__ = [
    "ImageInfo",
    "atomic_path",
    "check_output_path",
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


def _read(path: str | os.PathLike[str]) -> tuple[np.ndarray, ImageInfo]:
    inp = _open(path)
    try:
        info = _info(os.fspath(path), inp)
        spec = inp.spec()
        stored = _FORMAT_DTYPES.get(info.pixel_type)
        # Integers stay integers; every float type is read as float32 (the type
        # OpenCV resamples); anything else is converted to float32.
        fmt = info.pixel_type if stored in (np.uint8, np.uint16) else "float"
        pixels = inp.read_image(0, 0, 0, spec.nchannels, fmt)
        if pixels is None:
            reason = (inp.geterror() or _clear_oiio_error() or "read failed").splitlines()[0]
            raise ImageIOError(f"cannot read pixels of {os.fspath(path)}: {reason}")
    finally:
        inp.close()
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    return pixels, info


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


def _spec_for(
    image: np.ndarray,
    format_name: str,
    quality: int,
    attributes: Mapping[str, Any],
    channel_names: Sequence[str] | None,
) -> Any:
    height, width = image.shape[:2]
    channels = 1 if image.ndim == 2 else image.shape[2]
    type_names = {np.uint8: "uint8", np.uint16: "uint16", np.float16: "half",
                  np.float32: "float", np.float64: "double"}
    type_name = type_names.get(image.dtype.type)
    if type_name is None:
        raise ImageIOError(f"cannot write pixel type {image.dtype}")
    spec = oiio.ImageSpec(width, height, channels, type_name)
    if channel_names is not None and len(channel_names) == channels:
        spec.channelnames = tuple(channel_names)
    for name, value in attributes.items():
        spec.attribute(name, value)
    if format_name == "jpeg":
        spec.attribute("Compression", f"jpeg:{int(quality)}")
        spec.attribute("jpeg:subsampling", "4:4:4")
    elif format_name == "openexr" and "compression" not in attributes:
        spec.attribute("compression", "zip")
    return spec


def _write_to(
    tmp: str,
    target: str,
    image: np.ndarray,
    quality: int,
    attributes: Mapping[str, Any],
    channel_names: Sequence[str] | None,
) -> None:
    out = oiio.ImageOutput.create(target)
    if out is None:
        _clear_oiio_error()
        raise ImageIOError(f"no image writer for {target}")
    fmt = str(out.format_name())
    if fmt == "jpeg" and image.dtype != np.uint8:
        raise ImageIOError(f"JPEG stores 8-bit pixels; got {image.dtype} for {target}")
    spec = _spec_for(image, fmt, quality, attributes, channel_names)
    if not out.open(tmp, spec):
        raise ImageIOError(f"cannot write {target}: {out.geterror() or _clear_oiio_error()}")
    ok = out.write_image(np.ascontiguousarray(image))
    ok = out.close() and ok
    if not ok:
        raise ImageIOError(f"cannot write {target}: {out.geterror() or _clear_oiio_error()}")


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
    quality
        JPEG quality 1–100 (JPEGs are written with 4:4:4 chroma).
    attributes
        Metadata attributes to set, name → value.
    channel_names
        Channel names for formats that store them (EXR).

    Raises
    ------
    ImageIOError
        If any file cannot be written (nothing is replaced then).
    """
    if len(paths) != len(images):
        raise ValueError("one image per path")
    attributes = dict(attributes or {})
    targets = [os.fspath(p) for p in paths]
    temps: list[str] = []
    try:
        for target, image in zip(targets, images):
            tmp = _tmp_name(target)
            temps.append(tmp)
            _write_to(tmp, target, np.asarray(image), quality, attributes, channel_names)
        for tmp, target in zip(temps, targets):
            os.replace(tmp, target)
    finally:
        for tmp in temps:
            with contextlib.suppress(FileNotFoundError):
                os.remove(tmp)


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
