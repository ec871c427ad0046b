"""``panoconv`` command line: parse, call the library, print, exit.

Exit codes: 0 success, 1 failure (bad input, I/O), 2 usage error, 130 interrupted.
Errors are one line on stderr; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import click

import panoconv
from panoconv.errors import OptionError, PanoconvError

INTERPS = ("nearest", "bilinear", "bicubic", "lanczos")
CONVENTIONS = ("gearvr", "lefthanded", "kartavr")
PACKINGS = ("tb", "bt", "lr", "rl")


class _Failure(Exception):
    """An error already reported; carries the exit code."""

    def __init__(self, code: int) -> None:
        self.code = code


def _report(func: Callable[..., None]) -> Callable[..., None]:
    """Turn library errors into one stderr line and exit code 1 (``--debug``: raise)."""

    @functools.wraps(func)
    def wrapper(*args: Any, debug: bool = False, **kwargs: Any) -> None:
        try:
            func(*args, **kwargs)
        except PanoconvError as exc:
            if debug:
                raise
            click.echo(f"panoconv: error: {_cli_message(exc)}", err=True)
            raise _Failure(2 if isinstance(exc, OptionError) else 1) from exc
        except (KeyboardInterrupt, SystemExit, BrokenPipeError):
            raise
        except Exception as exc:  # an unexpected bug: still one line unless --debug
            if debug:
                raise
            click.echo(
                f"panoconv: internal error: {type(exc).__name__}: {exc} (rerun with --debug)",
                err=True,
            )
            raise _Failure(1) from exc

    return wrapper


def _cli_message(exc: PanoconvError) -> str:
    """The error's message with its library parameter named by the command-line flag."""
    message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    parameter = getattr(exc, "parameter", None)
    if parameter:
        message = message.replace(parameter, "--" + parameter.replace("_", "-"))
    return message


def _common(func: Callable[..., None]) -> Callable[..., None]:
    func = click.option("--debug", is_flag=True, help="Show tracebacks on errors.")(func)
    return func


def _stereo_flag(func: Callable[..., None]) -> Callable[..., None]:
    return click.option(
        "--stereo/--mono",
        "stereo",
        default=None,
        help="Require a stereo (or mono) input; default: detect from name and shape.",
    )(func)


def _shared_options(func: Callable[..., None]) -> Callable[..., None]:
    for option in reversed(
        [
            click.option("--convention", type=click.Choice(CONVENTIONS), default="gearvr",
                         show_default=True, help="Cube face convention (see CONVENTIONS.md)."),
            click.option("--interp", type=click.Choice(INTERPS), default="bilinear",
                         show_default=True, help="Interpolation."),
            click.option("--quality", type=click.IntRange(1, 100), default=95,
                         show_default=True, help="JPEG quality (4:4:4 chroma)."),
            click.option("-q", "--quiet", is_flag=True, help="Print nothing on success."),
        ]
    ):
        func = option(func)
    return func


def _colour_options(func: Callable[..., None]) -> Callable[..., None]:
    for option in reversed(
        [
            click.option("--ocio", metavar="CONFIG", default=None,
                         help="OCIO config path or URI [default: $OCIO, else ocio://default]."),
            click.option("--in-colorspace", metavar="NAME", default=None,
                         help="Input colour space [default: from the file, else by pixel type]."),
            click.option("--out-colorspace", metavar="NAME", default=None,
                         help="Output colour space [default: sRGB for 8/16-bit, input's for float]."),
            click.option("--display", default=None, help="OCIO display for a view transform."),
            click.option("--view", default=None, help="OCIO view (with --display)."),
            click.option("--exposure", type=float, default=0.0, show_default=True,
                         help="Stops, applied in linear light before the view."),
            click.option("--linear-light/--no-linear-light", default=None,
                         help="Resample 8/16-bit input in linear light [default: when the "
                              "encoding changes]."),
            click.option("--fixnan", type=click.Choice(("box3", "black", "error")),
                         default="box3", show_default=True, help="Repair NaN/Inf pixels."),
            click.option("--dither/--no-dither", default=True, show_default=True,
                         help="Dither 8-bit output (seeded from the output name)."),
            click.option("--depth", type=click.Choice(("8", "16", "half", "float")),
                         default=None, help="Output depth [default: by format and input]."),
        ]
    ):
        func = option(func)
    return func


def _make_colour(kwargs: dict[str, Any]) -> Any:
    from panoconv.colourplan import ColourOptions

    names = ("ocio", "in_colorspace", "out_colorspace", "display", "view", "exposure",
             "linear_light", "fixnan", "dither", "depth")
    return ColourOptions(**{name: kwargs.pop(name) for name in names})


