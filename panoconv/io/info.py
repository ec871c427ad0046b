"""What a file holds, without its pixels: size, channels, pixel type, metadata."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import OpenImageIO as oiio

from ..errors import ImageIOError

__all__ = ["FORMAT_DTYPES", "ImageInfo", "clear_oiio_error", "open_input", "read_image_info",
           "info_of"]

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
FORMAT_DTYPES = {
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


def clear_oiio_error() -> str:
    return str(oiio.geterror()).strip()


def open_input(path: str | os.PathLike[str]) -> Any:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise ImageIOError(f"no such file: {path}")
    if os.path.isdir(path):
        raise ImageIOError(f"is a folder, not an image: {path}")
    inp = oiio.ImageInput.open(path)
    if inp is None:
        reason = clear_oiio_error().splitlines()
        raise ImageIOError(f"cannot read {path} as an image: {reason[0] if reason else 'unknown format'}")
    return inp


def info_of(path: str, inp: Any) -> ImageInfo:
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
    inp = open_input(path)
    try:
        return info_of(os.fspath(path), inp)
    finally:
        inp.close()
