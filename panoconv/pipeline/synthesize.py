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
    height: int | None = None,
    fov: float | None = None,
    rotation: tuple[float, float, float] | None = None,
) -> ConvertResult:
    """Render the synthetic ODS room (or the orientation probe) into a file.

    Parameters
    ----------
    out_path
        Output file; EXR keeps scene-linear half floats, 8/16-bit formats get
        the sRGB curve. For ``layout="faces"`` a name template, as in :func:`convert`.
    layout
        ``"mono"``, ``"tb"``, ``"bt"``, ``"lr"``, ``"rl"``, ``"strip"``,
        ``"hstrip"``, ``"faces"``, or ``"persp"``: a flat pinhole view
        (:class:`~panoconv.views.PinholeLayout`), the ground truth of
        ``panoconv persp``.
    width
        Equirect width of one eye (default 2048); the view's width for
        ``"persp"`` (default 1920).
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
    height, fov, rotation
        ``"persp"`` only: the view's height (default 1080), horizontal field
        of view in degrees (default 90) and ``(yaw, pitch, roll)`` camera turn
        in degrees (CONVENTIONS.md §11); ``eye`` picks the ODS eye whose rays
        it renders.

    Returns
    -------
    ConvertResult
        With no inputs.
    """
    from ..ods import RayLayout
    from ..synth import render, render_probe

    start = time.perf_counter()
    if layout == "persp":
        if face_size is not None:
            raise OptionError("the persp layout takes width and height, not face_size",
                              "face_size")
        return _synthesize_view(out_path, width=width or 1920, height=height or 1080,
                                fov=90.0 if fov is None else fov, rotation=rotation, eye=eye, samples=samples,
                                probe=probe, ipd=ipd, pole_merge=pole_merge,
                                convergence=convergence, quality=quality, start=start)
    for name, value in (("height", height), ("fov", fov), ("rotation", rotation)):
        if value is not None:
            raise OptionError(f"{name} is for the persp layout", name)
    equirect = layout in ("mono",) + STEREO_PACKINGS
    if equirect and face_size is not None or not equirect and width is not None:
        raise OptionError(
            "--width is for equirect layouts and --face-size for cube layouts"
        )
    size = (width or 2048) if equirect else (face_size or 512)
    grid = RayLayout(layout, size, stereo=stereo, convention=convention, eye=eye)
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
    attributes = write_attributes(info, plan, {"panoconv:layout": layout, "panoconv:synth": what})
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


def _synthesize_view(out_path: str | os.PathLike[str], *, width: int, height: int, fov: float,
                     rotation: tuple[float, float, float] | None, eye: str, samples: int,
                     probe: bool, ipd: float, pole_merge: str, convergence: float | None,
                     quality: int, start: float) -> ConvertResult:
    """Render the room or the probe through a pinhole view (see :func:`synthesize`)."""
    from ..synth import render, render_probe
    from ..views import PinholeLayout

    grid = PinholeLayout(width, height, fov, rotation or (0.0, 0.0, 0.0), eye)
    out = os.fspath(out_path)
    check_output_path(out)
    if probe:
        image = render_probe(grid, samples=samples)
    else:
        image = render(grid, samples=samples, ipd=ipd, pole_merge=pole_merge,
                       convergence=convergence)
    info = ImageInfo(path="", width=width, height=height, channels=("R", "G", "B"),
                     pixel_type="half", file_format="", colorspace="",
                     attributes={"DateTime": _source_date()})
    plan = plan_colour(info, 3, output_format(out), out)
    yaw, pitch, roll = grid.rotation
    view = f"yaw {yaw:g} pitch {pitch:g} roll {roll:g} fov {grid.fov:g} eye {eye}"
    what = "probe" if probe else f"ODS room, ipd {ipd}, pole merge {pole_merge}"
    attributes = write_attributes(info, plan, {"panoconv:synth": what, "panoconv:view": view})
    encoded = plan.encode(image)
    write_images([out], [encoded], quality=quality, attributes=attributes,
                 channel_names=("R", "G", "B"))
    return ConvertResult(inputs=(), outputs=(out,), source_layout=what,
                         target_layout=f"perspective view, {view}", shape=tuple(encoded.shape),
                         dtype=str(encoded.dtype), seconds=time.perf_counter() - start)
