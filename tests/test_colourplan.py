"""Tests of panoconv.colourplan: per-job colour decisions from file, format and options."""

from __future__ import annotations

import numpy as np
import pytest

from panoconv.colour import SRGB_REC709
from panoconv.colourplan import ColourOptions, output_dtype, plan_colour
from panoconv.errors import ColourSpaceError, OptionError
from panoconv.io import ImageInfo


def _info(pixel_type: str = "half", colorspace: str = "", **attrs) -> ImageInfo:
    return ImageInfo("x", 8, 4, ("R", "G", "B"), pixel_type, "openexr", colorspace, attrs)


class TestOutputDtype:
    def test_defaults_by_format(self) -> None:
        assert output_dtype("jpeg", _info("float")) == np.uint8
        assert output_dtype("png", _info("uint16")) == np.uint16
        assert output_dtype("openexr", _info("uint8")) == np.float16
        assert output_dtype("openexr", _info("float")) == np.float32
        assert output_dtype("tiff", _info("uint16")) == np.uint16
        assert output_dtype("png", _info("half"), "16") == np.uint16


class TestPlanColour:
    def test_defaults(self) -> None:
        plan = plan_colour(_info("half"), 3, "jpeg", "o.jpg")
        assert plan.encoder.target == SRGB_REC709 and plan.encoder.out_dtype == np.uint8
        assert plan.attributes["oiio:ColorSpace"] == SRGB_REC709
        exr = plan_colour(_info("half"), 3, "openexr", "o.exr")
        assert exr.encoder.is_identity and len(exr.attributes["chromaticities"]) == 8

    def test_linear_light_auto(self) -> None:
        same = plan_colour(_info("uint8"), 3, "png", "o.png")
        assert same.decode_from is None and same.working_dtype == np.uint8
        to_exr = plan_colour(_info("uint8"), 3, "openexr", "o.exr")
        assert to_exr.decode_from == SRGB_REC709 and to_exr.working_dtype == np.float32
        forced = plan_colour(_info("uint8"), 3, "png", "o.png", ColourOptions(linear_light=True))
        assert forced.decode_from == SRGB_REC709

    def test_jpeg_drops_alpha_with_note(self) -> None:
        info = ImageInfo("x", 8, 4, ("R", "G", "B", "A"), "half", "openexr", "", {})
        plan = plan_colour(info, 4, "jpeg", "o.jpg")
        assert plan.keep == 3 and any("alpha" in n for n in plan.notes)

    def test_bad_options(self) -> None:
        with pytest.raises(OptionError, match="jpeg cannot store depth 16"):
            output_dtype("jpeg", _info(), "16")
        with pytest.raises(ColourSpaceError, match="unknown view"):
            plan_colour(_info(), 3, "jpeg", "o.jpg",
                        ColourOptions(display="sRGB - Display", view="nope"))
        with pytest.raises(OptionError, match="--display"):
            plan_colour(_info(), 3, "jpeg", "o.jpg", ColourOptions(view="Raw"))


