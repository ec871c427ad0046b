"""``panoconv stmap``: write a job's remap as an STMap."""

from __future__ import annotations

import click

import panoconv

from .common import CONVENTIONS, common, print_result, report


@click.command("stmap")
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@click.option("--equi2cube", "to", flag_value="cube", default=True,
              help="Map of equirect → cube (default).")
@click.option("--cube2equi", "to", flag_value="equirect", help="Map of cube → equirect.")
@click.option("--width", type=click.IntRange(min=2), default=6144, show_default=True,
              help="Equirect width of one eye.")
@click.option("--face-size", type=click.IntRange(min=1), default=1536, show_default=True,
              help="Face edge in pixels.")
@click.option("--layout", type=click.Choice(("strip", "hstrip")), default="strip",
              show_default=True, help="Cube packing of one eye (equi2cube maps).")
@click.option("--convention", type=click.Choice(CONVENTIONS), default="gearvr",
              show_default=True, help="Cube face convention.")
@click.option("--origin", type=click.Choice(("bottom-left", "top-left")),
              default="bottom-left", show_default=True,
              help="t = 0 at the bottom (Nuke) or the top (oiiotool --st_warp).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@common
@report
def stmap_cmd(out_path: str, to: str, width: int, face_size: int, layout: str,
              convention: str, origin: str, quiet: bool) -> None:
    """Write one eye's remap as an STMap EXR (R = s, G = t) for Nuke or oiiotool."""
    result = panoconv.write_stmap(out_path, to=to, width=width, face_size=face_size,
                                  layout=layout, convention=convention, origin=origin)
    print_result(result, quiet)
