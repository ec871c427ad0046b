"""Exceptions raised by panoconv.

Every error the library raises on purpose derives from :class:`PanoconvError`,
so a caller (the command line among them) can catch the whole family at once::

    PanoconvError(Exception)
    ├── ShapeError(PanoconvError, ValueError)        array or image of the wrong shape
    ├── LayoutError(PanoconvError, ValueError)       shape/name fits no panorama layout
    ├── OptionError(PanoconvError, ValueError)       unknown or out-of-range option value
    ├── ColourSpaceError(PanoconvError, ValueError)  unknown colour space or bad encoding
    ├── PixelError(PanoconvError, ValueError)        NaN/Inf pixels where they are refused
    └── ImageIOError(PanoconvError, OSError)         a file cannot be read or written

Messages are one sentence that states what was expected and what was received.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

__all__ = [
    "ColourSpaceError",
    "ImageIOError",
    "LayoutError",
    "OptionError",
    "PanoconvError",
    "PixelError",
    "ShapeError",
    "check_positive_int",
    "validate_choice",
]


class PanoconvError(Exception):
    """Base class of every error panoconv raises on purpose."""


class ShapeError(PanoconvError, ValueError):
    """An array does not have the shape a function needs.

    Parameters
    ----------
    message
        One-line description.
    expected
        Human-readable expected shape, e.g. ``"(H, 2H, C)"``.
    actual
        The shape received.
    """

    def __init__(
        self, message: str, expected: str = "", actual: tuple[int, ...] = ()
    ) -> None:
        super().__init__(message)
        self.expected = expected
        self.actual = actual


class LayoutError(PanoconvError, ValueError):
    """An image's shape or name fits no panorama layout, or not the requested one."""


class OptionError(PanoconvError, ValueError):
    """An option has an unknown or out-of-range value."""


class ColourSpaceError(PanoconvError, ValueError):
    """A colour space is unknown or cannot be converted as asked."""


class PixelError(PanoconvError, ValueError):
    """Pixel values cannot be processed as asked (e.g. NaN with ``--fixnan error``)."""


class ImageIOError(PanoconvError, OSError):
    """A file cannot be read or written."""


def validate_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise :class:`OptionError`.

    Parameters
    ----------
    name
        Option name used in the message.
    value
        The value given.
    choices
        Valid values.

    Returns
    -------
    str
        ``value`` unchanged.
    """
    if value not in choices:
        raise OptionError(
            f"unknown {name} {value!r}; expected one of: {', '.join(choices)}"
        )
    return value


def check_positive_int(name: str, value: object) -> int:
    """Return ``value`` as an int if it is a positive integer, else raise :class:`OptionError`.

    Parameters
    ----------
    name
        Option name used in the message.
    value
        The value given (bools are refused; 3.0 is accepted as 3).
    """
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or int(value) != value or value <= 0):
        raise OptionError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
