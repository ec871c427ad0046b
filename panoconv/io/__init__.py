"""Image files through OpenImageIO; the only package that reads or writes pixels.

Reads EXR (half/float, scanline or tiled, any compression), JPEG, PNG, TIFF and
whatever else OpenImageIO reads; writes JPEG, PNG, TIFF, EXR and more. Writes
are atomic: a temporary file in the target folder, renamed over the target
only once complete, so a killed process never leaves a half-written output.

Modules: :mod:`.info` (what a file holds), :mod:`.reader` (decoding),
:mod:`.writer` (encoding), :mod:`.paths` (atomic replacement, output checks),
:mod:`.commit` (all-or-nothing sets, repair after a kill), :mod:`.tempfiles`
(temporaries that name their owner).
"""

from __future__ import annotations

from .commit import RecoveryReport, recover_folder
from .info import ImageInfo, read_image_info
from .paths import atomic_path, check_output_path
from .reader import ImageReader, read_image, read_pixels
from .writer import (
    EXR_COMPRESSIONS,
    ImageWriter,
    check_exr_compression,
    check_quality,
    output_format,
    write_image,
    write_images,
)

__all__ = [
    "EXR_COMPRESSIONS",
    "ImageInfo",
    "ImageReader",
    "ImageWriter",
    "RecoveryReport",
    "atomic_path",
    "check_exr_compression",
    "check_output_path",
    "check_quality",
    "output_format",
    "read_image",
    "read_image_info",
    "read_pixels",
    "recover_folder",
    "write_image",
    "write_images",
]
