"""File → file conversion: read, detect the layout, reproject, encode, write.

:func:`convert` is what ``panoconv equi2cube`` and ``cube2equi`` call. An
equirect → cube job streams (decode ‖ remap ‖ encode, :func:`_to_cube`); a
cube → equirect job reads the faces, reprojects, then writes (:func:`_to_equirect`).
Stereo can also come as two files, one per eye (``{"left": …, "right": …}``):
an equirect or cube input, or an equirect output.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Union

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
    cube_eye_slices,
    cube_shape,
    detect_cube_layout,
    detect_equirect_packing,
    equirect_eye_slices,
    face_paths,
    parse_face_path,
)
from .common import ConvertResult, gpano_attributes, out_paths, write_attributes

__all__ = ["convert"]

PathArg = Union[str, "os.PathLike[str]"]
EyePaths = Mapping[str, PathArg]
"""Two files of one stereo frame: ``{"left": path, "right": path}``."""


def _eye_paths(parameter: str, value: PathArg | EyePaths) -> dict[str, str] | None:
    """``{"left", "right"}`` → paths for a per-eye argument, or None for one path."""
    if not isinstance(value, Mapping):
        return None
    if set(value) != {"left", "right"}:
        raise OptionError(f"{parameter} per eye needs the keys 'left' and 'right', "
                          f"got {sorted(map(str, value))}", parameter=parameter)
    paths = {eye: os.fspath(value[eye]) for eye in ("left", "right")}
    if os.path.realpath(paths["left"]) == os.path.realpath(paths["right"]):
        raise OptionError(f"{parameter} names the same file for both eyes: {paths['left']}",
                          parameter=parameter)
    return paths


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


def _resolve_eye_cubes(eyes: dict[str, str], in_layout: str,
                       stereo: bool | None) -> tuple[str, list[str]]:
    """Per-eye mono cubes: (layout, files), right eye's first as in a stereo cube."""
    if stereo is False:
        raise LayoutError("per-eye cube inputs make a stereo frame; stereo=False contradicts it")
    layouts, files = set(), []
    for eye in ("right", "left"):
        eye_layout, eye_files, _ = _resolve_cube_input(eyes[eye], in_layout, False)
        layouts.add(eye_layout)
        files += eye_files
    if len(layouts) != 1:
        raise LayoutError(f"both eyes' cubes must share one layout, got {sorted(layouts)}")
    return layouts.pop(), files