def _print_result(result: panoconv.ConvertResult, quiet: bool) -> None:
    for note in result.notes:
        click.echo(f"panoconv: note: {note}", err=True)
    if quiet:
        return
    h, w = result.shape[:2]
    outputs = result.outputs[0] if len(result.outputs) == 1 else (
        f"{len(result.outputs)} files {result.outputs[0]} …"
    )
    click.echo(
        f"wrote {outputs} ({w}×{h} {result.dtype}, {result.target_layout}) "
        f"from {result.source_layout}{'; ' + result.colour if result.colour else ''} "
        f"in {result.seconds:.2f} s"
    )


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(panoconv.__version__, prog_name="panoconv")
def cli() -> None:
    """Convert stereo panoramas: equirect ⇄ Gear VR cube strip."""


@cli.command("equi2cube")
@click.argument("in_path", metavar="IN", type=click.Path(dir_okay=False))
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@_stereo_flag
@click.option("--in-stereo", type=click.Choice(PACKINGS + ("auto",)), default="auto",
              show_default=True, help="Input eye packing; tb = left eye on top.")
@click.option("--face-size", type=click.IntRange(min=1), default=1536, show_default=True,
              help="Face edge in pixels.")
@click.option("--layout", type=click.Choice(("strip", "hstrip", "faces")), default="strip",
              show_default=True, help="Output packing (faces: OUT_px.jpg … files).")
@_shared_options
@_colour_options
@_common
@_report
def equi2cube_cmd(in_path: str, out_path: str, stereo: bool | None, in_stereo: str,
                  face_size: int, layout: str, convention: str, interp: str, quality: int,
                  quiet: bool, **colour: Any) -> None:
    """Equirect IN (mono, tb, bt, lr, rl) → cube OUT (stereo: right eye first)."""
    result = panoconv.convert(
        in_path, out_path, to="cube", stereo=stereo, in_stereo=in_stereo,
        face_size=face_size, layout=layout, convention=convention, interp=interp,
        quality=quality, colour=_make_colour(colour),
    )
    _print_result(result, quiet)


@cli.command("cube2equi")
@click.argument("in_path", metavar="IN", type=click.Path(dir_okay=False))
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@_stereo_flag
@click.option("--in-layout", type=click.Choice(("auto", "strip", "hstrip", "faces")),
              default="auto", show_default=True, help="Input cube packing.")
@click.option("--out-stereo", type=click.Choice(PACKINGS), default="tb", show_default=True,
              help="Output eye packing for stereo input; tb = left eye on top.")
@click.option("--width", type=click.IntRange(min=2), default=None,
              help="Width of one output eye (even); default 4 × face size.")
@_shared_options
@_colour_options
@_common
@_report
def cube2equi_cmd(in_path: str, out_path: str, stereo: bool | None, in_layout: str,
                  out_stereo: str, width: int | None, convention: str, interp: str,
                  quality: int, quiet: bool, **colour: Any) -> None:
    """Cube IN (strip, hstrip or face set) → equirect OUT."""
    result = panoconv.convert(
        in_path, out_path, to="equirect", stereo=stereo, in_layout=in_layout,
        out_stereo=out_stereo, width=width, convention=convention, interp=interp,
        quality=quality, colour=_make_colour(colour),
    )
    _print_result(result, quiet)


@cli.command("synth")
@click.argument("out_path", metavar="OUT", type=click.Path(dir_okay=False))
@click.option("--layout", type=click.Choice(("tb", "bt", "lr", "rl", "mono", "strip", "hstrip",
                                             "faces")), default="tb", show_default=True,
              help="Layout to render (mono = mono equirect).")
@click.option("--width", type=click.IntRange(min=2), default=None,
              help="Equirect width of one eye [default: 2048].")
@click.option("--face-size", type=click.IntRange(min=1), default=None,
              help="Cube face size [default: 512].")
@click.option("--mono", "mono", is_flag=True, help="Cube layouts: six faces, not twelve.")
@click.option("--eye", type=click.Choice(("left", "right", "centre")), default="centre",
              show_default=True, help="Eye of a mono layout.")
@click.option("--ipd", type=click.FloatRange(min=0), default=0.064, show_default=True,
              help="Eye separation, metres.")
@click.option("--pole-merge", type=click.Choice(("none", "cos", "blender")), default="none",
              show_default=True, help="Fade the eye offset towards the poles.")
