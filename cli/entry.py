"""The ``panoconv`` process: signals covered from the first line to the exit.

The command line's own handlers (:func:`panoconv_cli.main.main`) are installed
once its modules are imported, a few tenths of a second after the process
starts; a farm's SIGTERM or a Ctrl-C can come sooner, or while the process
exits. Here, before any import of ours:

* the first SIGINT or SIGTERM during the imports ends the process with the usual
  one line and 130 or 143 (not a traceback from an import, not death by signal);
* once the command has run, later signals are ignored, so its exit (stdout's
  last flush included: a ``--json`` summary) is never cut short.

Signals the parent set to be ignored (``nohup``) stay ignored throughout.
"""

from __future__ import annotations

import signal
import sys
from typing import Any

_STOPPING = (signal.SIGINT, signal.SIGTERM)


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM; unwinds like KeyboardInterrupt does."""


class _Early:
    """The handler while our modules import: unwind once, then ignore."""

    replaceable = True  # panoconv_cli.main installs its own over this one

    def __init__(self) -> None:
        self.caught = False

    def __call__(self, signum: int, frame: Any) -> None:
        if self.caught:
            return
        self.caught = True
        raise KeyboardInterrupt if signum == signal.SIGINT else Terminated


def _say(message: str) -> None:
    try:
        print(message, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr may be closed
        pass


def main() -> int:
    """Run ``panoconv`` as a process; return the exit code (see :func:`panoconv_cli.main.main`)."""
    early = _Early()
    ours = [sig for sig in _STOPPING if signal.getsignal(sig) in (signal.SIG_DFL,
                                                                   signal.default_int_handler)]
    for sig in ours:
        signal.signal(sig, early)
    try:
        from .main import main as run

        code = run(entry=True)
    except KeyboardInterrupt:
        _say("panoconv: interrupted")
        code = 128 + signal.SIGINT
    except Terminated:
        _say("panoconv: terminated")
        code = 128 + signal.SIGTERM
    finally:
        for sig in ours:  # the outcome is decided: nothing may cut the exit short
            signal.signal(sig, signal.SIG_IGN)
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    return code


if __name__ == "__main__":
    sys.exit(main())
