"""Tests of panoconv.synth and the synthetic fixtures: the check of the whole project."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import panoconv
from panoconv.metrics import psnr, ws_psnr_cube, ws_psnr_equirect
from panoconv.ods import RayLayout
from panoconv.synth import VIEW_FRAMES, Room, _label_mask, render, render_probe, trace

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


class TestTrace:
    def test_known_hits(self) -> None:
        room = Room()
        o = np.zeros((3, 3), np.float32)
        d = np.array([[0, 0, -1], [0, 0, 1], [1, 0, 0]], np.float32)
        rgb = trace(room, o, d)
        # Forward hits the orange sphere (r ≥ g > b), back the magenta one.
        assert rgb[0, 0] > rgb[0, 1] > rgb[0, 2]
        assert rgb[1, 0] > rgb[1, 1] and rgb[1, 2] > rgb[1, 1]
        lamp = room.spheres[-1]
        to_lamp = np.asarray(lamp.centre, np.float32)
        hit = trace(room, np.zeros((1, 3), np.float32), (to_lamp / np.linalg.norm(to_lamp))[None])
        assert np.allclose(hit, lamp.colour)  # HDR emission, well above 1

    def test_walls_off_is_black(self) -> None:
        d = np.array([[0.3, 0.5, -0.8]], np.float32)
        d /= np.linalg.norm(d)
        assert (trace(Room(spheres=(), walls=False), np.zeros((1, 3), np.float32), d) == 0).all()

    def test_every_wall_lit_and_finite(self) -> None:
        d = np.array([[1, 0.1, 0.2], [-1, 0.1, 0.2], [0.1, 1, 0.2], [0.1, -1, 0.3],
                      [0.2, 0.1, 1], [0.3, 0.2, -1]], np.float32)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        rgb = trace(Room(spheres=Room().spheres[-1:]), np.zeros((6, 3), np.float32), d)
        assert np.isfinite(rgb).all() and (rgb > 0.01).all() and (rgb < 2).all()


class TestRender:
    def test_deterministic_and_band_independent(self) -> None:
        grid = RayLayout("tb", 64)
        a = render(grid, samples=2)
        b = render(grid, samples=2, threads=1)
        from panoconv.synth import render_rays, trace as tr

        c = render_rays(grid, lambda o, d, s: tr(Room(), o, d), samples=2, band_rows=5)
        assert np.array_equal(a, b) and np.array_equal(a, c)
        assert a.dtype == np.float32 and a.shape == (64, 64, 3)

    def test_hdr_and_antialiased(self) -> None:
        img = render(RayLayout("mono", 256), samples=4)
        assert img.max() > 10  # the lamp
        # 4×4 supersampling leaves in-between values along checker edges.
        levels = np.unique(np.round(img[40:60, :, 0], 3))
        assert len(levels) > 50

    def test_pole_merge_changes_only_high_latitudes(self) -> None:
        grid = RayLayout("tb", 128)
        none = render(grid, samples=1, pole_merge="none")
        blender = render(grid, samples=1, pole_merge="blender")
        diff = np.abs(none - blender).max(axis=(1, 2))[:64]  # left eye rows
        lat = 90 - (np.arange(64) + 0.5) * 180 / 64
        assert diff[np.abs(lat) < 55].max() == 0 and diff[np.abs(lat) > 80].max() > 0


def _ink(face: np.ndarray) -> np.ndarray:
    """Text ink of a probe face: the near-white pixels."""
    return (face.min(axis=2) > 0.85).astype(np.float64)


class TestRenderProbe:
    def test_view_frames_are_unmirrored(self) -> None:
        # Seen from inside, right × up must point back at the viewer.
        for forward, right, down in VIEW_FRAMES.values():
            assert np.array_equal(np.cross(right, -np.asarray(down)), -np.asarray(forward))

    @pytest.mark.parametrize(("convention", "mirrored"), [("lefthanded", False),
                                                          ("gearvr", True)])
    @pytest.mark.parametrize("label", ["FRONT", "RIGHT", "BACK", "LEFT"])
    def test_text_reads_correctly_from_inside(self, label: str, convention: str,
                                              mirrored: bool) -> None:
        # The lefthanded convention stores unmirrored views, so a face's text
        # must read like the word itself; the Gear VR strip stores the same
        # faces mirrored (CONVENTIONS.md §3): the app's textureCube un-mirrors them.
        n = 256
        slot = {"FRONT": 4, "RIGHT": 0, "BACK": 5, "LEFT": 1}[label]
        if convention == "gearvr":
            slot = {4: 5, 5: 4}.get(slot, slot)
        strip = render_probe(RayLayout("strip", n, stereo=False, convention=convention),
                             samples=2)
        face = _ink(strip[slot * n : (slot + 1) * n])
        word = _label_mask(label) > 0.5
        rows = np.flatnonzero(face.any(axis=1))
        band = face[rows.min() : rows.min() + int(0.6 * (rows.max() - rows.min())) + 1]
        cols = np.flatnonzero(band.any(axis=0))
        profile = band[:, cols.min() : cols.max() + 1].sum(axis=0)
        ref_cols = np.flatnonzero(word.any(axis=0))
        ref = word[:, ref_cols.min() : ref_cols.max() + 1].sum(axis=0).astype(float)
        ref = np.interp(np.linspace(0, 1, len(profile)), np.linspace(0, 1, len(ref)), ref)
        if mirrored:
            ref = ref[::-1]
        straight = np.corrcoef(profile, ref)[0, 1]
        reverse = np.corrcoef(profile, ref[::-1])[0, 1]
        assert straight > 0.8 and straight > reverse + 0.2, (straight, reverse)  # 0.84+

    def test_eye_marks(self) -> None:
        img = render_probe(RayLayout("tb", 256), samples=1)
        left, right = _ink(img[:128]), _ink(img[128:])
        assert not np.array_equal(left, right)  # L and R differ
        assert np.abs(left - right).sum() < 0.1 * left.sum()  # only the eye letter


class TestFixtures:
    """The check of the whole project, on the shipped fixtures."""

    def test_equi2cube_matches_direct_strip(self) -> None:
        equi = panoconv.read_image(FIXTURES / "room_TB.exr")
        truth = np.clip(panoconv.read_image(FIXTURES / "room_strip.exr"), 0, 1)
        cube = np.clip(panoconv.equi2cube(equi, packing="tb", face_size=256), 0, 1)
        n6 = 6 * 256
        for eye in (slice(0, n6), slice(n6, 2 * n6)):  # right eye, then left
            assert psnr(cube[eye], truth[eye]) >= 40  # measured 42.3 / 42.7 dB
            assert ws_psnr_cube(cube[eye], truth[eye]) >= 40

    def test_cube2equi_matches_direct_equirect(self) -> None:
        truth = np.clip(panoconv.read_image(FIXTURES / "room_TB.exr"), 0, 1)
        equi = np.clip(panoconv.cube2equi(panoconv.read_image(FIXTURES / "room_strip.exr"),
                                          width=1024), 0, 1)
        for eye in (slice(0, 512), slice(512, 1024)):
            assert psnr(equi[eye], truth[eye]) >= 40  # measured 43.2 / 43.7 dB
            assert ws_psnr_equirect(equi[eye], truth[eye]) >= 40

    def test_swapped_eyes_would_fail(self) -> None:
        equi = panoconv.read_image(FIXTURES / "room_TB.exr")
        truth = np.clip(panoconv.read_image(FIXTURES / "room_strip.exr"), 0, 1)
        wrong = np.clip(panoconv.equi2cube(equi, packing="bt", face_size=256), 0, 1)
        assert psnr(wrong[: 6 * 256], truth[: 6 * 256]) < 35

    def test_sizes(self) -> None:
        for name in ("room_TB.exr", "room_strip.exr", "probe_strip.jpg"):
            assert (FIXTURES / name).stat().st_size < 1_000_000

    def test_regenerate_byte_identical(self, tmp_path) -> None:
        env = dict(os.environ, PANOCONV=f"{sys.executable} -m panoconv")
        subprocess.run(["sh", str(FIXTURES / "regenerate.sh"), str(tmp_path)], check=True,
                       env=env)
        for name in ("room_TB.exr", "room_strip.exr", "probe_strip.jpg"):
            assert (tmp_path / name).read_bytes() == (FIXTURES / name).read_bytes(), name


class TestSynthesize:
    def test_files(self, tmp_path) -> None:
        res = panoconv.synthesize(tmp_path / "a.exr", layout="lr", width=64, samples=1)
        assert res.shape == (32, 128, 3) and res.dtype == "float16"
        info = panoconv.read_image_info(tmp_path / "a.exr")
        assert info.attributes["DateTime"] == "1970:01:01 00:00:00"
        res = panoconv.synthesize(tmp_path / "f.png", layout="faces", face_size=8, samples=1,
                                  stereo=False, probe=True)
        assert len(res.outputs) == 6 and (tmp_path / "f_nz.png").exists()

    def test_bad_options(self, tmp_path) -> None:
        with pytest.raises(panoconv.OptionError):
            panoconv.synthesize(tmp_path / "a.exr", layout="strip", width=64)
        with pytest.raises(panoconv.OptionError):
            panoconv.synthesize(tmp_path / "a.exr", layout="tb", width=63)
        assert list(tmp_path.iterdir()) == []
