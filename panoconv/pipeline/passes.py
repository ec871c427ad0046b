"""Many-channel frames converted a few channels at a time.

A renderer's EXR holds R G B A and many passes and data channels: one eye of an
11-channel 16384² frame is 5.9 GB as float32, more than the whole RGB job needs.
When what the reader would hold exceeds :data:`PASS_BYTES`, the conversion runs
in **passes**: each decodes the file again but keeps only a group of consecutive
channels, resamples them (one eye at a time, as the RGB job does) into the
assembled output, and the output is encoded and written once, after the last
pass. Every channel is resampled as in one pass (the sampler treats channels
apart), so the output is the same bit for bit; the decode is paid once per pass.

NaN/Inf repair is per channel too; the count panoconv reports (pixels with a
non-finite value in any channel) is kept exact across passes by one bit per
source pixel (:class:`NonfiniteUnion`), so ``--fixnan error`` refuses with the
same number as box3's note.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..colourplan import ColourPlan
from ..errors import PixelError
from ..resources import format_bytes

__all__ = ["PASS_BYTES", "NonfiniteUnion", "channel_groups", "describe", "finish", "pass_plan",
           "store_dtype"]

PASS_BYTES = 1 << 30
"""Decoded bytes (float32, all channels) from which a frame is converted in passes."""

_ASSEMBLY_BUDGET = 7 << 28  # 1.75 GiB: a pass's decoded channels + the assembled output
_POPCOUNT = np.array([v.bit_count() for v in range(256)], np.uint8)


def store_dtype(plan: ColourPlan) -> np.dtype:
    """dtype the passes assemble the output in: the output's own float16 when
    encoding it is only that cast (so storing first changes nothing), else the
    working dtype."""
    out = np.dtype(plan.encoder.out_dtype)
    if out == np.float16 and plan.encoder.is_identity:
        return out
    return np.dtype(plan.working_dtype)


def channel_groups(held_bytes: int, channels: int, store_bytes: int) -> list[range]:
    """The channel groups of the passes (one group: no passes).

    Parameters
    ----------
    held_bytes
        What the reader would hold with every channel (one eye when an
        over/under frame is read one eye at a time), bytes.
    channels
        Channels converted.
    store_bytes
        The assembled output, bytes.

    Returns
    -------
    list of range
        Consecutive channel indices per pass, as many as fit
        :data:`_ASSEMBLY_BUDGET` with the assembled output (at least one).
    """
    if channels <= 4 or held_bytes < PASS_BYTES:
        return [range(channels)]
    per_channel = held_bytes / channels
    size = max(1, int((_ASSEMBLY_BUDGET - store_bytes) // per_channel))
    if size >= channels:
        return [range(channels)]
    return [range(k, min(channels, k + size)) for k in range(0, channels, size)]


class NonfiniteUnion:
    """Source pixels holding NaN or ±Inf in any channel, over every pass: one bit each.

    Parameters
    ----------
    shape
        ``(rows, cols)`` of the decoded frame.
    """

    def __init__(self, shape: tuple[int, int]) -> None:
        self.bits = np.zeros((shape[0], (shape[1] + 7) // 8), np.uint8)

    def add(self, pixels: np.ndarray, frame: np.ndarray) -> None:
        """Mark the non-finite pixels of ``pixels``: whole rows of ``frame`` (a view)."""
        if pixels.dtype.kind != "f" or pixels.size == 0:
            return
        offset = pixels.__array_interface__["data"][0] - frame.__array_interface__["data"][0]
        row, rest = divmod(offset, frame.strides[0])
        if rest or pixels.shape[1] != frame.shape[1] or not np.shares_memory(pixels, frame):
            raise ValueError("passes count non-finite pixels of whole rows of the frame")
        bad = ~np.isfinite(pixels)
        if bad.ndim == 3:
            bad = bad.any(axis=2)
        if bad.any():
            self.bits[row : row + len(bad)] |= np.packbits(bad, axis=1)

    def count(self) -> int:
        """How many pixels were marked."""
        return int(np.take(_POPCOUNT, self.bits).sum(dtype=np.int64))


def pass_plan(plan: ColourPlan) -> ColourPlan:
    """A copy of ``plan`` for one pass's :meth:`~ColourPlan.prepare`: it repairs as
    the job asks but counts nothing that the job reports (the union does), and
    never refuses (``fixnan="error"`` refuses once every pass is done)."""
    return replace(plan, fixnan="black" if plan.fixnan == "error" else plan.fixnan,
                   notes=[], repaired=0, seen=0, frame_pixels=1 << 62)


def finish(plan: ColourPlan, union: NonfiniteUnion) -> None:
    """Give the job's plan the frame's non-finite count; refuse for ``fixnan="error"``.

    Raises
    ------
    PixelError
        With ``fixnan="error"`` when some pixel is not finite.
    """
    count = union.count()
    if count and plan.fixnan == "error":
        raise PixelError(f"{count} pixels hold NaN or Inf (use --fixnan box3 or black)")
    plan.repaired = count


def describe(groups: list[range], held_bytes: int) -> str:
    """The note a job in passes adds."""
    size = max(len(g) for g in groups)
    return (f"converted the {groups[-1].stop} channels {size} at a time, in {len(groups)} "
            f"passes (all at once would hold {format_bytes(held_bytes)}; each pass decodes "
            f"the file again)")
