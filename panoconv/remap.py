"""Remap tables: for every output pixel, where to sample the source.

A :class:`RemapTable` describes one job: (source projection, size) → (target
layout, size, convention). It is built once, vectorised in float32, cached in
the process, read-only, and shared by both eyes of a stereo frame and by every
frame of a sequence. Applying it is :mod:`panoconv.sampling`'s job (the split
mirrors scikit-image's ``warp_coords`` / ``warp``).

Interpolation kernels never fall off an edge:

* an equirect eye is sampled in place with OpenCV's wrapping border, which is
  exactly the ±180° seam. Near the poles the row above the top row must be the
  top row half a turn round, not the bottom row: the few output pixels whose
  kernel reaches within :data:`PAD` rows of a pole (a small disc at the centre
  of the top and bottom faces) are sampled again from a small *pole cap*, the
  top and bottom rows padded across the poles (``patch_*`` and ``cap_*``);
* a cube is laid out as an *atlas*, a 3 × 2 grid of faces each padded by
  :data:`PAD` texels of its neighbours (folded over the cube edge), so that one
  remap samples across face edges without seams (``pad_dst`` ← ``pad_src``).

Both are derived from :mod:`panoconv.geometry`, like the main map.
"""

from __future__ import annotations

import functools
import json
import os
import threading
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import geometry
from .errors import ImageIOError, OptionError, check_positive_int, validate_choice
from .layouts import cube_face_slices

__all__ = [
    "CAP",
    "PAD",
    "RemapTable",
    "cube_to_equirect_table",
    "equirect_to_cube_table",
]

PAD = 4
"""Source padding in pixels: enough for the widest kernel (Lanczos, 8 taps)."""

_CV_LIMIT = 32767  # OpenCV's remap needs source sides below SHRT_MAX
_FORMAT_VERSION = 2