def convert(
    in_path: PathArg | EyePaths,
    out_path: PathArg | EyePaths,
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
        Input image. For a face-set input, ``NAME.ext`` or any member file. A
        stereo frame stored as two files is ``{"left": path, "right": path}``:
        two mono 2:1 equirects (``to="cube"``), or two mono cubes of one layout.
    out_path
        Output image; its extension picks the format. For ``layout="faces"`` the
        name is a template: ``NAME_px.ext`` … (stereo ``NAME_r_px.ext`` …).
        ``{"left": path, "right": path}`` (``to="equirect"``, stereo cube input)
        writes each eye as its own mono equirect, all-or-nothing.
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
    in_eyes = _eye_paths("in_path", in_path)
    out_eyes = _eye_paths("out_path", out_path)
    if out_eyes is not None and to == "cube":
        raise OptionError("out_path per eye is for equirect outputs (to='equirect')",
                          parameter="out_path")
    if to == "cube":
        validate_choice("input stereo packing", in_stereo, STEREO_PACKINGS + ("auto",))
        face_size = check_positive_int("face_size", face_size)
        if in_eyes is not None and (in_stereo != "auto" or stereo is False):
            raise OptionError("per-eye inputs are two mono equirects: in_stereo must be "
                              "'auto' and stereo not False", parameter="in_stereo")
        inputs = list(in_eyes.values()) if in_eyes else [os.fspath(in_path)]  # type: ignore[arg-type]
    else:
        validate_choice("input layout", in_layout, ("auto", "strip", "hstrip", "faces"))
        if in_eyes is not None:
            in_layout, inputs = _resolve_eye_cubes(in_eyes, in_layout, stereo)
            stereo = True
        else:
            in_layout, inputs, stereo = _resolve_cube_input(os.fspath(in_path),  # type: ignore[arg-type]
                                                            in_layout, stereo)
        if out_eyes is not None and stereo is False:
            raise LayoutError("per-eye outputs need a stereo cube; stereo=False contradicts it")
    # Output checks come before reading a single pixel (a cheap, early error).
    out_stereo_guess = bool(stereo) if stereo is not None else in_eyes is not None
    targets = list(out_eyes.values()) if out_eyes else out_paths(
        os.fspath(out_path), layout if to == "cube" else "strip", out_stereo_guess)  # type: ignore[arg-type]
    for candidate in targets:
        check_output_path(candidate, inputs)
    options = dict(convention=convention, interp=interp, quality=quality,
                   colour=colour or ColourOptions())
    if to == "cube":
        packing = None if in_stereo == "auto" else in_stereo
        source = in_eyes or inputs[0]
        done = _to_cube(source, os.fspath(out_path), stereo, packing, face_size, layout,  # type: ignore[arg-type]
                        **options)
    else:
        target = out_eyes or targets[0]
        done = _to_equirect(inputs, target, in_layout, stereo, out_stereo, width,
                            eyes_in=in_eyes is not None, **options)
    return ConvertResult(inputs=tuple(inputs), seconds=time.perf_counter() - start, **done)


def _to_cube(in_path: str | dict[str, str], out_path: str, stereo: bool | None,
             packing: str | None, face_size: int, layout: str, **options: Any) -> dict[str, Any]:
    paths = in_path if isinstance(in_path, dict) else {"": in_path}
    readers: dict[str, ImageReader] = {}
    try:
        for eye, path in paths.items():  # per-eye files decode side by side
            readers[eye] = ImageReader(path).start()
        return _to_cube_from(readers, out_path, stereo, packing, face_size, layout, **options)
    finally:
        for reader in readers.values():
            reader.cancel()  # a no-op once decoded; stops the thread after an error


def _check_eye_readers(readers: dict[str, ImageReader]) -> None:
    """Per-eye equirects: two mono 2:1 images of one size and pixel type."""
    left, right = readers["left"], readers["right"]
    if left.shape != right.shape or left.info.pixel_type != right.info.pixel_type:
        raise LayoutError(
            f"both eyes must share one size and pixel type, got left "
            f"{left.shape[1]}×{left.shape[0]} {left.info.pixel_type}, right "
            f"{right.shape[1]}×{right.shape[0]} {right.info.pixel_type}"
        )
    detect_equirect_packing(left.shape[0], left.shape[1], stereo=False)


def _eye_bands(readers: dict[str, ImageReader], out: np.ndarray, *, layout: str,
               **kwargs: Any) -> Iterator[tuple[int, int]]:
    """:func:`equi2cube_bands` for per-eye files: each eye's mono cube into its block."""
    from ..reproject import equi2cube_bands

    blocks = cube_eye_slices(kwargs["face_size"], layout, True)
    shared_rows = blocks["right"][0] == blocks["left"][0]  # hstrip: eyes side by side
    for k, (eye, (rows, cols)) in enumerate(blocks.items()):
        reader = readers[eye]
        for r0, r1 in equi2cube_bands(reader.pixels, out[rows, cols], packing=None,
                                      layout=layout, ready=reader.wait_rows, **kwargs):
            if not shared_rows or k == len(blocks) - 1:  # rows complete once every eye is
                yield rows.start + r0, rows.start + r1


def _to_cube_from(readers: dict[str, ImageReader], out_path: str, stereo: bool | None,
                  packing: str | None, face_size: int, layout: str, *, convention: str,
                  interp: str, quality: int, colour: ColourOptions) -> dict[str, Any]:
    # Imported once decoding runs: OpenCV's import overlaps the decode.
    from ..reproject import equi2cube_bands

    per_eye = "" not in readers
    reader = readers["left" if per_eye else ""]
    info = reader.info
    h, w, channels = reader.shape
    if per_eye:
        _check_eye_readers(readers)
        is_stereo, packing = True, None
        in_paths = [r.info.path for r in readers.values()]
    else:
        packing = detect_equirect_packing(h, w, filename=info.path, stereo=stereo,
                                          packing=packing)
        is_stereo = packing is not None
        in_paths = [info.path]
    outputs = out_paths(out_path, layout, is_stereo)
    for candidate in outputs[1:]:  # the stereo names of a face set
        check_output_path(candidate, in_paths)
    plan = plan_colour(info, channels, output_format(out_path), out_path, colour)
    attributes = write_attributes(info, plan, layout=layout, convention=convention,
                                   stereo="right-first" if is_stereo else "mono")
    names = info.channels[: plan.keep]
    packed = "strip" if layout == "faces" else layout
    out = np.empty(cube_shape(face_size, packed, is_stereo) + (channels,), plan.working_dtype)
    sampling = dict(face_size=face_size, convention=convention, interp=interp,
                    prepare=plan.prepare, band_rows=face_size)
    if per_eye:
        bands = _eye_bands(readers, out, layout=packed, **sampling)
    else:
        bands = equi2cube_bands(reader.pixels, out, packing=packing, layout=packed,
                                ready=reader.wait_rows, **sampling)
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
        source_layout=f"equirect {'per-eye files' if per_eye else packing or 'mono'} {w}×{h}",
        target_layout=f"cube {layout} {'stereo' if is_stereo else 'mono'}, "
                      f"face {face_size}, {convention}",
        notes=tuple(plan.finish_notes()), colour=plan.summary,
    )


