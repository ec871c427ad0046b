"""Tests of panoconv.sampling: padding, interpolation registry, remap application."""

from __future__ import annotations

import numpy as np
import pytest

from panoconv.errors import OptionError, ShapeError
from panoconv.remap import PAD, cube_to_equirect_table, equirect_to_cube_table
from panoconv.sampling import INTERPOLATIONS, apply_remap, pad_cube, pad_equirect, working_dtype


class TestPadEquirect:
    def test_interior_seam_and_poles(self) -> None:
        w, h = 16, 8
        eye = np.arange(h * w, dtype=np.float32).reshape(h, w)
        t = equirect_to_cube_table(w, h, 4)
        p = pad_equirect(eye, t)
        assert p.shape == (h + 2 * PAD, w + 2 * PAD)
        assert np.array_equal(p[PAD:-PAD, PAD:-PAD], eye)
        assert np.array_equal(p[PAD:-PAD, PAD - 1], eye[:, -1])      # seam wraps
        assert np.array_equal(p[PAD:-PAD, -PAD], eye[:, 0])
        assert np.array_equal(p[PAD - 1, PAD : PAD + w], np.roll(eye[0], -w // 2))  # pole
        assert np.array_equal(p[-PAD, PAD : PAD + w], np.roll(eye[-1], -w // 2))

    def test_wrong_size(self) -> None:
        with pytest.raises(ShapeError):
            pad_equirect(np.zeros((4, 8)), equirect_to_cube_table(16, 8, 4))


class TestPadCube:
    def test_faces_padded_with_neighbours(self) -> None:
        n = 4
        t = cube_to_equirect_table(n, 16, 8)
        faces = [np.full((n, n), k, np.float32) for k in range(6)]
        atlas = pad_cube(faces, t)
        # +X (slot 0) sits at cell (0, 0); just right of it (u > 1) is the −Z face
        # (slot 5) in gearvr, just left (u < −1) is +Z (slot 4).
        assert (atlas[PAD : PAD + n, PAD + n] == 5).all()
        assert (atlas[PAD : PAD + n, PAD - 1] == 4).all()
        # Above +X (v < −1) is +Y (slot 2).
        assert (atlas[PAD - 1, PAD : PAD + n] == 2).all()

    def test_wrong_faces(self) -> None:
        with pytest.raises(ShapeError):
            pad_cube([np.zeros((4, 4))] * 5, cube_to_equirect_table(4, 16, 8))


class TestApplyRemap:
    def test_registry(self) -> None:
        assert set(INTERPOLATIONS) == {"nearest", "bilinear", "bicubic", "lanczos"}
        t = equirect_to_cube_table(16, 8, 4)
        padded = pad_equirect(np.zeros((8, 16), np.float32), t)
        with pytest.raises(OptionError):
            apply_remap(padded, t, "area")

    def test_out_parameter_written_in_place(self) -> None:
        t = equirect_to_cube_table(16, 8, 4)
        padded = pad_equirect(np.full((8, 16, 3), 9, np.uint8), t)
        big = np.zeros((48, 4, 3), np.uint8)
        res = apply_remap(padded, t, out=big[24:])
        assert (big[24:] == 9).all() and (big[:24] == 0).all()
        assert res.shape == (24, 4, 3)

    def test_out_wrong(self) -> None:
        t = equirect_to_cube_table(16, 8, 4)
        padded = pad_equirect(np.zeros((8, 16), np.float32), t)
        with pytest.raises(ShapeError):
            apply_remap(padded, t, out=np.zeros((24, 4), np.uint8))

    def test_non_contiguous_out(self) -> None:
        t = equirect_to_cube_table(16, 8, 4, "hstrip")
        padded = pad_equirect(np.full((8, 16, 3), 0.5, np.float32), t)
        big = np.zeros((4, 48, 3), np.float32)
        apply_remap(padded, t, out=big[:, 24:])
        assert np.allclose(big[:, 24:], 0.5) and (big[:, :24] == 0).all()


class TestWorkingDtype:
    def test_types(self) -> None:
        assert working_dtype(np.float16) == np.float32
        assert working_dtype(np.uint8) == np.uint8
        with pytest.raises(ShapeError):
            working_dtype(np.int64)
