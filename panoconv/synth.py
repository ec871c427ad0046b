"""Synthetic panoramas with known ground truth: an analytic ray-traced room and
an orientation probe, rendered through the ODS rays of :mod:`panoconv.ods`.

The room: a box with checkered, differently coloured walls, each labelled with
its direction (FRONT, RIGHT, BACK, LEFT, UP, DOWN) so that it reads correctly
from inside; a sphere of its own colour at a known distance in each of the six
directions; and an emissive lamp well above 1.0 (HDR). Shading is a point light
at the lamp plus ambient, no shadows: smooth gradients and sharp edges both.

Every pixel averages a deterministic stratified S×S grid of rays, rows are
rendered in bands (bounded memory, both cores), and the same arguments give the
same bytes.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ._typing import FloatArray
from .errors import OptionError
from .ods import POLE_MERGES, RayLayout, ods_rays

__all__ = ["Room", "Sphere", "render", "render_probe", "render_rays", "trace"]

# View frames of the six directions, as seen by a viewer standing in the room:
# (forward, right, down) world axes. Looking up you have pitched back from the
# front (the image's top points backward); looking down, forward.
VIEW_FRAMES: dict[str, tuple[tuple[int, int, int], ...]] = {
    "FRONT": ((0, 0, -1), (1, 0, 0), (0, -1, 0)),
    "RIGHT": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "BACK": ((0, 0, 1), (-1, 0, 0), (0, -1, 0)),
    "LEFT": ((-1, 0, 0), (0, 0, -1), (0, -1, 0)),
    "UP": ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
    "DOWN": ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
}


@dataclass(frozen=True)
class Sphere:
    """A sphere: centre (m), radius (m), linear RGB albedo, or emission if emissive."""

    centre: tuple[float, float, float]
    radius: float
    colour: tuple[float, float, float]
    emissive: bool = False


def _default_spheres() -> tuple[Sphere, ...]:
    return (
        Sphere((0.0, 0.0, -1.5), 0.20, (0.90, 0.45, 0.05)),  # front, orange
        Sphere((1.2, 0.0, 0.0), 0.15, (0.05, 0.75, 0.80)),  # right, cyan
        Sphere((0.0, 0.0, 1.8), 0.25, (0.80, 0.10, 0.70)),  # back, magenta
        Sphere((-1.0, 0.0, 0.0), 0.12, (0.45, 0.85, 0.10)),  # left, lime
        Sphere((0.0, 0.9, 0.0), 0.15, (0.95, 0.95, 0.95)),  # up, white
        Sphere((0.0, -1.1, 0.0), 0.20, (0.35, 0.15, 0.75)),  # down, purple
        Sphere((1.0, 0.9, -2.2), 0.15, (25.0, 22.0, 17.0), emissive=True),  # lamp
    )


@dataclass(frozen=True)
class Room:
    """The analytic scene. Distances in metres, the viewer at the origin.

    Attributes
    ----------
    bounds
        ``((x0, x1), (y0, y1), (z0, z1))`` of the box; the floor is 1.6 m below
        the eyes, the front wall 3 m ahead.
    spheres
        Objects in the room; the last emissive one is also the point light.
    checker
        Checker square size, metres.
    walls
        Set False for black walls (isolated objects, as the disparity tests use).
    """

    bounds: tuple[tuple[float, float], ...] = ((-2.0, 2.2), (-1.6, 1.2), (-3.0, 2.5))
    spheres: tuple[Sphere, ...] = field(default_factory=_default_spheres)
    checker: float = 0.5
    walls: bool = True
    ambient: float = 0.25
    light_power: float = 1.6


# Wall base colours (linear) by label, and the world axis/sign each wall closes.
_WALLS = {
    "RIGHT": (0, 1, (0.20, 0.55, 0.20)),
    "LEFT": (0, 0, (0.70, 0.65, 0.15)),
    "UP": (1, 1, (0.60, 0.60, 0.60)),
    "DOWN": (1, 0, (0.45, 0.30, 0.20)),
    "BACK": (2, 1, (0.15, 0.25, 0.65)),
    "FRONT": (2, 0, (0.65, 0.18, 0.15)),
}


@functools.lru_cache(maxsize=32)
def _label_mask(text: str) -> np.ndarray:
    """A float mask of ``text`` (1 = ink), as an unmirrored image, rows downward."""
    import cv2

    font, scale, thick = cv2.FONT_HERSHEY_SIMPLEX, 4.0, 12
    (w, h), base = cv2.getTextSize(text, font, scale, thick)
    pad = 16
    canvas = np.zeros((h + base + 2 * pad, w + 2 * pad), np.uint8)
    cv2.putText(canvas, text, (pad, pad + h), font, scale, 255, thick, cv2.LINE_AA)
    mask = canvas.astype(np.float32) / 255
    mask.setflags(write=False)
    return mask


def _sample_mask(mask: np.ndarray, a: FloatArray, b: FloatArray, width: float) -> FloatArray:
    """Mask value at view coordinates (a right, b down), the label ``width`` wide, centred."""
    mh, mw = mask.shape
    height = width * mh / mw
    col = ((a / width) + 0.5) * mw
    row = ((b / height) + 0.5) * mh
    inside = (col >= 0) & (col < mw) & (row >= 0) & (row < mh)
    ci = np.clip(col.astype(np.intp), 0, mw - 1)
    ri = np.clip(row.astype(np.intp), 0, mh - 1)
    return np.where(inside, mask[ri, ci], 0.0)


def trace(room: Room, origin: FloatArray, direction: FloatArray) -> FloatArray:
    """Radiance along rays through the room.

    Parameters
    ----------
    room
        The scene.
    origin, direction
        ``(M, 3)`` ray origins (inside the box) and unit directions.

    Returns
    -------
    ndarray
        ``(M, 3)`` float32 scene-linear RGB; the lamp is ≥ 17, walls and objects
        roughly 0.05–1.
    """
    o = np.asarray(origin, np.float32)
    d = np.asarray(direction, np.float32)
    m = o.shape[0]
    big = np.float32(1e30)
    # Exit distance through the box, and which wall.
    t_axes = np.empty((m, 3), np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (lo, hi) in enumerate(room.bounds):
            bound = np.where(d[:, axis] > 0, np.float32(hi), np.float32(lo))
            t_axes[:, axis] = np.where(d[:, axis] != 0, (bound - o[:, axis]) / d[:, axis], big)
    wall_axis = np.argmin(t_axes, axis=1)
    t_best = t_axes[np.arange(m), wall_axis]
    hit_obj = np.full(m, -1, np.int16)
    for k, sphere in enumerate(room.spheres):
        oc = o - np.asarray(sphere.centre, np.float32)
        b = np.einsum("ij,ij->i", oc, d)
        c = np.einsum("ij,ij->i", oc, oc) - np.float32(sphere.radius**2)
        disc = b * b - c
        ok = disc >= 0
        t = -b - np.sqrt(np.where(ok, disc, 0))
        closer = ok & (t > 0) & (t < t_best)
        t_best = np.where(closer, t, t_best)
        hit_obj[closer] = k
    p = o + d * t_best[:, None]
    out = np.zeros((m, 3), np.float32)
    lamp = next((s for s in reversed(room.spheres) if s.emissive), None)

    def shade(albedo: np.ndarray, normal: np.ndarray, where: np.ndarray) -> np.ndarray:
        light = np.full(where.sum(), room.ambient, np.float32)
        if lamp is not None:
            to = np.asarray(lamp.centre, np.float32) - p[where]
            dist2 = np.einsum("ij,ij->i", to, to)
            cos = np.einsum("ij,ij->i", to, normal) / np.sqrt(dist2)
            light += room.light_power * np.clip(cos, 0, None) / dist2
        return albedo * light[:, None]

    on_wall = hit_obj < 0
    if room.walls and on_wall.any():
        axis = wall_axis[on_wall]
        upper = d[on_wall, axis] > 0
        q = p[on_wall]
        for label, (w_axis, w_upper, base) in _WALLS.items():
            sel = (axis == w_axis) & (upper == bool(w_upper))
            if not sel.any():
                continue
            pts = q[sel]
            forward, right, down = (np.asarray(v, np.float32) for v in VIEW_FRAMES[label])
            a, bb = pts @ right, pts @ down
            cell = np.floor(a / room.checker) + np.floor(bb / room.checker)
            dark = (cell.astype(np.int64) % 2 == 1)[:, None]
            albedo = np.where(dark, np.asarray(base, np.float32) * 0.45, np.asarray(base))
            ink = _sample_mask(_label_mask(label), a, bb, 2.4)[:, None]
            albedo = albedo * (1 - 0.85 * ink) + 0.9 * ink * np.float32(0.02)
            normal = np.broadcast_to(-forward, pts.shape)
            idx = np.flatnonzero(on_wall)[sel]
            mask = np.zeros(m, bool)
            mask[idx] = True
            out[idx] = shade(albedo.astype(np.float32), normal, mask)
    for k, sphere in enumerate(room.spheres):
        sel = hit_obj == k
        if not sel.any():
            continue
        colour = np.asarray(sphere.colour, np.float32)
        if sphere.emissive:
            out[sel] = colour
        else:
            normal = (p[sel] - np.asarray(sphere.centre, np.float32)) / np.float32(sphere.radius)
            out[sel] = shade(np.broadcast_to(colour, normal.shape), normal, sel)
    return out


def _probe_radiance(direction: FloatArray, eye_sign: FloatArray) -> FloatArray:
    """Orientation probe: per direction, a coloured region with its name and eye."""
    d = np.asarray(direction, np.float64)
    out = np.zeros(d.shape[:-1] + (3,), np.float32)
    major = np.argmax(np.abs(d), axis=-1)
    colours = {"FRONT": (0.8, 0.2, 0.15), "RIGHT": (0.15, 0.6, 0.2), "BACK": (0.15, 0.25, 0.8),
               "LEFT": (0.75, 0.7, 0.1), "UP": (0.7, 0.7, 0.7), "DOWN": (0.5, 0.3, 0.2)}
    for label, (forward, right, down) in VIEW_FRAMES.items():
        f = np.asarray(forward, np.float64)
        axis = int(np.flatnonzero(f)[0])
        sel = (major == axis) & (np.sign(d[..., axis]) == f[axis])
        if not sel.any():
            continue
        v = d[sel] / (d[sel] @ f)[:, None]  # onto the plane one unit ahead
        a, b = v @ np.asarray(right, float), v @ np.asarray(down, float)
        grid = ((np.abs(a * 4 - np.rint(a * 4)) < 0.02) | (np.abs(b * 4 - np.rint(b * 4)) < 0.02))
        base = np.asarray(colours[label], np.float32)
        rgb = np.where(grid[:, None], base * 0.5, base)
        ink = _sample_mask(_label_mask(label), a, b + 0.25, 1.5)
        signs = eye_sign[sel]
        for sign, letter in ((-1.0, "L"), (1.0, "R")):
            eye_ink = _sample_mask(_label_mask(letter), a, b - 0.45, 0.35)
            ink = np.where(signs == sign, np.maximum(ink, eye_ink), ink)
        out[sel] = rgb * (1 - ink[:, None]) + ink[:, None] * 0.95
    return out


def _stratified(samples: int) -> np.ndarray:
    return (np.arange(samples, dtype=np.float64) + 0.5) / samples - 0.5


def render_rays(
    layout: RayLayout,
    radiance: object,
    *,
    samples: int = 4,
    band_rows: int = 16,
    threads: int = 2,
    rays: object = None,
    **ray_options: object,
) -> np.ndarray:
    """Render a layout with a radiance function of rays, supersampled and banded.

    Parameters
    ----------
    layout
        Pixel grid and eyes.
    radiance
        ``radiance(origin (M, 3), direction (M, 3), eye_sign (M,)) -> (M, 3)``.
    samples
        ``S``: each pixel averages an S×S stratified grid (deterministic).
    band_rows
        Rows per band (bounds memory to ~``band_rows·W·S²`` rays at a time).
    threads
        Bands rendered at once.
    rays
        ``rays(direction (…, 3), eye_sign (…)) -> (origin, direction)``; default
        :func:`~panoconv.ods.ods_rays` with ``ray_options`` (ipd, pole_merge,
        convergence …). Tests pass other camera models here.

    Returns
    -------
    ndarray
        ``layout.shape + (3,)`` float32.
    """
    if int(samples) != samples or samples <= 0:
        raise OptionError(f"samples must be a positive integer, got {samples}")
    h, w = layout.shape
    offs = _stratified(int(samples))
    out = np.empty((h, w, 3), np.float32)

    def band(r0: int) -> None:
        r1 = min(h, r0 + band_rows)
        rows = np.arange(r0, r1, dtype=np.float64)[:, None, None, None] + offs[None, None, :, None]
        cols = np.arange(w, dtype=np.float64)[None, :, None, None] + offs[None, None, None, :]
        rows, cols = np.broadcast_arrays(rows, cols)
        direction, sign = layout.directions(rows, cols)
        if rays is None:
            origin, direction = ods_rays(direction, sign, **ray_options)  # type: ignore[arg-type]
        else:
            origin, direction = rays(direction, sign)  # type: ignore[operator]
        rgb = radiance(origin.reshape(-1, 3), direction.reshape(-1, 3), sign.reshape(-1))  # type: ignore[operator]
        out[r0:r1] = rgb.reshape(r1 - r0, w, -1, 3).mean(axis=2)

    with ThreadPoolExecutor(max(1, int(threads))) as pool:
        list(pool.map(band, range(0, h, band_rows)))
    return out


def render(
    layout: RayLayout,
    *,
    room: Room | None = None,
    samples: int = 4,
    ipd: float = 0.064,
    pole_merge: str = "none",
    merge_angles_deg: Sequence[float] = (60.0, 75.0),
    convergence: float | None = None,
    threads: int = 2,
) -> np.ndarray:
    """Render the room through ODS rays in any layout.

    Parameters
    ----------
    layout
        Pixel grid and eyes (see :class:`~panoconv.ods.RayLayout`).
    room
        Scene; default :class:`Room`.
    samples
        Stratified S×S supersampling per pixel.
    ipd, pole_merge, merge_angles_deg, convergence
        ODS ray options (see :func:`~panoconv.ods.ods_rays`).

    Returns
    -------
    ndarray
        ``layout.shape + (3,)`` float32, scene-linear.
    """
    if pole_merge not in POLE_MERGES:
        raise OptionError(f"unknown pole merge {pole_merge!r}; expected one of: {', '.join(POLE_MERGES)}")
    scene = room or Room()
    return render_rays(
        layout, lambda o, d, s: trace(scene, o, d), samples=samples, threads=threads,
        ipd=ipd, pole_merge=pole_merge, merge_angles_deg=tuple(merge_angles_deg),
        convergence=convergence,
    )


def render_probe(layout: RayLayout, *, samples: int = 4, threads: int = 2) -> np.ndarray:
    """Render the orientation probe: readable FRONT/RIGHT/BACK/LEFT/UP/DOWN and L/R.

    Returns
    -------
    ndarray
        ``layout.shape + (3,)`` float32 in 0..1.
    """
    return render_rays(layout, lambda o, d, s: _probe_radiance(d, s), samples=samples,
                       threads=threads, ipd=0.0)
