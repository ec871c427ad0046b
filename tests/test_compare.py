"""Tests of panoconv.compare, the generic weights of panoconv.metrics, and ``panoconv compare``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import panoconv
from conftest import field_cube, field_equirect
from panoconv import geometry
from panoconv.compare import compare, diff_sheet, heat_colours
from panoconv.errors import ShapeError
from panoconv.metrics import (
    pixel_faces,
    solid_angle_weights,
    ws_psnr,
    ws_psnr_cube,
    ws_psnr_equirect,
)
from panoconv.projections import Perspective, make_projection

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"


class TestSolidAngleWeights:
    def test_equirect_is_cos_latitude(self) -> None:
        w = solid_angle_weights(make_projection("equirect", 128))
        _, lat = geometry.pixel_to_lonlat(0.0, np.arange(64), 128, 64)
        assert np.allclose(w[:, 7] / w[32, 7], np.cos(lat) / np.cos(lat[32]), rtol=2e-3)
        assert np.isclose(w.sum(), 4 * np.pi, rtol=3e-3)

    def test_cube_texels(self) -> None:
        n = 64
        w = solid_angle_weights(make_projection("strip", n))
        c = 2 * (np.arange(n) + 0.5) / n - 1
        analytic = (1 + c[None] ** 2 + c[:, None] ** 2) ** -1.5 * (2 / n) ** 2
        assert np.allclose(w[:n], analytic, rtol=0.03)  # measured 2.1% (one-sided at edges)
        assert np.isclose(w.sum(), 4 * np.pi, rtol=1e-3)

    def test_every_projection(self) -> None:
        for fmt, size, total in (("cross", 16, 4 * np.pi), ("vr180", 64, 2 * np.pi),
                                 ("cube3x2", 32, 4 * np.pi)):
            w = solid_angle_weights(make_projection(fmt, size))
            assert np.isclose(w.sum(), total, rtol=0.01), fmt
        view = Perspective(64, 64, 90)  # a face of the cube: 4π/6
        assert np.isclose(solid_angle_weights(view).sum(), 4 * np.pi / 6, rtol=0.01)

    def test_faces(self) -> None:
        faces = pixel_faces(make_projection("cross", 4))
        assert faces[0, 0] == -1  # an unused cell
        assert faces[5, 5] == 5  # the middle cell is the front (−Z)
        strip = pixel_faces(make_projection("strip", 4))
        assert [int(strip[4 * k + 1, 1]) for k in range(6)] == [0, 1, 2, 3, 4, 5]

    def test_ws_psnr_agrees_with_the_format_specific_ones(self) -> None:
        rng = np.random.default_rng(0)
        a = rng.random((64, 128, 3))
        b = a + rng.normal(0, 0.02, a.shape) * np.linspace(0, 2, 64)[:, None, None]
        assert np.isclose(ws_psnr(a, b, make_projection("equirect", 128)),
                          ws_psnr_equirect(a, b), atol=0.01)
        c = rng.random((6 * 32, 32))
        d = c + rng.normal(0, 0.03, c.shape)
        assert np.isclose(ws_psnr(c, d, make_projection("strip", 32)), ws_psnr_cube(c, d),
                          atol=0.02)


class TestCompare:
    def test_identical(self) -> None:
        equi = field_equirect(128)
        result = compare(equi, equi, source="equirect")
        assert result.identical and result.overall.psnr == float("inf")
        assert result.overall.max_error == 0 and result.as_dict()["overall"]["psnr_db"] is None
        assert set(result.faces["mono"]) == {"FRONT", "RIGHT", "BACK", "LEFT", "UP", "DOWN"}

    def test_known_error(self) -> None:
        a = np.zeros((32, 64, 3), np.float32)
        b = a.copy()
        b[16, 32] = 0.5  # one pixel just below the equator, ahead: the front
        result = compare(a, b, source="equirect")
        assert result.overall.max_error == pytest.approx(0.5)
        assert result.overall.psnr == pytest.approx(10 * np.log10(32 * 64 / 0.25))
        assert result.faces["mono"]["FRONT"].max_error == pytest.approx(0.5)
        assert result.faces["mono"]["BACK"].psnr == float("inf")
        assert result.error[16, 32] == pytest.approx(0.5) and result.error.sum() == 0.5

    def test_a_known_shift(self) -> None:
        # A one-pixel turn of a smooth panorama: the error is the field's gradient.
        equi = field_equirect(256)
        result = compare(equi, np.roll(equi, 1, axis=1), source="equirect")
        assert 20 < result.overall.psnr < 40
        assert result.overall.ws_psnr < result.overall.psnr  # the error is largest at the
        # equator, where WS-PSNR weighs most; a turn leaves the poles nearly alone
        assert result.faces["mono"]["UP"].psnr > result.faces["mono"]["FRONT"].psnr

    def test_eyes_separately(self) -> None:
        left, right = field_equirect(64), field_equirect(64, eye_shift=0.1)
        a = np.concatenate([left, right])
        b = np.concatenate([left, left])
        result = compare(a, b, source="equirect")
        assert result.eyes["left"].psnr == float("inf")
        assert result.eyes["right"].psnr < 40

    def test_different_formats_of_one_scene(self) -> None:
        n = 64
        strip = field_cube(n)
        as_cross = panoconv.reproject(strip, source="strip", target="cross")
        lossless = compare(strip, as_cross, source="strip", source_b="cross")
        assert lossless.identical and "lossless" in lossless.notes[0]
        equi = field_equirect(4 * n)
        resampled = compare(strip, equi, source="strip", source_b="equirect")
        assert resampled.overall.psnr > 45 and "resampled" in resampled.notes[0]  # 51.2 dB
        lefty = panoconv.reproject(strip, source="strip", target="strip",
                                   out_convention="lefthanded")
        assert compare(strip, lefty, source="strip", convention_b="lefthanded").identical
        assert not compare(strip, lefty, source="strip").identical  # read as gearvr: wrong

    def test_fixtures_agree(self) -> None:
        # What tests/test_synth.py checks, through compare: equi2cube of the ODS room
        # against the room rendered straight into the strip.
        truth = np.clip(panoconv.read_image(FIXTURES / "room_strip.exr"), 0, 1)
        equi = panoconv.read_image(FIXTURES / "room_TB.exr")
        cube = np.clip(panoconv.equi2cube(equi, packing="tb", face_size=256), 0, 1)
        result = compare(truth, cube, source="strip")
        for eye in ("left", "right"):  # measured 42.3 / 42.7 dB, WS 41.9 / 42.5
            assert result.eyes[eye].psnr >= 40 and result.eyes[eye].ws_psnr >= 40
        assert np.isclose(result.eyes["right"].ws_psnr, ws_psnr_cube(cube[:1536], truth[:1536]),
                          atol=0.05)

    def test_refusals(self) -> None:
        mono, stereo = np.zeros((16, 32, 3)), np.zeros((32, 32, 3))
        with pytest.raises(ShapeError, match="stereo"):
            compare(stereo, mono, source="equirect")
        with pytest.raises(ShapeError, match="channels"):
            compare(mono, mono[..., :1], source="equirect")


class TestDiffSheet:
    def test_hot_pixel_survives(self) -> None:
        a = np.zeros((6 * 64, 64, 3), np.float32)
        b = a.copy()
        b[5 * 64 + 20, 30] = 1.0  # one texel of the front face
        sheet = diff_sheet(compare(a, b, source="strip"), width=260)
        assert sheet.dtype == np.uint8 and sheet.shape[1] == 260
        hot = heat_colours(np.ones((1, 1)), 1.0)[0, 0]
        assert (np.abs(sheet.astype(int) - hot).sum(axis=2) < 30).sum() >= 1

    def test_colours(self) -> None:
        ramp = heat_colours(np.array([[0.0, 0.5, 1.0, 2.0]]), 1.0)
        assert ramp[0, 0].tolist() == [0, 0, 3] or ramp[0, 0].sum() < 10  # black
        assert ramp[0, 3].tolist() == ramp[0, 2].tolist()  # saturates
        assert ramp[0, 2].sum() > ramp[0, 1].sum() > ramp[0, 0].sum()


class TestCompareCommand:
    def test_json(self, run_cli) -> None:
        code, stdout, _ = run_cli("compare", FIXTURES / "room_TB.exr", FIXTURES / "room_TB.exr",
                                  "--json")
        assert code == 0
        fields = json.loads(stdout)
        assert fields["identical"] and fields["overall"]["psnr_db"] is None
        assert set(fields["eyes"]) == {"left", "right"}

    def test_table_diff_and_threshold(self, run_cli, tmp_path: Path) -> None:
        b = tmp_path / "shifted.exr"
        equi = panoconv.read_image(FIXTURES / "room_TB.exr")
        panoconv.write_image(b, np.roll(equi, 3, axis=1).astype(np.float16))
        diff = tmp_path / "diff.png"
        code, stdout, _ = run_cli("compare", FIXTURES / "room_TB.exr", b, "--diff", diff)
        assert code == 0 and "FRONT" in stdout and "overall" in stdout
        assert panoconv.read_image_info(diff).width == 2048
        code, _, stderr = run_cli("compare", FIXTURES / "room_TB.exr", b, "--min-psnr", "60")
        assert code == 1 and "below --min-psnr" in stderr

    def test_mixed_8_bit_and_float(self, run_cli, tmp_path: Path) -> None:
        jpeg = tmp_path / "room.png"
        code, _, _ = run_cli("convert", FIXTURES / "room_TB.exr", jpeg, "--to", "equirect",
                             "-q")
        assert code == 0
        code, stdout, _ = run_cli("compare", FIXTURES / "room_TB.exr", jpeg, "--json")
        fields = json.loads(stdout)
        assert code == 0 and any("linear light" in n for n in fields["notes"])

    def test_stereo_against_mono(self, run_cli, tmp_path: Path) -> None:
        mono = tmp_path / "mono.exr"
        panoconv.write_image(mono, np.zeros((64, 128, 3), np.float16))
        code, _, stderr = run_cli("compare", FIXTURES / "room_TB.exr", mono)
        assert code == 1 and "stereo" in stderr and "Traceback" not in stderr