@dataclass(frozen=True, eq=False)
class RemapTable:
    """Per-output-pixel source coordinates for one conversion job.

    Attributes
    ----------
    map_x, map_y
        ``(rows, cols)`` float32 source column and row of every output pixel of
        one eye (pixel centres at integers): in the equirect eye itself, or in
        the padded cube atlas.
    source
        ``"equirect"`` or ``"cube"``.
    source_size
        Unpadded source size of one eye: ``(height, width)`` of the equirect
        eye, or ``(N, N)`` for a cube.
    target
        ``"strip"``, ``"hstrip"`` (faces use the strip table) or ``"equirect"``.
    convention
        Cube convention of the cube side of the job.
    padded_shape
        ``(rows, cols)`` of the image the maps index: the eye (equirect) or the
        padded atlas (cube).
    pad_src, pad_dst
        Cube: flat atlas indices, ``atlas[pad_dst] = atlas[pad_src]`` fills the
        padding from the interior. Empty for equirect sources.
    patch_dst, patch_x, patch_y
        Equirect: flat output indices of the pixels near the poles, and their
        coordinates in the pole cap. Empty for cube sources.
    cap_src
        Equirect: ``(cap rows, cap cols)`` flat eye indices that make the pole
        cap (rows −PAD … CAP−1 and H−CAP … H+PAD−1, padded across the seam).
    """

    map_x: NDArray[np.float32]
    map_y: NDArray[np.float32]
    source: str
    source_size: tuple[int, int]
    target: str
    convention: str
    padded_shape: tuple[int, int]
    pad_src: NDArray[np.intp]
    pad_dst: NDArray[np.intp]
    patch_dst: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, np.intp))
    patch_x: NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    patch_y: NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    cap_src: NDArray[np.intp] = field(default_factory=lambda: np.zeros((0, 0), np.intp))
    _fixed: dict[bool, tuple[np.ndarray, np.ndarray]] = field(
        default_factory=dict, repr=False, compare=False
    )
    _lock: Any = field(default_factory=threading.Lock, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in _ARRAY_FIELDS:
            getattr(self, name).setflags(write=False)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of one eye's output."""
        return (int(self.map_x.shape[0]), int(self.map_x.shape[1]))

    def fixed_point_maps(self, nearest: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Return OpenCV fixed-point maps (``CV_16SC2`` + ``CV_16UC1``), cached.

        OpenCV quantises positions to 1/32 pixel whichever map type it is given;
        fixed-point maps skip that conversion on every call.

        Parameters
        ----------
        nearest
            Round to the nearest pixel (for nearest-neighbour sampling).
        """
        with self._lock:
            if nearest not in self._fixed:
                import cv2

                m1, m2 = cv2.convertMaps(
                    self.map_x, self.map_y, cv2.CV_16SC2, nninterpolation=nearest
                )
                m1.setflags(write=False)
                if m2 is None:  # nearest needs no fractional part
                    m2 = np.empty((0, 0), np.uint16)
                m2.setflags(write=False)
                self._fixed[nearest] = (m1, m2)
            return self._fixed[nearest]

    def source_coordinates(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Return the maps in unpadded source coordinates of one eye.

        For an equirect source these are pixel coordinates in the eye image. For
        a cube source they are coordinates in the eye's vertical strip (face k
        occupies rows kN…kN+N−1), the layout an STMap would point into.

        Returns
        -------
        tuple of ndarray
            ``(x, y)`` float32 arrays of shape :attr:`shape`; pixel centres at
            integers.
        """
        if self.source == "equirect":
            return self.map_x, self.map_y
        n = self.source_size[0]
        cell = n + 2 * PAD
        gx, gy = self.map_x / cell, self.map_y / cell
        col, row = np.floor(gx), np.floor(gy)
        slot = (row * 3 + col).astype(np.float32)
        x = self.map_x - col * cell - PAD
        y = self.map_y - row * cell - PAD + slot * n
        return x.astype(np.float32), y.astype(np.float32)

    def _meta(self) -> dict[str, Any]:
        return {
            "version": _FORMAT_VERSION,
            "source": self.source,
            "source_size": list(self.source_size),
            "target": self.target,
            "convention": self.convention,
            "padded_shape": list(self.padded_shape),
            "pad": PAD,
        }

    def to_stmap(self, origin: str = "bottom-left") -> NDArray[np.float32]:
        """The table as a Nuke-style STMap of one eye.

        Parameters
        ----------
        origin
            ``"bottom-left"`` (Nuke's STMap, t = 0 at the bottom) or ``"top-left"``
            (OpenImageIO's ``st_warp`` without ``flip_t``).

        Returns
        -------
        ndarray
            ``(rows, cols, 4)`` float32: R = s, G = t (normalised source position,
            pixel centres at (i + ½)/size), B = 0, A = 1. The source is the eye's
            equirect, or for a cube the eye's vertical strip (faces in slot order).

        Notes
        -----
        An STMap cannot wrap: pixels whose filter reaches across the ±180° seam,
        or past a face edge of a strip, sample the wrong neighbours. panoconv's
        own remap pads the source and has neither problem.
        """
        validate_choice("STMap origin", origin, ("bottom-left", "top-left"))
        x, y = self.source_coordinates()
        if self.source == "equirect":
            height, width = self.source_size
        else:
            width, height = self.source_size[0], 6 * self.source_size[0]
        st = np.zeros(self.shape + (4,), np.float32)
        st[..., 0] = (x + 0.5) / width
        t = (y + 0.5) / height
        st[..., 1] = 1 - t if origin == "bottom-left" else t
        st[..., 3] = 1
        return st

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the table to an ``.npz`` file (uncompressed, loads fast).

        Parameters
        ----------
        path
            Target file; written atomically.
        """
        from .io import atomic_path

        meta = self._meta()
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                arrays = {name: np.asarray(getattr(self, name)) for name in _ARRAY_FIELDS}
                np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RemapTable:
        """Read a table written by :meth:`save`.

        Raises
        ------
        ImageIOError
            If the file is missing or not a panoconv table of this version.
        """
        try:
            with np.load(os.fspath(path), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {k: data[k] for k in _ARRAY_FIELDS}  # zip checks each CRC-32
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
            raise ImageIOError(f"cannot read remap table {os.fspath(path)!r}: {exc}") from exc
        if not isinstance(meta, dict) or meta.get("version") != _FORMAT_VERSION \
                or meta.get("pad") != PAD:
            raise ImageIOError(f"{os.fspath(path)!r} is not a panoconv v{_FORMAT_VERSION} remap table")
        try:
            return _from_arrays(meta, arrays)
        except (KeyError, TypeError, ValueError) as exc:
            raise ImageIOError(f"remap table {os.fspath(path)!r} is damaged: {exc}") from exc


_ARRAY_FIELDS = ("map_x", "map_y", "pad_src", "pad_dst", "patch_dst", "patch_x", "patch_y",
                 "cap_src")
_ARRAY_DTYPES = {"map_x": np.float32, "map_y": np.float32, "patch_x": np.float32,
                 "patch_y": np.float32}


def _from_arrays(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> RemapTable:
    """A table from saved metadata and arrays (memory-mapped arrays stay mapped).

    Raises ValueError if they do not make a consistent table (wrong shapes,
    indices out of range), so that a damaged file never reaches sampling.
    """
    typed = {name: arrays[name].astype(_ARRAY_DTYPES.get(name, np.intp), copy=False)
             for name in _ARRAY_FIELDS}
    table = RemapTable(
        source=meta["source"], source_size=tuple(meta["source_size"]),  # type: ignore[arg-type]
        target=meta["target"], convention=meta["convention"],
        padded_shape=tuple(meta["padded_shape"]),  # type: ignore[arg-type]
        **typed,
    )
    _check_consistent(table)
    return table


def _check_consistent(t: RemapTable) -> None:
    def within(index: np.ndarray, size: int) -> bool:
        return index.size == 0 or (0 <= int(index.min()) and int(index.max()) < size)

    sizes = [*t.source_size, *t.padded_shape]
    if (t.map_x.ndim != 2 or t.map_y.shape != t.map_x.shape or len(sizes) != 4
            or not all(isinstance(n, int) and n > 0 for n in sizes)
            or t.source not in ("equirect", "cube") or t.patch_dst.ndim != 1
            or not t.patch_x.shape == t.patch_y.shape == t.patch_dst.shape
            or t.pad_src.ndim != 1 or t.pad_dst.shape != t.pad_src.shape or t.cap_src.ndim != 2
            or not within(t.patch_dst, t.map_x.size)
            or not within(t.cap_src, t.source_size[0] * t.source_size[1])
            or not within(t.pad_src, t.padded_shape[0] * t.padded_shape[1])
            or not within(t.pad_dst, t.padded_shape[0] * t.padded_shape[1])):
        raise ValueError("the arrays do not make a consistent remap table")


_DISK_MIN_PIXELS = 1 << 20  # smaller tables build about as fast as they load
_DISK_MAX_GROWTH = 64  # a table this many times its source's size is a one-off upscale


def _disk_arrays(table: RemapTable) -> dict[str, np.ndarray]:
    """What the disk cache stores of a table: fields, fixed-point maps, metadata.

    The fixed-point maps are stored although they derive from the float maps:
    deriving them costs more than loading the whole entry. Tables below
    :data:`_DISK_MIN_PIXELS`, or over :data:`_DISK_MAX_GROWTH` times the image
    they sample (an 8 × 4 test input, a 16-pixel strip to a huge equirect),
    are not worth a place in the bounded cache: none is stored for them.
    """
    if not _DISK_MIN_PIXELS <= table.map_x.size <= _DISK_MAX_GROWTH * np.prod(table.padded_shape):
        return {}
    m1, m2 = table.fixed_point_maps()
    arrays = {name: np.asarray(getattr(table, name)) for name in _ARRAY_FIELDS}
    meta = np.frombuffer(json.dumps(table._meta()).encode(), np.uint8)
    return {**arrays, "fixed_m1": m1, "fixed_m2": m2, "meta": meta}


def _table_from_disk(arrays: Mapping[str, np.ndarray]) -> RemapTable:
    """A table from a cache entry (arrays stay mapped); ValueError if inconsistent."""
    table = _from_arrays(json.loads(bytes(arrays["meta"])), dict(arrays))
    m1, m2 = arrays["fixed_m1"], arrays["fixed_m2"]
    if (m1.dtype != np.int16 or m1.shape != table.shape + (2,) or m2.dtype != np.uint16
            or m2.shape != table.shape):
        raise ValueError("fixed-point maps do not match the table")
    table._fixed[False] = (m1, m2)
    return table


def _cached(kind: str, build: Any, *args: object) -> RemapTable:
    """The table ``build(*args)``, through the disk cache (see :mod:`panoconv.cache`)."""
    from . import cache

    if cache.cache_dir() is None:  # no fixed-point maps made for a store that won't be
        return build(*args)  # type: ignore[no-any-return]
    built: list[RemapTable] = []
    loaded: list[RemapTable] = []

    def build_arrays() -> dict[str, np.ndarray]:
        built.append(build(*args))
        return _disk_arrays(built[-1])

    def check(arrays: Mapping[str, np.ndarray]) -> bool:  # raises if inconsistent
        loaded.append(_table_from_disk(arrays))
        return True

    key = {"args": list(args), "format": _FORMAT_VERSION, "pad": PAD}
    cache.fetch(kind, key, build_arrays, check=check)
    return built[-1] if built else loaded[-1]


CAP = 2 * PAD
"""Rows of the eye at each pole that the pole cap holds (plus PAD rows across)."""


def _pole_patch(
    map_x: np.ndarray, map_y: np.ndarray, height: int, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(patch_dst, patch_x, patch_y, cap_src) for an equirect-source table.

    The cap stacks padded rows −PAD … CAP−1 over rows H−CAP … H+PAD−1, each
    PAD columns wider on both sides; a cap pixel beyond the eye is the eye pixel
    the equirect formula reaches across the seam or the pole.
    """
    p, cap = PAD, CAP
    if height <= 2 * cap:  # a tiny eye: the cap is the whole eye, padded
        patch_dst = np.arange(map_y.size)
        py = map_y.ravel() + p
        rows = np.arange(-p, height + p)
    else:
        near = (map_y < p) | (map_y > height - 1 - p)
        patch_dst = np.flatnonzero(near)
        py = map_y.ravel()[patch_dst]
        bottom = py > height - 1 - p
        # Top texels index cap rows from −PAD; bottom ones from H−CAP, after the top.
        py = np.where(bottom, py - (height - cap) + (p + cap), py + p)
        rows = np.concatenate([np.arange(-p, cap), np.arange(height - cap, height + p)])
    px = map_x.ravel()[patch_dst] + p
    cols = np.arange(-p, width + p)
    r, c = np.meshgrid(rows, cols, indexing="ij")
    # The equirect formula beyond its range crosses the seam and the poles.
    direction = geometry.equirect_pixel_to_direction(c, r, width, height)
    sc, sr = geometry.lonlat_to_pixel(*geometry.direction_to_lonlat(direction), width, height)
    sc = np.clip(np.rint(sc), 0, width - 1).astype(np.intp)
    sr = np.clip(np.rint(sr), 0, height - 1).astype(np.intp)
    return patch_dst.astype(np.intp), px.astype(np.float32), py.astype(np.float32), sr * width + sc


def _atlas_origin(slot: np.ndarray | int, face_size: int) -> tuple[Any, Any]:
    """(row, col) of a face's first interior texel in the 3 × 2 atlas."""
    cell = face_size + 2 * PAD
    rows = np.array([0, 0, 0, 1, 1, 1], np.float32) * cell + PAD
    cols = np.array([0, 1, 2, 0, 1, 2], np.float32) * cell + PAD
    if np.ndim(slot) == 0:
        return int(rows[int(slot)]), int(cols[int(slot)])
    return np.take(rows, slot), np.take(cols, slot)


def _cube_padding(face_size: int, convention: str) -> tuple[np.ndarray, np.ndarray]:
    """Flat (src, dst) indices filling each atlas face's padding from neighbours."""
    n, p = face_size, PAD
    atlas_cols = 3 * (n + 2 * p)
    idx = np.arange(-p, n + p)
    j, i = np.meshgrid(idx, idx, indexing="ij")
    outside = (i < 0) | (i >= n) | (j < 0) | (j >= n)
    i, j = i[outside], j[outside]
    src, dst = [], []
    for slot in range(6):
        u = 2.0 * (i + 0.5) / n - 1.0
        v = 2.0 * (j + 0.5) / n - 1.0
        direction = geometry.cube_uv_to_direction(slot, u, v, convention, fold=True)
        s2, u2, v2 = geometry.direction_to_cube_uv(direction, convention)
        c2, r2 = geometry.cube_uv_to_pixel(u2, v2, n)
        c2 = np.clip(np.rint(c2), 0, n - 1).astype(np.intp)
        r2 = np.clip(np.rint(r2), 0, n - 1).astype(np.intp)
        orow, ocol = _atlas_origin(s2, n)
        src.append((orow.astype(np.intp) + r2) * atlas_cols + ocol.astype(np.intp) + c2)
        drow, dcol = _atlas_origin(slot, n)
        dst.append((drow + j) * atlas_cols + dcol + i)
    return np.concatenate(src), np.concatenate(dst)


@functools.lru_cache(maxsize=4)
def equirect_to_cube_table(
    eye_width: int,
    eye_height: int,
    face_size: int,
    layout: str = "strip",
    convention: str = "gearvr",
) -> RemapTable:
    """Build, or fetch from the process or disk cache, an equirect → cube table.

    Parameters
    ----------
    eye_width, eye_height
        Size of one equirect eye, pixels (2:1).
    face_size
        Output face edge ``N``, pixels.
    layout
        ``"strip"`` (also used for ``"faces"``) or ``"hstrip"``.
    convention
        One of :data:`~panoconv.geometry.CUBE_CONVENTIONS`.

    Returns
    -------
    RemapTable
        Output of one eye: ``(6N, N)`` for strip, ``(N, 6N)`` for hstrip. The
        same object for the same arguments within a process; on disk across
        processes (see :mod:`panoconv.cache`).
    """
    if layout == "faces":
        layout = "strip"
    check_positive_int("face_size", face_size)
    check_positive_int("eye_width", eye_width)
    check_positive_int("eye_height", eye_height)
    validate_choice("cube layout", layout, ("strip", "hstrip"))
    validate_choice("cube convention", convention, tuple(geometry.CUBE_CONVENTIONS))
    return _cached("e2c", _build_equirect_to_cube, int(eye_width), int(eye_height),
                   int(face_size), layout, convention)


def _build_equirect_to_cube(eye_width: int, eye_height: int, face_size: int, layout: str,
                            convention: str) -> RemapTable:
    """Compute an equirect → cube table (see :func:`equirect_to_cube_table`)."""
    n, w, h = face_size, eye_width, eye_height
    if max(w, h) >= _CV_LIMIT:
        raise OptionError(f"equirect eyes up to {_CV_LIMIT - 1} pixels wide are supported, "
                          f"got {w}")
    shape = (6 * n, n) if layout == "strip" else (n, 6 * n)
    map_x = np.empty(shape, np.float32)
    map_y = np.empty(shape, np.float32)
    centres = (np.arange(n, dtype=np.float32) + 0.5) * np.float32(2.0 / n) - np.float32(1.0)
    u, v = centres[None, :], centres[:, None]  # broadcast: side faces' lon is 1-D
    for slot, (rows, cols) in enumerate(cube_face_slices(n, layout)):
        xyz = geometry._cube_uv_to_xyz(slot, u, v, convention)
        col, row = geometry.lonlat_to_pixel(*geometry._xyz_to_lonlat(*xyz), w, h)
        map_x[rows, cols] = col
        map_y[rows, cols] = row
    patch_dst, patch_x, patch_y, cap_src = _pole_patch(map_x, map_y, h, w)
    empty = np.zeros(0, np.intp)
    return RemapTable(
        map_x=map_x,
        map_y=map_y,
        source="equirect",
        source_size=(h, w),
        target=layout,
        convention=convention,
        padded_shape=(h, w),
        pad_src=empty,
        pad_dst=empty.copy(),
        patch_dst=patch_dst,
        patch_x=patch_x,
        patch_y=patch_y,
        cap_src=cap_src,
    )


@functools.lru_cache(maxsize=4)
def cube_to_equirect_table(
    face_size: int, eye_width: int, eye_height: int, convention: str = "gearvr"
) -> RemapTable:
    """Build, or fetch from the process or disk cache, a cube → equirect table.

    Parameters
    ----------
    face_size
        Source face edge ``N``, pixels.
    eye_width, eye_height
        Size of one output equirect eye, pixels.
    convention
        One of :data:`~panoconv.geometry.CUBE_CONVENTIONS`.

    Returns
    -------
    RemapTable
        Output of one eye, ``(eye_height, eye_width)``; the maps index the
        padded 3 × 2 face atlas.
    """
    check_positive_int("face_size", face_size)
    check_positive_int("eye_width", eye_width)
    check_positive_int("eye_height", eye_height)
    validate_choice("cube convention", convention, tuple(geometry.CUBE_CONVENTIONS))
    return _cached("c2e", _build_cube_to_equirect, int(face_size), int(eye_width),
                   int(eye_height), convention)


def _build_cube_to_equirect(face_size: int, eye_width: int, eye_height: int,
                            convention: str) -> RemapTable:
    """Compute a cube → equirect table (see :func:`cube_to_equirect_table`)."""
    n, w, h = face_size, eye_width, eye_height
    cell = n + 2 * PAD
    if 3 * cell >= _CV_LIMIT:
        raise OptionError(f"cube faces up to {(_CV_LIMIT - 1) // 3 - 2 * PAD} pixels are supported, got {n}")
    map_x = np.empty((h, w), np.float32)
    map_y = np.empty((h, w), np.float32)
    lon, _ = geometry.pixel_to_lonlat(np.arange(w, dtype=np.float32), np.float32(0), w, h)
    band = max(1, (1 << 21) // w)  # bound the temporaries to ~2 M directions
    for r0 in range(0, h, band):
        rows = np.arange(r0, min(h, r0 + band), dtype=np.float32)
        _, lat = geometry.pixel_to_lonlat(np.float32(0), rows, w, h)
        xyz = geometry._lonlat_to_xyz(lon[None, :], lat[:, None])  # y is (rows, 1)
        slot, u, v = geometry._xyz_to_cube_uv(*xyz, convention)
        col, row = geometry.cube_uv_to_pixel(u, v, n)
        orow, ocol = _atlas_origin(slot, n)
        map_x[r0 : r0 + len(rows)] = col + ocol
        map_y[r0 : r0 + len(rows)] = row + orow
    pad_src, pad_dst = _cube_padding(n, convention)
    return RemapTable(
        map_x=map_x,
        map_y=map_y,
        source="cube",
        source_size=(n, n),
        target="equirect",
        convention=convention,
        padded_shape=(2 * cell, 3 * cell),
        pad_src=pad_src,
        pad_dst=pad_dst,
    )
