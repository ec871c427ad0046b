"""``panoconv equi2cube`` and ``panoconv cube2equi``: file conversions."""

from __future__ import annotations

from typing import Any

import click

import panoconv

from .batch_opts import batch_options, run_batch, take_batch, wants_batch
from .common import (
    PACKINGS,
    colour_options,
    common,
    make_colour,
    print_result,
    report,
    shared_options,
    stereo_flag,
)


@click.command("equi2cube")
@click.argument("in_path", metavar="IN", type=click.Path(dir_okay=False))
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@stereo_flag
@click.option("--in-stereo", type=click.Choice(PACKINGS + ("auto",)), default="auto",
              show_default=True, help="Input eye packing; tb = left eye on top.")
@click.option("--face-size", type=click.IntRange(min=1), default=1536, show_default=True,
              help="Face edge in pixels.")
@click.option("--layout", type=click.Choice(("strip", "hstrip", "faces")), default="strip",
              show_default=True, help="Output packing (faces: OUT_px.jpg … files).")
@shared_options
@colour_options
@batch_options
@common
@report
def equi2cube_cmd(in_path: str, out_path: str, stereo: bool | None, in_stereo: str,
                  face_size: int, layout: str, convention: str, interp: str, quality: int,
                  quiet: bool, **colour: Any) -> None:
    """Equirect IN (mono, tb, bt, lr, rl) → cube OUT (stereo: right eye first).

    IN and OUT may be frame patterns (shot.####.exr, shot.%04d.exr, render_%V.####.exr):
    see --frames and docs/farm.md.
    """
    batch = take_batch(colour)
    options = dict(to="cube", stereo=stereo, in_stereo=in_stereo, face_size=face_size,
                   layout=layout, convention=convention, interp=interp, quality=quality,
                   colour=make_colour(colour))
    if wants_batch(in_path, out_path, batch):
        run_batch("equi2cube", in_path, out_path, options, quiet=quiet, **batch)
        return
    print_result(panoconv.convert(in_path, out_path, **options), quiet)


@click.command("cube2equi")
@click.argument("in_path", metavar="IN", type=click.Path(dir_okay=False))
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@stereo_flag
@click.option("--in-layout", type=click.Choice(("auto", "strip", "hstrip", "faces")),
              default="auto", show_default=True, help="Input cube packing.")
@click.option("--out-stereo", type=click.Choice(PACKINGS), default="tb", show_default=True,
              help="Output eye packing for stereo input; tb = left eye on top.")
@click.option("--width", type=click.IntRange(min=2), default=None,
              help="Width of one output eye (even); default 4 × face size.")
@shared_options
@colour_options
@batch_options
@common
@report
def cube2equi_cmd(in_path: str, out_path: str, stereo: bool | None, in_layout: str,
                  out_stereo: str, width: int | None, convention: str, interp: str,
                  quality: int, quiet: bool, **colour: Any) -> None:
    """Cube IN (strip, hstrip or face set) → equirect OUT.

    IN and OUT may be frame patterns; %V in OUT writes one file per eye (docs/farm.md).
    """
    batch = take_batch(colour)
    options = dict(to="equirect", stereo=stereo, in_layout=in_layout, out_stereo=out_stereo,
                   width=width, convention=convention, interp=interp, quality=quality,
                   colour=make_colour(colour))
    if wants_batch(in_path, out_path, batch):
        run_batch("cube2equi", in_path, out_path, options, quiet=quiet, **batch)
        return
    print_result(panoconv.convert(in_path, out_path, **options), quiet)
