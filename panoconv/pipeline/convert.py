"""File → file conversion: read, detect the layout, reproject, encode, write.

:func:`convert` is what ``panoconv equi2cube`` and ``cube2equi`` call. An
equirect → cube job streams (decode ‖ remap ‖ encode, :func:`_to_cube`); a
cube → equirect job reads the faces, reprojects, then writes (:func:`_to_equirect`).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from ..colourplan import ColourOptions, plan_colour
from ..errors import LayoutError, OptionError, check_positive_int, validate_choice
from ..io import (
    ImageReader,
    ImageWriter,
    check_output_path,
    output_format,
    read_pixels,
    write_images,
)
from ..layouts import (
    STEREO_PACKINGS,
    CubeLayout,
    cube_shape,
    detect_cube_layout,
    detect_equirect_packing,
    face_paths,
    parse_face_path,
)
from .common import ConvertResult, gpano_attributes, out_paths, write_attributes

__all__ = ["convert"]


def _resolve_cube_input(
    in_path: str, in_layout: str, stereo: bool | None
) -> tuple[str, list[str], bool | None]:
    """Decide whether the input is a face set; return (layout, files, stereo)."""
    parsed = parse_face_path(in_path)
    looks_like_set = parsed is not None or not os.path.exists(in_path) and any(
        os.path.exists(face_paths(in_path, stereo_set)[0]) for stereo_set in (False, True)
    )
    if in_layout == "faces" or (in_layout == "auto" and looks_like_set):
        if stereo is None:
            stereo = os.path.exists(face_paths(in_path, True)[0]) or (
                parsed is not None and parsed[2] is not None
            )
        paths = face_paths(in_path, stereo)
        missing = [p for p in paths if not os.path.exists(p)]
        if missing:
            raise LayoutError(
                f"face set incomplete: {len(missing)} of {len(paths)} files missing, "
                f"first {missing[0]}"
            )
        return "faces", paths, stereo
    return in_layout, [in_path], stereo


def convert(
    in_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    to: str = "cube",
    stereo: bool | None = None,
    in_stereo: str = "auto",
    in_layout: str = "auto",
    face_size: int = 1536,
    layout: str = "strip",
    convention: str = "gearvr",
    out_stereo: str = "tb",
    width: int | None = None,
    interp: str = "bilinear",
    quality: int = 95,
    colour: ColourOptions | None = None,
) -> ConvertResult:
    """Convert a panorama file: equirect → cube (``to="cube"``) or back (``"equirect"``).

    Parameters
    ----------
    in_path
        Input image. For a face-set input, ``NAME.ext`` or any member file.
    out_path
        Output image; its extension picks the format. For ``layout="faces"`` the
        name is a template: ``NAME_px.ext`` … (stereo ``NAME_r_px.ext`` …).
    to
        ``"cube"`` or ``"equirect"``.
    stereo
        ``True``/``False`` to require a stereo/mono input, ``None`` to detect it.
    in_stereo
        Equirect input packing ``"tb"``, ``"bt"``, ``"lr"``, ``"rl"`` or
        ``"auto"`` (filename suffix ``_TB`` …, else aspect: 2:1 mono, 1:1 tb,
        4:1 lr).
    in_layout
        Cube input layout ``"strip"``, ``"hstrip"``, ``"faces"`` or ``"auto"``.
    face_size, layout, convention, interp
        As for :func:`~panoconv.equi2cube`.
    out_stereo, width
        As for :func:`~panoconv.cube2equi`.
    quality
        JPEG quality 1–100.
    colour
        Colour options (config, colour spaces, view, exposure, dither, depth …);
        default: the minimal path of CONVENTIONS.md §8 with dithered 8-bit output.

    Returns
    -------
    ConvertResult

    Raises
    ------
    PanoconvError
        Any input, option or I/O problem, before an output file is touched.
    """
    start = time.perf_counter()
    validate_choice("target", to, ("cube", "equirect"))
    if not 1 <= int(quality) <= 100:
        raise OptionError(f"JPEG quality must be 1..100, got {quality}")
    in_path = os.fspath(in_path)
    out_path = os.fspath(out_path)
    if to == "cube":
        validate_choice("input stereo packing", in_stereo, STEREO_PACKINGS + ("auto",))
        face_size = check_positive_int("face_size", face_size)
        inputs = [in_path]
    else:
        validate_choice("input layout", in_layout, ("auto", "strip", "hstrip", "faces"))
        in_layout, inputs, stereo = _resolve_cube_input(in_path, in_layout, stereo)
    # Output checks come before reading a single pixel (a cheap, early error).
    out_stereo_guess = bool(stereo) if stereo is not None else False
    for candidate in out_paths(out_path, layout if to == "cube" else "strip", out_stereo_guess):
        check_output_path(candidate, inputs)
    options = dict(convention=convention, interp=interp, quality=quality,
                   colour=colour or ColourOptions())
    if to == "cube":
        packing = None if in_stereo == "auto" else in_stereo
        done = _to_cube(in_path, out_path, stereo, packing, face_size, layout, **options)
    else:
        done = _to_equirect(inputs, out_path, in_layout, stereo, out_stereo, width, **options)
    return ConvertResult(inputs=tuple(inputs), seconds=time.perf_counter() - start, **done)


def _to_cube(in_path: str, out_path: str, stereo: bool | None, packing: str | None,
             face_size: int, layout: str, **options: Any) -> dict[str, Any]:
    reader = ImageReader(in_path).start()
    try:
        return _to_cube_from(reader, in_path, out_path, stereo, packing, face_size, layout,
                             **options)
    finally:
        reader.cancel()  # a no-op once decoded; stops the thread after an error


def _to_cube_from(reader: ImageReader, in_path: str, out_path: str, stereo: bool | None,
                  packing: str | None, face_size: int, layout: str, *, convention: str,
                  interp: str, quality: int, colour: ColourOptions) -> dict[str, Any]:
    # Imported once decoding runs: OpenCV's import overlaps the decode.
    from ..reproject import equi2cube_bands

    info = reader.info
    h, w, channels = reader.shape
    packing = detect_equirect_packing(h, w, filename=in_path, stereo=stereo, packing=packing)
    is_stereo = packing is not None
    outputs = out_paths(out_path, layout, is_stereo)
    for candidate in outputs[1:]:  # the stereo names of a face set
        check_output_path(candidate, [in_path])
    plan = plan_colour(info, channels, output_format(out_path), out_path, colour)
    attributes = write_attributes(info, plan, layout=layout, convention=convention,
                                   stereo="right-first" if is_stereo else "mono")
    names = info.channels[: plan.keep]
    out = np.empty(cube_shape(face_size, "strip" if layout == "faces" else layout, is_stereo)
                   + (channels,), plan.working_dtype)
    bands = equi2cube_bands(reader.pixels, out, packing=packing, face_size=face_size,
                            layout="strip" if layout == "faces" else layout,
                            convention=convention, interp=interp, ready=reader.wait_rows,
                            prepare=plan.prepare, band_rows=face_size)
    if layout == "faces":
        for _ in bands:
            pass
        faces = out.reshape((-1, face_size, face_size, channels))
        encoded = [plan.encode(f) for f in faces]
        write_images(outputs, encoded, quality=quality, attributes=attributes,
                     channel_names=names)
        shape, dtype = encoded[0].shape, encoded[0].dtype
    else:
        # Stream: resample band by band (the left eye of a tb frame while its
        # bottom half still decodes) and encode + write each band as it is done.
        shape, dtype = out.shape[:2] + (plan.keep,), plan.encoder.out_dtype
        with ImageWriter(out_path, shape, dtype, quality=quality, attributes=attributes,
                         channel_names=names) as writer, ThreadPoolExecutor(1) as pool:
            def write(r0: int, r1: int) -> None:
                writer.write_rows(plan.encode(out[r0:r1], r0))

            pending = [pool.submit(write, r0, r1) for r0, r1 in bands]
            for job in pending:
                job.result()
            writer.commit()
    return dict(
        outputs=tuple(outputs), shape=tuple(shape), dtype=str(np.dtype(dtype)),
        source_layout=f"equirect {packing or 'mono'} {w}×{h}",
        target_layout=f"cube {layout} {'stereo' if is_stereo else 'mono'}, "
                      f"face {face_size}, {convention}",
        notes=tuple(plan.finish_notes()), colour=plan.summary,
    )


def _to_equirect(inputs: list[str], out_path: str, in_layout: str, stereo: bool | None,
                 out_stereo: str, width: int | None, *, convention: str, interp: str,
                 quality: int, colour: ColourOptions) -> dict[str, Any]:
    from ..reproject import cube2equi

    images = [read_pixels(p) for p in inputs]
    pixels, info = images[0]
    out_format = output_format(out_path)
    plan = plan_colour(info, pixels.shape[2], out_format, out_path, colour)
    if in_layout == "faces":
        shapes = {p.shape for p, _ in images}
        if len(shapes) != 1:
            raise LayoutError(f"faces of a set must share one size, got {sorted(shapes)}")
        n, m = pixels.shape[:2]
        if n != m:
            raise LayoutError(f"cube faces must be square, got {m}×{n} in {inputs[0]}")
        cube = np.stack([plan.prepare(p) for p, _ in images])
        found = CubeLayout("faces", len(images) == 12, n)
    else:
        found = detect_cube_layout(pixels.shape[0], pixels.shape[1],
                                   layout=None if in_layout == "auto" else in_layout,
                                   stereo=stereo)
        cube = plan.prepare(pixels)
    result = cube2equi(cube, stereo=stereo, out_stereo=out_stereo, width=width,
                       layout=found.layout, convention=convention, interp=interp)
    encoded = plan.encode(result)
    packing = out_stereo if found.stereo else None
    attributes = write_attributes(info, plan, layout=f"equirect-{packing or 'mono'}")
    if packing is None and out_format in ("jpeg", "png"):
        attributes.update(gpano_attributes(encoded.shape[1], encoded.shape[0]))
    write_images([out_path], [encoded], quality=quality, attributes=attributes,
                 channel_names=info.channels[: plan.keep])
    kind = "stereo" if found.stereo else "mono"
    return dict(
        outputs=(out_path,), shape=tuple(encoded.shape), dtype=str(encoded.dtype),
        source_layout=f"cube {found.layout} {kind}, face {found.face_size}, {convention}",
        target_layout=f"equirect {packing or 'mono'} {encoded.shape[1]}×{encoded.shape[0]}",
        notes=tuple(plan.finish_notes()), colour=plan.summary,
    )
