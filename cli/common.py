"""What every command shares: option decorators, error reporting, result printing."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import click

import panoconv
from panoconv.errors import OptionError, PanoconvError

INTERPS = ("nearest", "bilinear", "bicubic", "lanczos")
CONVENTIONS = ("gearvr", "lefthanded", "kartavr")
PACKINGS = ("tb", "bt", "lr", "rl")


class Failure(Exception):
    """An error already reported; carries the exit code."""

    def __init__(self, code: int) -> None:
        self.code = code


def report(func: Callable[..., None]) -> Callable[..., None]:
    """Turn library errors into one stderr line and exit code 1 (``--debug``: raise)."""

    @functools.wraps(func)
    def wrapper(*args: Any, debug: bool = False, **kwargs: Any) -> None:
        try:
            func(*args, **kwargs)
        except PanoconvError as exc:
            if debug:
                raise
            click.echo(f"panoconv: error: {cli_message(exc)}", err=True)
            raise Failure(2 if isinstance(exc, OptionError) else 1) from exc
        except (KeyboardInterrupt, SystemExit, BrokenPipeError, Failure):  # Failure: reported
            raise
        except Exception as exc:  # an unexpected bug: still one line unless --debug
            if debug:
                raise
            click.echo(
                f"panoconv: internal error: {type(exc).__name__}: {exc} (rerun with --debug)",
                err=True,
            )
            raise Failure(1) from exc

    return wrapper


def cli_message(exc: PanoconvError) -> str:
    """The error's message with its library parameter named by the command-line flag."""
    message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    parameter = getattr(exc, "parameter", None)
    if parameter:
        message = message.replace(parameter, "--" + parameter.replace("_", "-"))
    return message


def common(func: Callable[..., None]) -> Callable[..., None]:
    func = click.option("--debug", is_flag=True, help="Show tracebacks on errors.")(func)
    return func


def stereo_flag(func: Callable[..., None]) -> Callable[..., None]:
    return click.option(
        "--stereo/--mono",
        "stereo",
        default=None,
        help="Require a stereo (or mono) input; default: detect from name and shape.",
    )(func)


def shared_options(func: Callable[..., None]) -> Callable[..., None]:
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


def _finite(ctx: click.Context, param: click.Parameter, value: float) -> float:
    """Refuse NaN and ±inf (click's float type accepts them): a usage error."""
    if not math.isfinite(value):
        raise click.BadParameter(f"must be a finite number, got {value}")
    return value


def colour_options(func: Callable[..., None]) -> Callable[..., None]:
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
            click.option("--looks", default=None,
                         help="OCIO looks for the view, comma-separated [default: the view's]."),
            click.option("--exact-view", is_flag=True,
                         help="Run the view through OCIO on every pixel instead of its "
                              "validated 3D LUT (slow; the LUT is within 1 code)."),
            click.option("--exposure", type=float, default=0.0, show_default=True,
                         callback=_finite,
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


def make_colour(kwargs: dict[str, Any]) -> Any:
    from panoconv.colourplan import ColourOptions

    names = ("ocio", "in_colorspace", "out_colorspace", "display", "view", "looks",
             "exact_view", "exposure", "linear_light", "fixnan", "dither", "depth")
    return ColourOptions(**{name: kwargs.pop(name) for name in names})


def print_result(result: panoconv.ConvertResult, quiet: bool) -> None:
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
