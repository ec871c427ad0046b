"""Tests of panoconv.colour, checked against colour-science."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from panoconv.colour import convert_pixels, linear_to_srgb, srgb_to_linear
from panoconv.errors import ShapeError

with warnings.catch_warnings():  # colour warns that SciPy/Matplotlib are absent
    warnings.simplefilter("ignore")
    import colour


class TestLinearToSrgb:
    def test_known_values(self) -> None:
        assert round(float(linear_to_srgb(np.float32(0.18))), 4) == 0.4614
        assert float(linear_to_srgb(np.float32(0.0))) == 0.0
        assert np.isclose(float(linear_to_srgb(np.float32(1.0))), 1.0)

    def test_matches_colour_science(self) -> None:
        x = np.linspace(0, 1, 100_001)
        assert np.allclose(linear_to_srgb(x), colour.cctf_encoding(x, function="sRGB"),
                           atol=1e-7)


class TestSrgbToLinear:
    def test_known_values(self) -> None:
        assert abs(float(srgb_to_linear(np.float32(128 / 255))) - 0.2158) < 1e-3

    def test_matches_colour_science(self) -> None:
        x = np.linspace(0, 1, 100_001)
        assert np.allclose(srgb_to_linear(x), colour.cctf_decoding(x, function="sRGB"),
                           atol=1e-7)

    def test_inverse(self) -> None:
        x = np.linspace(-0.5, 2, 1001)
        assert np.allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=1e-6)


class TestConvertPixels:
    def test_grey_18_is_code_118(self) -> None:
        assert convert_pixels(np.full((2, 2, 3), 0.18, np.float32), np.uint8)[0, 0, 0] == 118

    def test_uint8_within_half_a_code_of_colour_science(self) -> None:
        x = np.linspace(0, 1, 200_001, dtype=np.float32).reshape(1, -1, 1)
        codes = convert_pixels(x, np.uint8).astype(np.float64)
        exact = colour.cctf_encoding(x.astype(np.float64), function="sRGB") * 255
        # The half-float table rounds values within ~0.06 code of a .5 boundary
        # either way: the largest error is just above half a code.
        assert np.abs(codes - exact).max() <= 0.5 + 0.06
        assert np.mean(codes == np.rint(exact)) > 0.98  # measured 98.6 %

    def test_uint16_within_half_a_code(self) -> None:
        x = np.linspace(0, 1, 100_001, dtype=np.float32).reshape(1, -1, 1)
        codes = convert_pixels(x, np.uint16).astype(np.float64)
        exact = colour.cctf_encoding(x.astype(np.float64), function="sRGB") * 65535
        assert np.abs(codes - exact).max() <= 0.5 + 0.01  # float32 maths: 0.509

    def test_decode_matches_colour_science(self) -> None:
        codes = np.arange(256, dtype=np.uint8).reshape(1, -1, 1)
        lin = convert_pixels(codes, np.float32)
        assert np.allclose(lin[0, :, 0], colour.cctf_decoding(np.arange(256) / 255,
                                                             function="sRGB"), atol=1e-7)

    def test_8bit_round_trip_is_identity(self) -> None:
        codes = np.arange(256, dtype=np.uint8).reshape(1, -1, 1).repeat(3, axis=2)
        for via in (np.float32, np.float16):
            back = convert_pixels(convert_pixels(codes, via), np.uint8)
            assert np.array_equal(back, codes)

    def test_passthrough_and_rescale(self) -> None:
        a = np.full((2, 2, 3), 200, np.uint8)
        assert convert_pixels(a, np.uint8) is a
        assert convert_pixels(a, np.uint16)[0, 0, 0] == 200 * 257
        assert convert_pixels(np.full((1, 1, 1), 65535, np.uint16), np.uint8)[0, 0, 0] == 255

    def test_clipping_and_nan(self) -> None:
        x = np.array([[[-1.0], [np.nan], [np.inf], [4.0], [-np.inf]]], np.float32)
        assert convert_pixels(x, np.uint8)[0, :, 0].tolist() == [0, 0, 255, 255, 0]
        assert convert_pixels(x, np.uint16)[0, :, 0].tolist() == [0, 0, 65535, 65535, 0]

    def test_alpha_is_not_curve_encoded(self) -> None:
        rgba = np.full((1, 1, 4), 0.5, np.float32)
        out = convert_pixels(rgba, np.uint8, alpha=3)
        assert out[0, 0, 3] == 128 and out[0, 0, 0] == 188
        back = convert_pixels(out, np.float32, alpha=3)
        assert np.isclose(back[0, 0, 3], 128 / 255)

    def test_float_to_float_unchanged(self) -> None:
        x = np.array([[[3.5, -0.25, 0.1]]], np.float32)
        assert np.array_equal(convert_pixels(x, np.float16).astype(np.float32),
                              x.astype(np.float16).astype(np.float32))

    def test_bad_types(self) -> None:
        with pytest.raises(ShapeError):
            convert_pixels(np.zeros((1, 1, 1), np.int32), np.uint8)
