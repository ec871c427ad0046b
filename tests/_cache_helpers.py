"""Helpers shared by test_cache.py and the processes it starts (no conftest import:
conftest points ``$PANOCONV_CACHE_DIR`` at a folder of its own)."""

from __future__ import annotations

import mmap
import time

import numpy as np

ROWS = 4096  # a 1 MiB float32 array, plus a small int one


def arrays(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"a": rng.random((ROWS, 64), dtype=np.float32),
            "i": np.arange(seed, seed + 1000, dtype=np.int64)}


class Builder:
    """A build that takes ``seconds`` (so that storing pays) and counts its calls."""

    def __init__(self, seed: int = 0, seconds: float = 0.02) -> None:
        self.seed, self.seconds, self.calls = seed, seconds, 0

    def __call__(self) -> dict[str, np.ndarray]:
        self.calls += 1
        time.sleep(self.seconds)
        return arrays(self.seed)


def same(got, seed: int) -> bool:
    """Whether ``got`` holds exactly the arrays of ``seed``."""
    want = arrays(seed)
    return set(got) == set(want) and all(np.array_equal(got[k], want[k]) for k in want)


def mapped(array: np.ndarray) -> bool:
    """Whether an array is a view of a memory-mapped file."""
    base = array
    while isinstance(base, np.ndarray):
        base = base.base
    return isinstance(base, memoryview) and isinstance(base.obj, mmap.mmap)
