"""Render the synthetic ODS room or orientation probe straight into a file."""

from __future__ import annotations

import os
import time

from ..colourplan import plan_colour
from ..errors import OptionError
from ..io import ImageInfo, check_output_path, output_format, write_images
from ..layouts import STEREO_PACKINGS
from .common import ConvertResult, out_paths, write_attributes

__all__ = ["synthesize"]


def _source_date() -> str:
    """EXIF DateTime of synthesized files: $SOURCE_DATE_EPOCH, else the epoch.

    Synthetic images have no capture time; a fixed stamp keeps them
    byte-identical between runs (OpenImageIO would stamp the current time).
    """
    epoch = int(os.environ.get("SOURCE_DATE_EPOCH", "0"))
    return time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(epoch))


def synthesize(
    out_path: str | os.PathLike[str],
    *,
    layout: str = "tb",
    width: int | None = None,
    face_size: int | None = None,
    stereo: bool = True,
    eye: str = "centre",
    convention: str = "gearvr",
    ipd: float = 0.064,
    pole_merge: str = "none",
    convergence: float | None = None,
    samples: int = 4,
    probe: bool = False,
    quality: int = 95,
) -> ConvertResult:
    """Render the synthetic ODS room (or the orientation probe) into a file.

    Parameters
    ----------
    out_path
        Output file; EXR keeps scene-linear half floats, 8/16-bit formats get
        the sRGB curve. For ``layout="faces"`` a name template, as in :func:`convert`.
    layout
        ``"mono"``, ``"tb"``, ``"bt"``, ``"lr"``, ``"rl"``, ``"strip"``,
        ``"hstrip"`` or ``"faces"``.
    width
        Equirect width of one eye (default 2048).
    face_size
        Cube face size (default 512).
    stereo
        Cube layouts: twelve faces, right eye first (default) or six.
    eye
        Mono layouts: ``"left"``, ``"right"`` or ``"centre"``.
    convention, ipd, pole_merge, convergence, samples
        See :class:`~panoconv.ods.RayLayout`, :func:`~panoconv.ods.ods_rays`,
        :func:`~panoconv.synth.render`.
    probe
        Render the orientation probe instead of the room.
    quality
        JPEG quality.

    Returns
    -------
    ConvertResult
        With no inputs.
    """
    from ..ods import RayLayout
    from ..synth import render, render_probe

    start = time.perf_counter()
    equirect = layout in ("mono",) + STEREO_PACKINGS
    if equirect and face_size is not None or not equirect and width is not None:
        raise OptionError(
            "--width is for equirect layouts and --face-size for cube layouts"
        )
    size = (width or 2048) if equirect else (face_size or 512)
    grid = RayLayout(layout, size, stereo=None if equirect else stereo, convention=convention,
                     eye=eye)
    is_stereo = layout in STEREO_PACKINGS or (not equirect and stereo)
    outputs = out_paths(os.fspath(out_path), layout, is_stereo)
    for candidate in outputs:
        check_output_path(candidate)
    if probe:
        image = render_probe(grid, samples=samples)
    else:
        image = render(grid, samples=samples, ipd=ipd, pole_merge=pole_merge,
                       convergence=convergence)
    info = ImageInfo(path="", width=image.shape[1], height=image.shape[0],
                     channels=("R", "G", "B"), pixel_type="half", file_format="",
                     colorspace="", attributes={"DateTime": _source_date()})
    frames = list(image.reshape(-1, size, size, 3)) if layout == "faces" else [image]
    out_format = output_format(outputs[0])
    plan = plan_colour(info, 3, out_format, outputs[0])
    encoded = [plan.encode(f) for f in frames]
    dtype = encoded[0].dtype
    what = "probe" if probe else f"ODS room, ipd {ipd}, pole merge {pole_merge}"
    attributes = write_attributes(info, plan, layout=layout, synth=what)
    if out_format == "openexr":
        attributes["compression"] = "zip:9"  # fixtures: written once, read many times
    write_images(outputs, encoded, quality=quality, attributes=attributes,
                 channel_names=("R", "G", "B"))
    return ConvertResult(
        inputs=(), outputs=tuple(outputs), source_layout=what,
        target_layout=f"{layout} {'stereo' if is_stereo else 'mono'}, size {size}",
        shape=tuple(encoded[0].shape), dtype=str(dtype),
        seconds=time.perf_counter() - start,
    )
