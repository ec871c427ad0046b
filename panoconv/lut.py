"""Shaped 3D LUTs that stand in for slow OCIO view transforms (ACES 2.0 …).

An OCIO display/view transform of scene-linear pixels (ACES 2.0 SDR: ~3 µs a
pixel on two cores, 79 s for a 1536×18432 strip) is baked once into:

* a **shaper** per channel, ``s = log2(x + c)``, nodes uniform in ``s`` from a
  little below 0 up to :data:`SHAPER_TOP` (2^8 × mid-grey = 46.08); one node sits
  exactly at 0 (ACEScct-like: nearly linear around black, logarithmic above);
* a :data:`LUT_SIZE`\\ ³ **cube** of the exact transform at those nodes, read
  with **tetrahedral** interpolation (vectorised NumPy, in parallel bands);
* a per-cell **exact flag**. ACES 2.0 maps colours onto the display gamut with
  a hull that has a crease at the cusp of each hue, so a few cells around the
  most saturated colours cannot be interpolated to one code at any practical
  size. Cells are flagged at bake time (the exact transform at every cell centre,
  second differences of the cube, a training sample) and their pixels go
  through OCIO itself, as do pixels outside the shaper's range (above its top,
  far below 0, NaN).

Every bake is then **validated** against the exact transform on an independent
sample (random values, ramps, saturated primaries and secondaries, highlights
up to the top, small negatives): :attr:`ViewLUT.passed` is true when the largest
error, before quantisation, is at most :data:`MAX_ERROR_8BIT` of an 8-bit code;
otherwise the caller keeps the exact path. The figures, per test set, are in
:attr:`ViewLUT.stats` (8-bit and 16-bit codes).

Baked LUTs are kept in the disk cache (:func:`panoconv.cache.fetch`, kind
``view-lut``) and in the process (:func:`_fetch`).

This module does not call OCIO itself: :func:`bake_view_lut` takes the exact
transform as a function (``panoconv.ocio`` provides it).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "LUT_SIZE",
    "MAX_ERROR_8BIT",
    "SHAPER_TOP",
    "TEST_SETS",
    "Shaper",
    "ViewLUT",
    "bake_view_lut",
    "fetch_view_lut",
]

LUT_SIZE = 97
SHAPER_TOP = 2.0**8 * 0.18  # 46.08: scene-linear values above go through OCIO
SHAPER_OFFSET = 2.0**-6  # c in log2(x + c): the shaper is nearly linear for |x| << c
SHAPER_BELOW_ZERO = 4  # nodes below x = 0 (renders and ringing filters leave small negatives)
MAX_ERROR_8BIT = 1.0  # validation bound, in 8-bit codes, before quantisation
FORMAT_VERSION = 1
TEST_SETS: tuple[str, ...] = (
    "random 0..1", "random log", "random 0..top", "grey ramp", "saturated ramps",
    "highlights 1..top", "small negatives",
)
# Cells whose exact value at the centre, or at a training sample, differs from the
# interpolation by more than this many 8-bit codes go through OCIO, as do cells next
# to a node whose second difference exceeds _D2_FLAG codes (a crease). Centres are
# probed only next to nodes bending more than _D2_PROBE codes: elsewhere the
# interpolation error is below a tenth of a code (measured on ACES 2.0 SDR).
_CENTRE_FLAG = 0.3
_TRAIN_FLAG = 0.3
_D2_FLAG = 2.5
_D2_PROBE = 0.5
_TRAIN_COUNT = 65536  # training pixels per test-set kind
_CHUNK = 32768  # pixels per parallel chunk: a few arrays of it stay in cache
_THREADS = 2


@dataclass(frozen=True)
class Shaper:
    """The per-channel shaper ``s = log2(x + offset)``, sampled at ``size`` nodes.

    Attributes
    ----------
    size
        Nodes per axis of the cube.
    top
        Largest scene-linear value covered (the last node).
    offset
        ``c`` of ``log2(x + c)``.
    below
        Nodes below 0; node ``below`` is exactly 0.
    """

    size: int = LUT_SIZE
    top: float = SHAPER_TOP
    offset: float = SHAPER_OFFSET
    below: int = SHAPER_BELOW_ZERO

    @property
    def step(self) -> float:
        """Node spacing in ``log2(x + c)``."""
        return (np.log2(self.top + self.offset) - np.log2(self.offset)) / (self.size - 1 - self.below)

    def nodes(self) -> NDArray[np.float64]:
        """``(size,)`` scene-linear value of each node, increasing; node ``below`` is 0."""
        s = np.log2(self.offset) + (np.arange(self.size) - self.below) * self.step
        x = np.exp2(s) - self.offset
        x[self.below] = 0.0
        return x

    def centres(self) -> NDArray[np.float64]:
        """``(size - 1,)`` value half-way (in the shaper) between consecutive nodes."""
        s = np.log2(self.offset) + (np.arange(self.size - 1) + 0.5 - self.below) * self.step
        return np.exp2(s) - self.offset

    @property
    def lowest(self) -> float:
        """The first node (a small negative value)."""
        return float(self.nodes()[0])

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        """Continuous cube coordinate of scene-linear values (float32, any shape).

        Values outside ``[lowest, top]`` give coordinates outside ``[0, size - 1]``
        (or NaN); :class:`ViewLUT` sends those pixels to the exact transform.
        """
        scale = np.float32(1.0 / (self.step * np.log(2.0)))
        shift = np.float32(self.below - np.log2(self.offset) / self.step)
        import cv2  # here, not at import: the CLI imports OpenCV while the input decodes

        shifted = np.asarray(x, np.float32) + np.float32(self.offset)
        u = cv2.log(shifted.reshape(-1, 1)).reshape(shifted.shape)  # OpenCV's SIMD log
        with np.errstate(invalid="ignore"):
            u *= scale
        u += shift
        bad = ~(shifted > 0)  # log of 0, negatives and NaN: make them unmistakably outside
        if bad.any():
            u[bad] = np.nan
        return u

    def key(self) -> list[float]:
        return [self.size, self.top, self.offset, self.below]


@dataclass(eq=False)
class ViewLUT:
    """A baked, validated view transform: scene-linear RGB → display-encoded RGB.

    Attributes
    ----------
    shaper
        The per-channel shaper.
    cube
        ``(size³, 3)`` float32, the exact transform at the nodes, red slowest.
    exact_cells
        ``(size³,)`` bool: the cell whose lowest corner is this node goes through
        the exact transform.
    stats
        ``(len(TEST_SETS), 5)`` float64 validation figures per test set: max and
        99th-percentile error in 8-bit codes, the same in 16-bit codes, and the
        fraction of the set's pixels sent to the exact transform.
    """

    shaper: Shaper
    cube: NDArray[np.float32]
    exact_cells: NDArray[np.bool_]
    stats: NDArray[np.float64]

    @property
    def passed(self) -> bool:
        """True when every test set is within :data:`MAX_ERROR_8BIT`."""
        return bool(self.stats[:, 0].max() <= MAX_ERROR_8BIT)

    @property
    def max_error_8bit(self) -> float:
        """Largest validation error, 8-bit codes."""
        return float(self.stats[:, 0].max())

    @property
    def max_error_16bit(self) -> float:
        """Largest validation error, 16-bit codes."""
        return float(self.stats[:, 2].max())

    def describe(self) -> str:
        """One line: size and validated accuracy."""
        n = self.shaper.size
        return (f"{n}³ shaped LUT, within {self.max_error_8bit:.2f} of an 8-bit code "
                f"({self.max_error_16bit:.0f} 16-bit codes) of OCIO")

    def apply(self, rgb: np.ndarray, exact: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Transform pixels: the cube where it is valid, ``exact`` elsewhere.

        Parameters
        ----------
        rgb
            ``(..., 3)`` float scene-linear pixels (exposure already applied).
        exact
            The exact transform of ``(n, 3)`` float32 pixels, called at most once.

        Returns
        -------
        ndarray
            ``(..., 3)`` float32 display-encoded values (nominally 0..1).
        """
        flat = np.ascontiguousarray(rgb, np.float32).reshape(-1, 3)
        out = np.empty_like(flat)
        flagged: list[np.ndarray] = []

        def work(start: int) -> None:
            stop = min(len(flat), start + _CHUNK)
            need = self._interpolate(flat[start:stop], out[start:stop])
            if need.size:
                flagged.append(need + start)

        starts = range(0, len(flat), _CHUNK)
        if len(flat) <= _CHUNK:
            work(0)
        else:
            with ThreadPoolExecutor(_THREADS) as pool:
                list(pool.map(work, starts))
        if flagged:
            idx = np.concatenate(flagged)
            out[idx] = exact(flat[idx])
        return out.reshape(rgb.shape[:-1] + (3,))

    def _interpolate(self, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Tetrahedral interpolation of ``(n, 3)`` pixels into ``out``; returns the
        indices of pixels that need the exact transform (out of range or flagged).

        Written for speed on two cores. The cube is padded by one node on every
        side, and pixels outside the shaper's range (NaN included) are clamped into
        the padding, whose cells are all flagged: one lookup finds every pixel that
        needs OCIO. The cube is stored as 16-bit fractions (1/65535 of an output
        code range, 0.002 of an 8-bit code; outputs are clipped to 0..1 anyway),
        half the cache footprint of float32. Float32 throughout (NumPy promotes
        int/float mixing to float64), indices computed in float32 (exact below
        2^24) and widened once per corner, OpenCV's SIMD log and channel merge.
        """
        import cv2  # here, not at import: the CLI imports OpenCV while the input decodes

        n = self.shaper.size
        m = n + 2  # padded
        count = len(x)
        if count == 0:
            return np.zeros(0, np.intp)
        shifted = np.asarray(x, np.float32) + np.float32(self.shaper.offset)
        v = cv2.log(shifted.reshape(-1, 1)).reshape(shifted.shape)  # NaN/-inf outside
        scale = 1.0 / (self.shaper.step * np.log(2.0))
        shift = self.shaper.below + 1 - np.log2(self.shaper.offset) / self.shaper.step
        cv2.addWeighted(v, scale, v, 0.0, shift, dst=v)  # one pass: v·scale + shift
        np.fmax(v, np.float32(0), out=v)  # NaN → 0: the padding
        np.fmin(v, np.float32(n + 0.999), out=v)  # so that floor(v) ≤ n
        whole = np.floor(v)
        v -= whole
        fr, fg, fb = np.ascontiguousarray(v.T)
        base = whole @ np.array([m * m, m, 1], np.float32)  # exact: below 2^24
        big = np.maximum(fr, fg)
        np.maximum(big, fb, out=big)
        small = np.minimum(fr, fg)
        np.minimum(small, fb, out=small)
        mid = fr + fg
        mid += fb
        mid -= big
        mid -= small
        # The tetrahedron walks from the base corner along the axis of the largest
        # fraction, then the middle one: corner 1 = base + step of the largest
        # axis, corner 2 = the far corner - step of the smallest axis. The order of
        # the fractions, as three comparison bits, picks both steps from tables.
        order = (fr >= fg).view(np.uint8) + np.uint8(2) * (fg >= fb).view(np.uint8)
        order += np.uint8(4) * (fr >= fb).view(np.uint8)
        corner1 = (base + np.take(self._steps[0], order)).astype(np.intp)
        far = base + np.float32(m * m + m + 1)
        corner2 = (far - np.take(self._steps[1], order)).astype(np.intp)
        far_index = far.astype(np.intp)
        base_index = base.astype(np.intp)
        unit = np.float32(1 / 65535)
        big -= mid
        big *= unit  # weight of corner 1
        mid -= small
        mid *= unit  # of corner 2
        small *= unit  # of the far corner
        first = np.float32(unit) - big
        first -= mid
        first -= small  # of the base corner
        weights = ((corner1, big), (corner2, mid), (far_index, small))
        gathered = np.empty(count, np.uint16)
        term = np.empty(count, np.float32)
        planes = []
        for plane, (low, span) in zip(self._planes16, self._ranges):
            np.take(plane, base_index, out=gathered, mode="clip")
            acc = np.multiply(gathered, first, dtype=np.float32)
            for index, weight in weights:
                np.take(plane, index, out=gathered, mode="clip")
                np.multiply(gathered, weight, out=term)
                acc += term
            acc *= span  # the weights sum to 1/65535: back to output values
            acc += low
            planes.append(acc.reshape(count, 1))
        merged = cv2.merge(planes, dst=out.reshape(count, 1, 3))
        if not np.shares_memory(merged, out):  # OpenCV could not write in place
            out[:] = merged.reshape(count, 3)
        return np.flatnonzero(np.take(self._padded_flags, base_index, mode="clip"))

    @functools.cached_property
    def _steps(self) -> tuple[np.ndarray, np.ndarray]:
        """Index steps of the largest and of the smallest fraction's axis (padded grid),
        by the order bits ``r≥g + 2·(g≥b) + 4·(r≥b)``; impossible orders give 0."""
        m = self.shaper.size + 2
        axis_step = {"r": m * m, "g": m, "b": 1}
        largest = np.zeros(8, np.float32)
        smallest = np.zeros(8, np.float32)
        for bits in range(8):
            r_ge_g, g_ge_b, r_ge_b = bits & 1, bits >> 1 & 1, bits >> 2 & 1
            big = "r" if r_ge_g and r_ge_b else "g" if g_ge_b and not r_ge_g else "b"
            low = "r" if not (r_ge_g or r_ge_b) else "g" if r_ge_g and not g_ge_b else "b"
            largest[bits], smallest[bits] = axis_step[big], axis_step[low]
        return largest, smallest

    @functools.cached_property
    def _ranges(self) -> tuple[tuple[np.float32, np.float32], ...]:
        """Per channel: the cube's lowest value and its range (of 65535 steps)."""
        low = self.cube.min(axis=0)
        span = np.maximum(self.cube.max(axis=0) - low, np.float32(1e-12))
        return tuple((np.float32(lo), np.float32(sp)) for lo, sp in zip(low, span))

    @functools.cached_property
    def _planes16(self) -> tuple[np.ndarray, ...]:
        """The cube padded by one node (edge values), per channel, as 16-bit fractions
        of the channel's range."""
        n = self.shaper.size
        grid = self.cube.reshape(n, n, n, 3)
        padded = np.pad(grid, ((1, 1), (1, 1), (1, 1), (0, 0)), mode="edge")
        planes = []
        for k, (low, span) in enumerate(self._ranges):
            codes = np.rint((padded[..., k] - low) * (np.float32(65535) / span))
            planes.append(np.ascontiguousarray(codes, np.uint16).ravel())
        return tuple(planes)

    @functools.cached_property
    def _padded_flags(self) -> np.ndarray:
        """``exact_cells`` on the padded grid, with every cell of the padding flagged."""
        n = self.shaper.size
        flags = np.ones((n + 2,) * 3, bool)
        flags[1:n, 1:n, 1:n] = self.exact_cells.reshape(n, n, n)[:-1, :-1, :-1]
        return flags.ravel()


def _grid(values: np.ndarray) -> np.ndarray:
    """``(len³, 3)`` float32 of every (r, g, b) combination, red slowest."""
    r, g, b = np.meshgrid(values, values, values, indexing="ij")
    return np.stack([r.ravel(), g.ravel(), b.ravel()], axis=1).astype(np.float32)


def _test_sets(shaper: Shaper, seed: int, count: int) -> dict[str, np.ndarray]:
    """Samples of each :data:`TEST_SETS` kind, ``(n, 3)`` float32 scene-linear."""
    rng = np.random.default_rng(seed)
    top = shaper.top
    ramp = np.geomspace(1e-5, top, count // 8)
    hues = np.array([(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1)], float)
    saturated = [ramp[:, None] * (hue + (1 - hue) * s)[None, :]
                 for hue in hues for s in (0.0, 0.01, 0.1, 0.5)]
    sets = {
        "random 0..1": rng.uniform(0, 1, (count, 3)),
        "random log": np.exp(rng.uniform(np.log(1e-4), np.log(top), (count, 3))),
        "random 0..top": rng.uniform(0, top, (count, 3)),
        "grey ramp": np.repeat(np.geomspace(1e-5, top, count // 4)[:, None], 3, axis=1),
        "saturated ramps": np.concatenate(saturated),
        "highlights 1..top": np.exp(rng.uniform(0, np.log(top), (count, 3))),
        "small negatives": rng.uniform(shaper.lowest, 0.2, (count, 3)),
    }
    return {name: sets[name].astype(np.float32) for name in TEST_SETS}


def _second_differences(cube: np.ndarray, n: int) -> np.ndarray:
    """``(n, n, n)`` largest absolute second difference at each node, 8-bit codes,
    along the three axes and the main diagonal (0 on the border)."""
    codes = cube.reshape(n, n, n, 3) * np.float32(255)
    d2 = np.zeros((n, n, n), np.float32)
    inner = (slice(1, -1),) * 3
    for axis in range(3):
        mid = tuple(slice(1, -1) if a == axis else slice(None) for a in range(3))
        lo = tuple(slice(0, -2) if a == axis else slice(None) for a in range(3))
        hi = tuple(slice(2, None) if a == axis else slice(None) for a in range(3))
        second = np.abs(codes[hi] - 2 * codes[mid] + codes[lo]).max(axis=-1)
        np.maximum(d2[mid], second, out=d2[mid])
    diagonal = np.abs(codes[2:, 2:, 2:] - 2 * codes[inner] + codes[:-2, :-2, :-2]).max(axis=-1)
    np.maximum(d2[inner], diagonal, out=d2[inner])
    return d2


def _cells_touching(nodes: np.ndarray) -> np.ndarray:
    """``(n-1)³`` bool: cells with at least one corner among the ``(n, n, n)`` ``nodes``."""
    n = nodes.shape[0]
    cells = np.zeros((n - 1,) * 3, bool)
    for dr in (0, 1):
        for dg in (0, 1):
            for db in (0, 1):
                cells |= nodes[dr : n - 1 + dr, dg : n - 1 + dg, db : n - 1 + db]
    return cells


def bake_view_lut(exact: Callable[[np.ndarray], np.ndarray],
                  shaper: Shaper | None = None) -> dict[str, np.ndarray]:
    """Bake and validate a view transform; returns the arrays of a :class:`ViewLUT`.

    Parameters
    ----------
    exact
        The exact transform of ``(n, 3)`` float32 scene-linear pixels to
        ``(n, 3)`` float32 display-encoded values. Called twice: on the
        ``size³`` nodes, then on the centres of the cells whose corners bend
        (second difference over :data:`_D2_PROBE` codes, about a fifth of them)
        and the test samples.
    shaper
        Default :class:`Shaper`\\ ().

    Returns
    -------
    dict
        ``cube``, ``exact_cells``, ``stats`` and ``shaper`` (its key) arrays, for
        :func:`view_lut_from_arrays` (and for the cache).
    """
    shaper = shaper or Shaper()
    n = shaper.size
    cube = np.ascontiguousarray(exact(_grid(shaper.nodes())), np.float32)
    cube.setflags(write=False)
    d2 = _second_differences(cube, n)
    cells = _cells_touching(d2 > _D2_FLAG)
    probed = np.flatnonzero(_cells_touching(d2 > _D2_PROBE) & ~cells)
    centres = shaper.centres().astype(np.float32)
    pr, pg, pb = np.unravel_index(probed, (n - 1,) * 3)
    probes = np.stack([centres[pr], centres[pg], centres[pb]], axis=1)
    train = np.concatenate(list(_test_sets(shaper, 1, _TRAIN_COUNT).values()))
    tests = _test_sets(shaper, 2, 16384)
    samples = np.concatenate([probes, train] + list(tests.values()))
    result = np.ascontiguousarray(exact(samples), np.float32)
    parts = np.split(result, np.cumsum([len(probes), len(train)] +
                                       [len(v) for v in tests.values()])[:-1])
    exact_of = dict(zip(["probes", "train", *tests], parts))

    probe = ViewLUT(shaper, cube, np.zeros(n**3, bool), np.zeros((len(TEST_SETS), 5)))
    cells.ravel()[probed[_errors(probe, probes, exact_of["probes"]) * 255 > _CENTRE_FLAG]] = True
    exact_cells = np.zeros((n, n, n), bool)
    exact_cells[:-1, :-1, :-1] = cells
    exact_cells = exact_cells.ravel()
    bad = _errors(probe, train, exact_of["train"]) * 255 > _TRAIN_FLAG
    exact_cells[_cells_of(shaper, train[bad])] = True

    lut = ViewLUT(shaper, cube, exact_cells, np.zeros((len(TEST_SETS), 5)))
    stats = np.zeros((len(TEST_SETS), 5))
    for k, name in enumerate(TEST_SETS):
        values = tests[name]
        error = _errors(lut, values, exact_of[name])
        sent = np.zeros(len(values), bool)
        sent[lut._interpolate(values, np.empty_like(values))] = True
        error[sent] = 0  # those pixels are computed by the exact transform itself
        stats[k] = (error.max() * 255, np.percentile(error, 99) * 255, error.max() * 65535,
                    np.percentile(error, 99) * 65535, sent.mean())
    return {"cube": cube, "exact_cells": exact_cells, "stats": stats,
            "shaper": np.array(shaper.key(), np.float64)}


def _errors(lut: ViewLUT, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per-pixel max channel error of the interpolation alone, output clipped to 0..1
    as every integer output is."""
    interpolated = np.empty_like(x)
    lut._interpolate(x, interpolated)
    diff = np.clip(interpolated, 0, 1) - np.clip(reference, 0, 1)
    return np.abs(diff).max(axis=1)


def _cells_of(shaper: Shaper, x: np.ndarray) -> np.ndarray:
    """Flat index of the cell (its lowest node) holding each in-range pixel."""
    u = shaper.coordinates(x)
    ok = ((u >= 0) & (u <= shaper.size - 1)).all(axis=1)
    i = np.minimum(u[ok].astype(np.int64), shaper.size - 2)
    n = shaper.size
    return (i[:, 0] * n + i[:, 1]) * n + i[:, 2]


def view_lut_from_arrays(arrays: Mapping[str, np.ndarray]) -> ViewLUT:
    """A :class:`ViewLUT` from :func:`bake_view_lut`'s (or the cache's) arrays."""
    size, top, offset, below = (float(v) for v in arrays["shaper"])
    shaper = Shaper(int(size), top, offset, int(below))
    return ViewLUT(shaper, np.asarray(arrays["cube"]), np.asarray(arrays["exact_cells"]),
                   np.asarray(arrays["stats"], np.float64))


_MEMORY: dict[str, Mapping[str, np.ndarray]] = {}


def _fetch(kind: str, key: Mapping[str, object],
           build: Callable[[], Mapping[str, np.ndarray]]) -> Mapping[str, np.ndarray]:
    """Arrays of ``(kind, key)``: from this process, else the disk cache, else ``build()``.

    The disk cache (:func:`panoconv.cache.fetch`) shares a bake between processes
    (a farm bakes a view once); the in-process memo spares a batch re-reading it
    per frame, and keeps baking once per process when the cache is off.
    """
    from . import cache

    token = kind + json.dumps(key, sort_keys=True)
    if token not in _MEMORY:
        _MEMORY[token] = cache.fetch(kind, key, build, check=_check_arrays)
    return _MEMORY[token]


def _check_arrays(arrays: Mapping[str, np.ndarray]) -> bool:
    """What only this module can check of a cached entry: shapes, types, the shaper."""
    size = int(arrays["shaper"][0])
    return (arrays["shaper"].shape == (4,) and arrays["cube"].shape == (size**3, 3)
            and arrays["cube"].dtype == np.float32 and arrays["exact_cells"].dtype == bool
            and arrays["exact_cells"].shape == (size**3,)
            and arrays["stats"].shape == (len(TEST_SETS), 5)
            and bool(np.isfinite(arrays["cube"]).all()))


def fetch_view_lut(key: Mapping[str, object],
                   exact: Callable[[np.ndarray], np.ndarray]) -> ViewLUT:
    """The baked LUT of a view transform, from the cache or baked now.

    Parameters
    ----------
    key
        What identifies the transform (config, input space, display, view, looks,
        exposure): JSON-serialisable. The shaper and format version are added.
    exact
        The exact transform, used only when baking.
    """
    shaper = Shaper()
    full = dict(key, shaper=shaper.key(), version=FORMAT_VERSION)
    return view_lut_from_arrays(_fetch("view-lut", full, lambda: bake_view_lut(exact, shaper)))
