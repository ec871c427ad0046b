"""Signals that unwind the main thread, delivered again when Python swallows them.

A handler that raises to abandon work (our CLI's and the batch workers') can run
inside a ``__del__`` or a weakref callback, which Python runs during garbage
collection at any point. An exception raised there is printed as "Exception
ignored in …" with a traceback and dropped, and the work runs on as if no signal
came. :func:`redeliver_swallowed` installs an unraisable hook that says nothing
instead and sends the same signal again a moment later, when the main thread is
(almost surely) back in ordinary code.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

__all__ = ["redeliver_swallowed"]

_AGAIN_AFTER = 0.01  # seconds: long enough to leave the finaliser behind


def redeliver_swallowed(rearm: Callable[[BaseException], int | None]) -> Callable[[], None]:
    """Install ``sys.unraisablehook`` so an interruption lost in a finaliser is re-sent.

    Parameters
    ----------
    rearm
        Called with each swallowed exception. For one of the caller's own
        interruptions it makes the handler ready to raise again and returns the
        signal number to re-send; for anything else it returns ``None`` and the
        exception is reported as Python always does.

    Returns
    -------
    Callable[[], None]
        Restores the previous hook.
    """
    previous = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        signum = rearm(unraisable.exc_value) if unraisable.exc_value is not None else None
        if signum is None:
            previous(unraisable)
            return
        main = threading.main_thread().ident
        try:
            threading.Timer(_AGAIN_AFTER, signal.pthread_kill, (main, signum)).start()
        except RuntimeError:  # no new thread at interpreter shutdown: say it as Python would
            previous(unraisable)

    sys.unraisablehook = hook

    def restore() -> None:
        sys.unraisablehook = previous

    return restore