def _to_equirect(inputs: list[str], out_path: str | dict[str, str], in_layout: str,
                 stereo: bool | None, out_stereo: str, width: int | None, *, eyes_in: bool,
                 convention: str, interp: str, quality: int,
                 colour: ColourOptions) -> dict[str, Any]:
    from ..reproject import cube2equi

    out_eyes = out_path if isinstance(out_path, dict) else None
    targets = list(out_eyes.values()) if out_eyes else [out_path]
    images = [read_pixels(p) for p in inputs]
    pixels, info = images[0]
    out_format = output_format(targets[0])
    plans = [plan_colour(info, pixels.shape[2], output_format(t), t, colour) for t in targets]
    plan = plans[0]  # prepares the input; each output file has its own (seeded) encoder
    if in_layout == "faces":
        shapes = {p.shape for p, _ in images}
        if len(shapes) != 1:
            raise LayoutError(f"faces of a set must share one size, got {sorted(shapes)}")
        n, m = pixels.shape[:2]
        if n != m:
            raise LayoutError(f"cube faces must be square, got {m}×{n} in {inputs[0]}")
        cube = np.stack([plan.prepare(p) for p, _ in images])
        found = CubeLayout("faces", len(images) == 12, n)
    elif eyes_in:  # two mono cubes, right eye first: pack them as one stereo cube
        layout = None if in_layout == "auto" else in_layout
        eyes = [detect_cube_layout(p.shape[0], p.shape[1], layout=layout, stereo=False)
                for p, _ in images]
        if eyes[0] != eyes[1] or images[0][0].shape != images[1][0].shape:
            raise LayoutError(f"both eyes' cubes must share one layout and size, got "
                              f"{images[0][0].shape} and {images[1][0].shape}")
        axis = 0 if eyes[0].layout == "strip" else 1
        cube = np.concatenate([plan.prepare(p) for p, _ in images], axis=axis)
        found = CubeLayout(eyes[0].layout, True, eyes[0].face_size)
        stereo = True
    else:
        found = detect_cube_layout(pixels.shape[0], pixels.shape[1],
                                   layout=None if in_layout == "auto" else in_layout,
                                   stereo=stereo)
        cube = plan.prepare(pixels)
    if out_eyes is not None and not found.stereo:
        raise LayoutError(f"per-eye outputs need a stereo cube, got a mono {found.layout}")
    result = cube2equi(cube, stereo=stereo, out_stereo=out_stereo, width=width,
                       layout=found.layout, convention=convention, interp=interp)
    packing = out_stereo if found.stereo and out_eyes is None else None
    if out_eyes is not None:  # one mono equirect per eye
        eyes = equirect_eye_slices(result.shape[0], result.shape[1], out_stereo)
        encoded = [p.encode(np.ascontiguousarray(result[eyes[e]])) for p, e in
                   zip(plans, out_eyes)]
    else:
        encoded = [plan.encode(result)]
    attributes = write_attributes(info, plan, layout=f"equirect-{packing or 'mono'}")
    if packing is None and out_format in ("jpeg", "png"):
        attributes.update(gpano_attributes(encoded[0].shape[1], encoded[0].shape[0]))
    write_images(targets, encoded, quality=quality, attributes=attributes,
                 channel_names=info.channels[: plan.keep])
    kind = "stereo" if found.stereo else "mono"
    target = f"equirect {packing or 'mono'}" + (" per eye" if out_eyes else "")
    return dict(
        outputs=tuple(targets), shape=tuple(encoded[0].shape), dtype=str(encoded[0].dtype),
        source_layout=f"cube {found.layout} {kind}{' per-eye files' if eyes_in else ''}, "
                      f"face {found.face_size}, {convention}",
        target_layout=f"{target} {encoded[0].shape[1]}×{encoded[0].shape[0]}",
        notes=tuple(plan.finish_notes()), colour=plan.summary,
    )
