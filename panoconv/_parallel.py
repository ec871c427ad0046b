"""Work split over both cores by our own threads, OpenCV's threading off meanwhile.

OpenCV parallelises each call over its own pool, which pays off for big calls
but leaves many small ones (a footprint's tap groups) half idle, and its pool
serialises calls made from several threads at once. For such work, two of our
threads with OpenCV single-threaded inside keep both cores busy (OpenCV and
NumPy release the GIL).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import cv2

__all__ = ["THREADS", "on_both_cores"]

THREADS = 2
_T = TypeVar("_T")


def on_both_cores(work: Callable[[_T], None], items: Sequence[_T]) -> None:
    """Run ``work(item)`` for every item on :data:`THREADS` threads (in order on one
    thread when there is one item).

    Items must touch disjoint outputs: they run in any order. The first
    exception is raised once every item has ended.
    """
    if len(items) <= 1:
        for item in items:
            work(item)
        return
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(work, items))
    finally:
        cv2.setNumThreads(threads)
