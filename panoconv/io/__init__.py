"""Image files through OpenImageIO; the only package that reads or writes pixels.

Reads EXR (half/float, scanline or tiled, any compression), JPEG, PNG, TIFF and
whatever else OpenImageIO reads; writes JPEG, PNG, TIFF, EXR and more. Writes
are atomic: a temporary file in the target folder, renamed over the target
only once complete, so a killed process never leaves a half-written output.

Modules: :mod:`.info` (what a file holds), :mod:`.reader` (decoding),
:mod:`.writer` (encoding), :mod:`.paths` (atomic replacement, output checks).
"""

from __future__ import annotations

from .info import ImageInfo, read_image_info
from .paths import atomic_path, check_output_path
from .reader import ImageReader, read_image, read_pixels
from .writer import ImageWriter, output_format, write_image, write_images

__all__ = [
    "ImageInfo",
    "ImageReader",
    "ImageWriter",
    "atomic_path",
    "check_output_path",
    "output_format",
    "read_image",
    "read_image_info",
    "read_pixels",
    "write_image",
    "write_images",
]
