"""Omni-directional stereo (ODS) rays for every panoconv layout.

An ODS ray is a function of its direction alone (``docs/ods.md``
§3): for a unit direction ``d`` with latitude ``φ`` and eye sign ``s`` (−1 left,
+1 right, 0 centre),

.. math::

    o(d) = s · (ipd / 2) · f(φ) · \\mathrm{normalize}(d × up),\\qquad up = (0, 1, 0)

so the eyes sit on a horizontal circle of diameter ``ipd``, tangent to the ray
(Google's "Rendering Omni-directional Stereo Content"). ``f`` is the pole merge:

* ``none``: f = 1 (Google);
* ``cos``: f = cos φ (the Houdini lens-shader correction, Arnold's default);
* ``blender``: f = cos((|φ| − from)/(to − from) · π/2) between the angles,
  1 below ``from``, 0 beyond ``to`` (Cycles, default 60°/75°).

An optional convergence distance ``c`` toes the rays in as Cycles' off-axis
mode does: ``d ← normalize(c·d − o)``, zero parallax at ``c``. Directions come
from :mod:`panoconv.geometry` and :mod:`panoconv.layouts`, so the rays of a
layout are exactly the directions its pixels sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry
from ._typing import FloatArray
from .errors import OptionError, validate_choice
from .layouts import (
    STEREO_PACKINGS,
    cube_eye_slices,
    equirect_eye_slices,
)

__all__ = [
    "EYES",
    "POLE_MERGES",
    "SYNTH_LAYOUTS",
    "RayLayout",
    "houdini_lens_rays",
    "merge_factor",
    "ods_rays",
]

EYES: tuple[str, ...] = ("left", "right", "centre")
POLE_MERGES: tuple[str, ...] = ("none", "cos", "blender")
SYNTH_LAYOUTS: tuple[str, ...] = ("mono",) + STEREO_PACKINGS + ("strip", "hstrip", "faces")
_EYE_SIGN = {"left": -1.0, "right": 1.0, "centre": 0.0, "mono": 0.0}


def merge_factor(
    lat: FloatArray, pole_merge: str = "none", merge_from_deg: float = 60.0,
    merge_to_deg: float = 75.0,
) -> FloatArray:
    """Scale of the eye offset at latitude ``lat`` for a pole-merge mode.

    Parameters
    ----------
    lat
        Latitude, radians, any shape.
    pole_merge
        ``"none"``, ``"cos"`` or ``"blender"``.
    merge_from_deg, merge_to_deg
        Blender's angles from the horizon, degrees (``0 ≤ from < to ≤ 90``).

    Returns
    -------
    ndarray
        f(φ) in [0, 1], the shape of ``lat``.
    """
    validate_choice("pole merge", pole_merge, POLE_MERGES)
    lat = np.asarray(lat)
    if pole_merge == "none":
        return np.ones_like(lat)
    if pole_merge == "cos":
        return np.cos(lat)
    lo, hi = np.radians(merge_from_deg), np.radians(merge_to_deg)
    if not 0 <= lo < hi <= np.pi / 2:
        raise OptionError(f"merge angles must satisfy 0 ≤ from < to ≤ 90, got {merge_from_deg}, {merge_to_deg}")
    alt = np.abs(lat)
    t = np.clip((alt - lo) / (hi - lo), 0.0, 1.0)
    return np.where(alt > hi, 0.0, np.cos(t * np.pi / 2)).astype(lat.dtype, copy=False)


def ods_rays(
    direction: FloatArray,
    eye: str | FloatArray,
    *,
    ipd: float = 0.064,
    pole_merge: str = "none",
    merge_angles_deg: tuple[float, float] = (60.0, 75.0),
    convergence: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """ODS ray origins (and directions) for view directions.

    Parameters
    ----------
    direction
        ``(..., 3)`` world directions (need not be normalised).
    eye
        ``"left"``, ``"right"``, ``"centre"``, or an array of signs (−1, 0, +1)
        broadcasting with ``direction[..., 0]``.
    ipd
        Eye separation, scene units (metres in the built-in scene).
    pole_merge
        ``"none"``, ``"cos"`` or ``"blender"``; see the module notes.
    merge_angles_deg
        ``(from, to)`` for the ``blender`` merge, degrees from the horizon.
    convergence
        Distance of zero parallax (toe-in), or None for parallel rays.

    Returns
    -------
    tuple of ndarray
        ``(origin, direction)``, both ``(..., 3)`` float; directions unit length.
        At the exact poles ``d × up`` vanishes and the origin is 0.
    """
    if isinstance(eye, str):
        validate_choice("eye", eye, EYES)
    d = np.asarray(direction, dtype=np.result_type(direction, np.float32))
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    sign = np.asarray(_EYE_SIGN[eye] if isinstance(eye, str) else eye, d.dtype)
    if ipd < 0:
        raise OptionError(f"ipd must be ≥ 0, got {ipd}")
    _, lat = geometry.direction_to_lonlat(d)
    scale = sign * (ipd / 2) * merge_factor(lat, pole_merge, *merge_angles_deg)
    # d × up with up = +Y is (−dz, 0, dx); its length is cos φ.
    side = np.stack([-d[..., 2], np.zeros_like(d[..., 0]), d[..., 0]], axis=-1)
    norm = np.linalg.norm(side, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        side = np.where(norm > 0, side / norm, 0.0)
    origin = (scale[..., None] * side).astype(d.dtype, copy=False)
    if convergence is not None:
        if convergence <= 0:
            raise OptionError(f"convergence distance must be > 0, got {convergence}")
        d = convergence * d - origin
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return origin, d


def houdini_lens_rays(
    x: FloatArray, y: FloatArray, ipd: float
) -> tuple[FloatArray, FloatArray]:
    """The corrected Mantra CVEX ODS lens shader, verbatim.

    For screen ``x, y ∈ [−1, 1]``: ``xa = −πx``, ``ya = πy/2``,
    ``I = (cos xa·cos ya, sin ya, sin xa·cos ya)``,
    ``P = ipd·(sin xa, 0, −cos xa)·cos ya``.

    Its frame relates to ours as CONVENTIONS.md §9 states: the same world axes,
    the raster mirrored (``λ = π/2 − πx``, ``φ = πy/2``), ``ipd`` half the eye
    separation, and a positive ``ipd`` giving our *left* eye with the ``cos``
    merge.

    Returns
    -------
    tuple of ndarray
        ``(P, I)``, each ``(..., 3)``.
    """
    xa = -np.pi * np.asarray(x, dtype=np.float64)
    ya = np.pi * np.asarray(y, dtype=np.float64) / 2
    cos_ya = np.cos(ya)
    direction = np.stack(np.broadcast_arrays(np.cos(xa) * cos_ya, np.sin(ya),
                                             np.sin(xa) * cos_ya), axis=-1)
    origin = np.stack(np.broadcast_arrays(ipd * np.sin(xa) * cos_ya, np.zeros_like(xa),
                                          -ipd * np.cos(xa) * cos_ya), axis=-1)
    return origin, direction


@dataclass(frozen=True)
class RayLayout:
    """The pixel grid of a layout, for rendering: directions and eyes of pixels.

    Parameters
    ----------
    layout
        ``"mono"``, ``"tb"``, ``"bt"``, ``"lr"``, ``"rl"`` (equirect), or
        ``"strip"``, ``"hstrip"``, ``"faces"`` (cube; faces render as a strip).
    size
        Equirect width of one eye, or cube face size, pixels.
    stereo
        For cube layouts: twelve faces, right eye first.
    convention
        Cube convention.
    eye
        Eye of mono layouts: ``"left"``, ``"right"`` or ``"centre"``.
    """

    layout: str
    size: int
    stereo: bool = True
    convention: str = "gearvr"
    eye: str = "centre"

    def __post_init__(self) -> None:
        validate_choice("layout", self.layout, SYNTH_LAYOUTS)
        validate_choice("eye", self.eye, EYES)
        validate_choice("cube convention", self.convention, tuple(geometry.CUBE_CONVENTIONS))
        if int(self.size) != self.size or self.size <= 0:
            raise OptionError(f"size must be a positive integer, got {self.size}")
        if self.is_equirect and self.size % 2:
            raise OptionError(f"equirect width must be even, got {self.size}")

    @property
    def is_equirect(self) -> bool:
        """True for the equirect layouts."""
        return self.layout in ("mono",) + STEREO_PACKINGS

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the rendered image (faces: their strip)."""
        n = self.size
        if self.layout == "mono":
            return (n // 2, n)
        if self.layout in ("tb", "bt"):
            return (n, n)
        if self.layout in ("lr", "rl"):
            return (n // 2, 2 * n)
        eyes = 2 if self.stereo else 1
        return (6 * n * eyes, n) if self.layout in ("strip", "faces") else (n, 6 * n * eyes)

    def _regions(self) -> dict[str, tuple[slice, slice]]:
        h, w = self.shape
        if self.layout == "mono":
            return {self.eye: (slice(0, h), slice(0, w))}
        if self.is_equirect:
            return equirect_eye_slices(h, w, self.layout)
        layout = "hstrip" if self.layout == "hstrip" else "strip"
        blocks = cube_eye_slices(self.size, layout, self.stereo)
        return {(self.eye if k == "mono" else k): v for k, v in blocks.items()}

    def directions(self, rows: FloatArray, cols: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Directions and eye signs at continuous pixel coordinates of the image.

        Parameters
        ----------
        rows, cols
            Pixel coordinates (centres at integers), broadcast together.

        Returns
        -------
        tuple of ndarray
            ``(direction (..., 3), eye_sign (...))``; sign −1 left, +1 right, 0 centre.
        """
        rows, cols = np.broadcast_arrays(np.asarray(rows, np.float64),
                                         np.asarray(cols, np.float64))
        out = np.zeros(rows.shape + (3,), np.float64)
        sign = np.zeros(rows.shape, np.float64)
        n = self.size
        for eye, (rs, cs) in self._regions().items():
            inside = ((rows >= rs.start - 0.5) & (rows < rs.stop - 0.5)
                      & (cols >= cs.start - 0.5) & (cols < cs.stop - 0.5))
            if not inside.any():
                continue
            r, c = rows[inside] - rs.start, cols[inside] - cs.start
            if self.is_equirect:
                eh, ew = rs.stop - rs.start, cs.stop - cs.start
                out[inside] = geometry.equirect_pixel_to_direction(c, r, ew, eh)
            else:
                along = r if self.layout != "hstrip" else c
                across = c if self.layout != "hstrip" else r
                slot = np.clip(np.floor((along + 0.5) / n), 0, 5).astype(np.intp)
                local = along - slot * n
                i, j = (across, local) if self.layout != "hstrip" else (local, across)
                out[inside] = geometry.cube_pixel_to_direction(slot, i, j, n, self.convention)
            sign[inside] = _EYE_SIGN[eye]
        return out, sign

    def rays(
        self,
        rows: FloatArray,
        cols: FloatArray,
        *,
        ipd: float = 0.064,
        pole_merge: str = "none",
        merge_angles_deg: tuple[float, float] = (60.0, 75.0),
        convergence: float | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """ODS ``(origin, direction)`` arrays at continuous pixel coordinates.

        See :func:`ods_rays` for the keyword arguments.
        """
        direction, sign = self.directions(rows, cols)
        return ods_rays(direction, sign, ipd=ipd, pole_merge=pole_merge,
                        merge_angles_deg=merge_angles_deg, convergence=convergence)

    def pixel_rays(self, **kwargs: object) -> tuple[FloatArray, FloatArray]:
        """ODS rays through every pixel centre: ``(H, W, 3)`` origins and directions."""
        h, w = self.shape
        rows, cols = np.mgrid[0:h, 0:w]
        return self.rays(rows, cols, **kwargs)  # type: ignore[arg-type]