@click.option("--convergence", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Toe-in distance, metres [default: parallel rays].")
@click.option("--samples", type=click.IntRange(min=1), default=4, show_default=True,
              help="Stratified N×N rays per pixel.")
@click.option("--probe", is_flag=True, help="Render the orientation probe instead of the room.")
@click.option("--convention", type=click.Choice(CONVENTIONS), default="gearvr",
              show_default=True, help="Cube face convention.")
@click.option("--quality", type=click.IntRange(1, 100), default=95, show_default=True,
              help="JPEG quality.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@_common
@_report
def synth_cmd(out_path: str, layout: str, width: int | None, face_size: int | None, mono: bool,
              eye: str, ipd: float, pole_merge: str, convergence: float | None, samples: int,
              probe: bool, convention: str, quality: int, quiet: bool) -> None:
    """Render the reference ODS room (or --probe) with known ground truth to OUT."""
    result = panoconv.synthesize(
        out_path, layout=layout, width=width, face_size=face_size, stereo=not mono, eye=eye,
        convention=convention, ipd=ipd, pole_merge=pole_merge, convergence=convergence,
        samples=samples, probe=probe, quality=quality,
    )
    _print_result(result, quiet)


@cli.command("stmap")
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
@_common
@_report
def stmap_cmd(out_path: str, to: str, width: int, face_size: int, layout: str,
              convention: str, origin: str, quiet: bool) -> None:
    """Write one eye's remap as an STMap EXR (R = s, G = t) for Nuke or oiiotool."""
    result = panoconv.write_stmap(out_path, to=to, width=width, face_size=face_size,
                                  layout=layout, convention=convention, origin=origin)
    _print_result(result, quiet)


@cli.command("colorspaces")
@click.option("--ocio", metavar="CONFIG", default=None,
              help="OCIO config path or URI [default: $OCIO, else ocio://default].")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_common
@_report
def colorspaces_cmd(ocio: str | None, as_json: bool) -> None:
    """List the colour spaces, displays, views and roles of the active OCIO config."""
    from panoconv.colour import describe

    info = describe(ocio)
    if as_json:
        click.echo(json.dumps(info, ensure_ascii=False))
        return
    click.echo(f"config: {info['config']}")
    click.echo("colour spaces (aliases):")
    for name, aliases in info["colorspaces"].items():  # type: ignore[union-attr]
        linear = " [linear]" if name in info["linear"] else ""  # type: ignore[operator]
        click.echo(f"  {name}{linear}" + (f"  ({', '.join(aliases)})" if aliases else ""))
    click.echo("displays and views:")
    for display, views in info["displays"].items():  # type: ignore[union-attr]
        click.echo(f"  {display}: {', '.join(views)}")
    click.echo("roles:")
    for role, space in info["roles"].items():  # type: ignore[union-attr]
        click.echo(f"  {role}: {space}")


@cli.command("info")
@click.argument("path", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_common
@_report
def info_cmd(path: str, as_json: bool) -> None:
    """Size, channels, pixel type, colour space and guessed layout of FILE."""
    from panoconv.layouts import guess_layout

    info = panoconv.read_image_info(path)
    fields = {
        "file": info.path,
        "format": info.file_format,
        "size": f"{info.width}×{info.height}",
        "channels": ",".join(info.channels),
        "pixel_type": info.pixel_type,
        "colorspace": info.colorspace or "(not stated)",
        "layout": guess_layout(info.height, info.width, info.path),
    }
    if as_json:
        click.echo(json.dumps(fields, ensure_ascii=False))
        return
    for key, value in fields.items():
        click.echo(f"{key + ':':12}{value}")


def _on_sigterm(signum: int, frame: Any) -> None:
    # Unwind normally so atomic writes remove their temporary files.
    raise SystemExit(128 + signum)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (never raises for user errors).

    Parameters
    ----------
    argv
        Arguments without the program name; default ``sys.argv[1:]``.
    """
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        cli.main(args=list(argv) if argv is not None else None, prog_name="panoconv",
                 standalone_mode=False)
    except _Failure as failure:
        return failure.code
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.UsageError as exc:  # usage errors: one line, exit 2
        command = exc.ctx.command_path if exc.ctx is not None else "panoconv"
        click.echo(f"{command}: error: {exc.format_message()} (see --help)", err=True)
        return 2
    except click.ClickException as exc:
        click.echo(f"panoconv: error: {exc.format_message()}", err=True)
        return exc.exit_code
    except click.exceptions.Abort:
        click.echo("panoconv: interrupted", err=True)
        return 130
    except KeyboardInterrupt:
        click.echo("panoconv: interrupted", err=True)
        return 130
    except BrokenPipeError:  # e.g. `panoconv colorspaces | head`: not an error
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
