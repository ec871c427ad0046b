"""Decode image files into arrays, optionally while the caller works on the top rows.

What is read: one part of the file (or one eye of a multi-view EXR), only the
channels asked for, placed in the display window (CONVENTIONS.md §11). A file the
decoder reports as damaged — an error *or a warning*, such as libjpeg's "Premature
end of JPEG file" after which it fills the rest grey — is refused unless the caller
passes ``allow_damaged=True``; then unreadable rows are black and a note says so.

The background decode thread is never left running: :meth:`ImageReader.cancel`
stops it at the next band *and joins it*, and the thread closes the OpenImageIO
reader it used. A daemon thread still inside OpenImageIO at interpreter exit is what
aborted the process ("terminate called without an active exception", nanobind
leak reports) when an error or a signal ended a conversion mid-decode
(``docs/reading.md``).
"""

from __future__ import annotations

import dataclasses
import os
import re
import threading
import zlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from .._typing import Eye
from ..errors import ImageIOError, LayoutError, OptionError, validate_choice
from .info import (
    ImageInfo,
    clear_oiio_error,
    display_path,
    info_of,
    open_input,
)

__all__ = ["ImageReader", "read_image", "read_pixels"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _damaged(path: str, reason: str) -> ImageIOError:
    err = ImageIOError(f"cannot read {path}: damaged ({reason}); allow_damaged reads it anyway")
    err.parameter = "allow_damaged"  # type: ignore[attr-defined]  # the CLI names its flag
    return err


def _first_line(message: str, name: str, shown: str) -> str:
    line = (message.strip().splitlines() or ["read failed"])[0].replace(name, shown)
    return re.sub(r'\s*\("[^"]*"\)$', "", line) or "read failed"  # libjpeg's ("file")


def png_damage(path: str | bytes) -> str:
    """Check a PNG's chunk structure and checksums; return what is wrong, or ``""``.

    libpng prints its own line on stderr for a truncated or corrupt PNG (then
    OpenImageIO reports it again); checking first lets panoconv refuse it with one
    line of its own. Costs one pass over the file (zlib's CRC32, ~1.5 GB/s).
    """
    with open(path, "rb") as f:
        if f.read(8) != _PNG_SIGNATURE:
            return "not a PNG signature"
        while True:
            head = f.read(8)
            if len(head) < 8:
                return "truncated (no IEND chunk)"
            length, kind = int.from_bytes(head[:4], "big"), head[4:8]
            data = f.read(length)
            crc = f.read(4)
            name = kind.decode("latin-1")
            if len(data) < length or len(crc) < 4:
                return f"truncated in its {name} chunk"
            if zlib.crc32(data, zlib.crc32(kind)) != int.from_bytes(crc, "big"):
                return f"checksum error in its {name} chunk"
            if kind == b"IEND":
                return ""


class ImageReader:
    """Read an image's pixels into one array, optionally in a background thread.

    Lets a caller start on the top of an image (e.g. the left eye of an
    over/under frame) while the bottom is still being decoded. OpenImageIO
    releases the GIL while it decodes. Use it as a context manager, or call
    :meth:`cancel` when done, so the thread is stopped and joined before an
    error propagates.

    Parameters
    ----------
    path
        The image file (``str``, ``bytes`` or path-like).
    part
        Which part of a multi-part file: an index from 0 or a part name;
        default the first (or the eye's part).
    eye
        ``"left"`` or ``"right"``: read that eye of a multi-view (stereo) EXR —
        its part and its channels, named without the view (``left.R`` → ``R``).
        :attr:`ImageInfo.eyes` says whether a file has them.
    channels
        Channel names or indices to read, in the order wanted (of the part, or
        of the eye); default all. Only the range of channels they span is
        decoded.
    allow_damaged
        Read a file the decoder reports as damaged anyway: rows it cannot
        decode are black (0) and :attr:`notes` says so. Default: refuse it.
    chunk_rows
        Rows decoded per step (rounded up to whole tiles).

    Attributes
    ----------
    info : ImageInfo
        What is being read: display-window size, the channels read, notes.
    pixels : ndarray
        ``(H, W, C)`` array being filled (uint8/uint16 for integer files,
        float32 otherwise); rows are valid once :meth:`wait_rows` returned.

    Raises
    ------
    ImageIOError
        If the file is missing, not a regular file, empty, or no image.
    OptionError
        For a ``part``, ``eye`` or ``channels`` the file does not have.
    LayoutError
        For ``eye`` on a file without left and right views.
    """

    def __init__(self, path: str | bytes | os.PathLike[Any], *, part: int | str | None = None,
                 eye: Eye | None = None, channels: Sequence[str | int] | None = None,
                 allow_damaged: bool = False, chunk_rows: int = 256) -> None:
        self._path = display_path(path)
        self._raw_path = os.fspath(path)
        self._file = open_input(path)
        try:
            self._setup(part, eye, channels, bool(allow_damaged), chunk_rows)
        except BaseException:
            self._file.close()
            raise
        self._done = self._first_row
        self._error: BaseException | None = None
        self._cancelled = False
        self._cond = threading.Condition()
        self._started = False
        self._thread: threading.Thread | None = None  # only one this reader started
        self._damage: list[str] = []

    # -- set-up: what to read -------------------------------------------------

    def _setup(self, part: int | str | None, eye: str | None,
               channels: Sequence[str | int] | None, allow_damaged: bool,
               chunk_rows: int) -> None:
        inp = self._file.inp
        info = info_of(self._path, inp, part)
        names, file_channels = info.channels, info.channels
        if eye is not None:
            validate_choice("eye", eye, ("left", "right"), parameter="eye")
            if not info.eyes:
                views = ", ".join(info.views) or "none"
                raise LayoutError(f"{self._path} holds no left and right views "
                                  f"(views: {views}); read it without eye")
            source = info.eyes[eye]
            if part is not None and info.part != source.part:
                raise OptionError(f"the {eye} eye of {self._path} is in part {source.part}, "
                                  f"not part {part!r}", parameter="part")
            if info.part != source.part:
                info = info_of(self._path, inp, source.part)
            names, file_channels = source.names, source.channels
        picked = self._pick(names, channels)
        self._index = [info.channels.index(file_channels[i]) for i in picked]
        spec = inp.spec()
        stored = info.pixel_type
        # Integers stay integers; every float type is read as float32 (the type
        # OpenCV resamples); anything else is converted to float32.
        self._fmt = stored if stored in ("uint8", "uint16") else "float"
        dtype = {"uint8": np.uint8, "uint16": np.uint16}.get(self._fmt, np.float32)
        self._allow_damaged = allow_damaged
        self._tiled = bool(spec.tile_width)
        self._z = (int(spec.z), int(spec.z) + max(1, int(spec.depth)))
        grid = int(spec.tile_height) if self._tiled else 1
        self._step = -(-max(1, int(chunk_rows)) // grid) * grid
        self._fine = grid if self._tiled else max(
            1, int(spec.getattribute("oiio:RowsPerChunk") or spec.getattribute(
                "tiff:RowsPerStrip") or 1))
        display, data = info.display_window, info.data_window
        assert display is not None and data is not None
        self._display, self._data = display, data
        self._rows = (max(display.y, data.y), min(display.y + display.height,
                                                    data.y + data.height))
        self._cols = (max(display.x, data.x), min(display.x + display.width,
                                                    data.x + data.width))
        if self._rows[1] <= self._rows[0] or self._cols[1] <= self._cols[0]:
            self._rows = (display.y, display.y)  # nothing to read: all black
        self._first_row = self._rows[0] - display.y
        whole = display == data
        shape = (display.height, display.width, len(self._index))
        self.pixels = np.empty(shape, dtype) if whole else np.zeros(shape, dtype)
        self.info = dataclasses.replace(info, channels=tuple(names[i] for i in picked))
        self._png = info.file_format == "png"
        self._stream_lost = False
        self._problems: dict[str, None] = {}  # the decoder's complaints, in order, once each
        self._lost, self._first_lost = 0, 1 << 62

    def _pick(self, names: tuple[str, ...], channels: Sequence[str | int] | None) -> list[int]:
        if channels is None:
            return list(range(len(names)))
        if isinstance(channels, (str, int)):
            channels = [channels]
        picked: list[int] = []
        for c in channels:
            if isinstance(c, str) and c in names:
                index = names.index(c)
            elif isinstance(c, (int, np.integer)) and not isinstance(c, bool) and (
                    0 <= int(c) < len(names)):
                index = int(c)
            else:
                raise OptionError(f"channel {c!r} is not in {self._path}; it has: "
                                  f"{', '.join(names)}", parameter="channels")
            if index in picked:
                raise OptionError(f"channel {c!r} asked twice", parameter="channels")
            picked.append(index)
        if not picked:
            raise OptionError("channels is empty; name at least one", parameter="channels")
        return picked

    # -- the decode -----------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(H, W, C)`` of the image."""
        return self.pixels.shape  # type: ignore[return-value]

    @property
    def notes(self) -> tuple[str, ...]:
        """How the pixels were read (windows, damage); complete once every row is read."""
        return self.info.notes + tuple(self._damage)

    def _bands(self) -> Iterator[tuple[int, int]]:
        """File rows to decode, in steps on the data window's grid (of tiles, of chunks).

        Tiled files are read in whole tile rows; scanline files only within the
        display window.
        """
        top, bottom = self._rows
        data_top, data_bottom = self._data.y, self._data.y + self._data.height
        first = data_top + (top - data_top) // self._step * self._step
        for y0 in range(first, bottom, self._step):
            y1 = min(y0 + self._step, data_bottom)
            yield (y0, y1) if self._tiled else (max(y0, top), min(y1, bottom))

    def _decode(self, y0: int, y1: int, chans: tuple[int, int]) -> Any:
        inp = self._file.inp
        c0, c1 = chans
        if self._tiled:
            x0 = self._data.x
            return inp.read_tiles(x0, x0 + self._data.width, y0, y1, *self._z, c0, c1, self._fmt)
        return inp.read_scanlines(y0, y1, self._z[0], c0, c1, self._fmt)

    def _try(self, y0: int, y1: int, chans: tuple[int, int]) -> tuple[np.ndarray | None, str]:
        """Decode file rows ``[y0, y1)``: the rows (None if lost) and the decoder's complaint."""
        if self._stream_lost:
            return None, ""
        inp = self._file.inp
        rows = self._decode(y0, y1, chans)
        problem = inp.geterror() if (rows is None or inp.has_error) else ""
        problem = problem or clear_oiio_error()
        if rows is None:
            problem = problem or "the decoder failed without saying why"
        reason = _first_line(problem, self._file.name, self._path) if problem else ""
        if rows is None:
            return None, reason
        return np.asarray(rows).reshape(y1 - y0, self._data.width, chans[1] - chans[0]), reason

    def _read_band(self, y0: int, y1: int, chans: tuple[int, int]) -> np.ndarray:
        """Decode file rows ``[y0, y1)``; refuse damage, or (allowed) black out what fails."""
        rows, problem = self._try(y0, y1, chans)
        if problem and not self._allow_damaged:
            raise _damaged(self._path, problem)
        if problem:
            self._problems.setdefault(problem, None)
        if rows is not None:  # intact, or decoded with a warning (kept, and noted)
            return rows
        # Retry in the format's own blocks; what still fails stays black. A PNG
        # decoder is a stream: after one failure the rest is lost (and each retry
        # would make libpng print another line).
        out = np.zeros((y1 - y0, self._data.width, chans[1] - chans[0]), self.pixels.dtype)
        for a in range(y0, y1, self._fine):
            b = min(a + self._fine, y1)
            piece, _ = self._try(a, b, chans)
            if piece is None:
                self._stream_lost = self._png
                self._lost += b - a
                self._first_lost = min(self._first_lost, a - self._data.y)
            else:
                out[a - y0:b - y0] = piece
        return out

    def _damage_note(self) -> str:
        what = "; ".join(self._problems)
        if not self._lost:
            return (f"{self._path} is damaged ({what}); read anyway: parts of it may be "
                    "wrong (grey, black or garbled)")
        return (f"{self._path} is damaged ({what}); read anyway: {self._lost} of "
                f"{self._data.height} rows unreadable from row {self._first_lost} on, "
                "left black")

    def _run(self) -> None:
        top, bottom = self._rows
        c0, c1 = min(self._index), max(self._index) + 1
        take = [i - c0 for i in self._index]
        contiguous = take == list(range(c1 - c0))
        dx0, dx1 = self._cols[0] - self._data.x, self._cols[1] - self._data.x
        ox0, ox1 = self._cols[0] - self._display.x, self._cols[1] - self._display.x
        try:
            if self._png and top < bottom:
                problem = png_damage(self._raw_path)
                if problem and not self._allow_damaged:
                    raise _damaged(self._path, problem)
                if problem:
                    self._problems[problem] = None
            for y0, y1 in self._bands():
                if self._cancelled:
                    raise ImageIOError(f"reading {self._path} was cancelled")
                rows = self._read_band(y0, y1, (c0, c1))
                a, b = max(y0, top), min(y1, bottom)  # the rows inside the display window
                rows = rows[a - y0:b - y0, dx0:dx1]
                out = self.pixels[a - self._display.y:b - self._display.y, ox0:ox1]
                out[...] = rows if contiguous else rows[..., take]
                with self._cond:
                    self._done = b - self._display.y
                    self._cond.notify_all()
            if self._problems:
                self._damage.append(self._damage_note())
            with self._cond:
                self._done = self.pixels.shape[0]
                self._cond.notify_all()
        except Exception as exc:  # handed to the waiting caller (never lost in a thread)
            with self._cond:
                self._error = exc
                self._cond.notify_all()
        finally:
            self._file.close()  # by the thread that used it

    # -- control --------------------------------------------------------------

    def start(self) -> ImageReader:
        """Start decoding in a background thread; returns self."""
        if not self._started and not self._cancelled:
            self._started = True
            # Not a daemon: the interpreter never exits while it is inside OpenImageIO.
            self._thread = threading.Thread(target=self._run, name="panoconv-read")
            self._thread.start()
        return self

    def wait_rows(self, stop: int) -> None:
        """Block until rows ``[0, stop)`` are decoded.

        Raises
        ------
        ImageIOError
            If decoding failed (e.g. a truncated or damaged file) or was cancelled.
        """
        if not self._started:  # not started: decode here, synchronously
            if self._cancelled:
                raise ImageIOError(f"reading {self._path} was cancelled")
            self._started = True
            self._run()
        with self._cond:
            while self._done < stop and self._error is None:
                self._cond.wait()
            if self._error is not None:
                raise self._error

    def cancel(self) -> None:
        """Stop decoding at the next band and wait for the thread to end.

        Rows already decoded stay valid. Safe to call at any time, more than once;
        after it returns no thread of this reader is running and the file is closed.
        """
        self._cancelled = True
        if not self._started:
            self._file.close()
        elif self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()

    def __enter__(self) -> ImageReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.cancel()

    def result(self) -> np.ndarray:
        """Wait for the whole image and return it."""
        self.wait_rows(self.pixels.shape[0])
        return self.pixels


def read_pixels(path: str | bytes | os.PathLike[Any], *, part: int | str | None = None,
                eye: Eye | None = None, channels: Sequence[str | int] | None = None,
                allow_damaged: bool = False) -> tuple[np.ndarray, ImageInfo]:
    """Read an image and describe what was read (see :class:`ImageReader`).

    Returns
    -------
    tuple of ndarray and ImageInfo
        The pixels as :func:`read_image` returns them, and their description,
        whose ``notes`` say how they were read.
    """
    with ImageReader(path, part=part, eye=eye, channels=channels,
                     allow_damaged=allow_damaged) as reader:
        pixels = reader.result()
    return pixels, dataclasses.replace(reader.info, notes=reader.notes)


def read_image(path: str | bytes | os.PathLike[Any], *, part: int | str | None = None,
               eye: Eye | None = None, channels: Sequence[str | int] | None = None,
               allow_damaged: bool = False) -> np.ndarray:
    """Read an image file into an array.

    Parameters
    ----------
    path
        Any file OpenImageIO reads (EXR, JPEG, PNG, TIFF, …); ``str``, ``bytes``
        or path-like (non-UTF-8 names work on Linux).
    part, eye, channels, allow_damaged
        What to read, as for :class:`ImageReader`: a part (index or name), an
        eye of a multi-view EXR, a channel subset; whether to accept a file the
        decoder reports as damaged.

    Returns
    -------
    ndarray
        ``(H, W, C)`` with ``H × W`` the display window: uint8 or uint16 for
        8/16-bit integer files (values as stored, i.e. usually sRGB-encoded),
        float32 for half, float and every other type (values as stored, usually
        scene-linear); 0 where the data window does not cover the display window.

    Raises
    ------
    ImageIOError
        If the file is missing, not a regular file, empty, not an image,
        truncated or damaged (one line saying which).
    OptionError, LayoutError
        For a ``part``, ``eye`` or ``channels`` the file does not have.
    """
    return read_pixels(path, part=part, eye=eye, channels=channels,
                       allow_damaged=allow_damaged)[0]
