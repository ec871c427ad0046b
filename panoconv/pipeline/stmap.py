"""Write a job's remap table as a Nuke-style STMap EXR."""

from __future__ import annotations

import os
import time

from .. import __version__
from ..errors import OptionError, validate_choice
from ..io import check_output_path, write_images
from .common import ConvertResult

__all__ = ["write_stmap"]


def write_stmap(
    out_path: str | os.PathLike[str],
    *,
    to: str = "cube",
    width: int = 6144,
    face_size: int = 1536,
    layout: str = "strip",
    convention: str = "gearvr",
    origin: str = "bottom-left",
) -> ConvertResult:
    """Write the remap of a job as an STMap (float EXR) for Nuke or ``oiiotool --st_warp``.

    Parameters
    ----------
    out_path
        Output file, normally ``.exr`` (float32 so positions keep sub-pixel precision).
    to
        ``"cube"``: one equirect eye of ``width`` → faces of ``face_size`` in
        ``layout`` (strip or hstrip, one eye); ``"equirect"``: one eye's vertical
        strip of ``face_size`` faces → an equirect eye of ``width``.
    origin
        ``"bottom-left"`` (Nuke) or ``"top-left"``.

    Returns
    -------
    ConvertResult
        With no inputs.
    """
    from ..remap import cube_to_equirect_table, equirect_to_cube_table

    start = time.perf_counter()
    validate_choice("target", to, ("cube", "equirect"))
    if width <= 0 or width % 2 or face_size <= 0:
        raise OptionError(f"width must be a positive even integer and face size positive, "
                          f"got {width} and {face_size}")
    out_path = os.fspath(out_path)
    check_output_path(out_path)
    if to == "cube":
        table = equirect_to_cube_table(width, width // 2, face_size, layout, convention)
        source = f"equirect eye {width}×{width // 2}"
        target = f"cube {layout} (one eye), face {face_size}, {convention}"
    else:
        table = cube_to_equirect_table(face_size, width, width // 2, convention)
        source = f"cube strip (one eye), face {face_size}, {convention}"
        target = f"equirect eye {width}×{width // 2}"
    st = table.to_stmap(origin)
    attributes = {
        "Software": f"panoconv {__version__}",
        "panoconv:stmap": f"{source} → {target}; R = s, G = t, pixel centres at (i+0.5)/size, "
                          f"origin {origin}",
        "compression": "zip",
    }
    write_images([out_path], [st], attributes=attributes, channel_names=("R", "G", "B", "A"))
    return ConvertResult(inputs=(), outputs=(out_path,), source_layout=source,
                         target_layout=f"STMap of {target}", shape=st.shape, dtype="float32",
                         seconds=time.perf_counter() - start)
