"""``panoconv`` command line: parse, call the library, print, exit.

Exit codes: 0 success, 1 failure (bad input, I/O), 2 usage error, 130 interrupted
(SIGINT), 143 terminated (SIGTERM). Errors are one line on stderr; ``--debug``
shows the traceback. Each command lives in its own module; this one assembles
them and maps outcomes to exit codes.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence
from typing import Any

import click

import panoconv

from .cache_cmd import cache_cmd
from .common import Failure
from .convert_cmds import convert_cmd, cube2equi_cmd, equi2cube_cmd, formats_cmd
from .info_cmds import colorspaces_cmd, info_cmd
from .pictures_cmds import PICTURE_COMMANDS
from .stmap_cmd import stmap_cmd
from .synth_cmd import synth_cmd


@click.group(context_settings={"help_option_names": ["-h", "--help"]},
             invoke_without_command=True)
@click.version_option(panoconv.__version__, prog_name="panoconv")
@click.pass_context
def cli(ctx: click.Context) -> None:
    """Convert stereo panoramas between formats: equirect ⇄ Gear VR cube strip, EAC,
    3×2 and 6×1 cubes, crosses, VR180."""
    if ctx.invoked_subcommand is None:  # plain `panoconv`: help, not an error
        click.echo(ctx.get_help())


for _command in (equi2cube_cmd, cube2equi_cmd, convert_cmd, formats_cmd, synth_cmd, stmap_cmd,
                 colorspaces_cmd, info_cmd, cache_cmd) + PICTURE_COMMANDS:
    cli.add_command(_command)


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
    except Failure as failure:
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
