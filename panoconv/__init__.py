"""panoconv: panorama conversion for VR post-production.

Stereo equirect ⇄ Gear VR / Oculus 360 Photos cube strips (and other cube
layouts and conventions), with reusable remap tables and a float-clean I/O path.
Conventions: ``CONVENTIONS.md``.

Public API
----------
equi2cube, cube2equi
    Reproject arrays.
convert
    Reproject a file into a file (what the ``panoconv`` command calls).
read_image, read_image_info, write_image
    Image files through OpenImageIO.
RemapTable, equirect_to_cube_table, cube_to_equirect_table
    Cached, reusable coordinate tables.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (
    ColourSpaceError,
    ImageIOError,
    LayoutError,
    OptionError,
    PanoconvError,
    ShapeError,
)
from .io import ImageInfo, read_image, read_image_info, write_image
from .pipeline import ConvertResult, convert
from .remap import RemapTable, cube_to_equirect_table, equirect_to_cube_table
from .reproject import cube2equi, equi2cube

__all__ = [
    "ColourSpaceError",
    "ConvertResult",
    "ImageIOError",
    "ImageInfo",
    "LayoutError",
    "OptionError",
    "PanoconvError",
    "RemapTable",
    "ShapeError",
    "__version__",
    "convert",
    "cube2equi",
    "cube_to_equirect_table",
    "equi2cube",
    "equirect_to_cube_table",
    "read_image",
    "read_image_info",
    "write_image",
]
