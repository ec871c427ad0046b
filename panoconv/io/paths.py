"""Output paths: atomic replacement and the checks made before any work is done."""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator, Sequence

import OpenImageIO as oiio

from ..errors import ImageIOError
from .info import clear_oiio_error

__all__ = ["atomic_path", "check_output_path", "tmp_name"]


def tmp_name(path: str) -> str:
    folder, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    return os.path.join(folder, f".{stem}.panoconv-{secrets.token_hex(4)}{ext}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[str]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    The temporary file keeps the extension (writers pick formats by it) and is
    removed if the block raises or the process is interrupted.
    """
    target = os.fspath(path)
    tmp = tmp_name(target)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)


def check_output_path(
    path: str | os.PathLike[str], inputs: Sequence[str | os.PathLike[str]] = ()
) -> str:
    """Check that ``path`` can be written, before any work is done.

    Raises
    ------
    ImageIOError
        If its folder does not exist, no writer knows its extension, or it is
        the same file as one of ``inputs``.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ImageIOError(f"output folder does not exist: {folder}")
    if os.path.isdir(path):
        raise ImageIOError(f"output is a folder, not a file name: {path}")
    for other in inputs:
        other = os.fspath(other)
        same = os.path.realpath(path) == os.path.realpath(other)
        if not same and os.path.exists(path) and os.path.exists(other):
            same = os.path.samefile(path, other)
        if same:
            raise ImageIOError(f"output would overwrite the input: {path}")
    out = oiio.ImageOutput.create(path)
    if out is None:
        clear_oiio_error()
        ext = os.path.splitext(path)[1] or "(none)"
        raise ImageIOError(f"no image writer for extension {ext} of {path}")
    return path
