"""panoconv's EAC, 3×2 and 6×1 layouts against ffmpeg's v360 (an independent implementation).

The references in ``fixtures/ffmpeg/`` were written by ffmpeg 5.1's v360 from
panoconv's orientation probe (``fixtures/ffmpeg/make.sh``): the tests need no
ffmpeg. The probe's sharp words make the comparison strict: the right layout
measures 33–35 dB (bilinear against bilinear, 8-bit, ffmpeg 5.1 placing pixels
half a pixel differently), a face turned or swapped far less.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import psnr

import panoconv

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "ffmpeg"
N = 128


def _ours(target: str, **options) -> np.ndarray:
    src = panoconv.read_image(FIXTURES / "probe_equirect.png").astype(np.float32)
    return panoconv.reproject(src, source="equirect", target=target, face_size=N, **options)


def _theirs(name: str) -> np.ndarray:
    return panoconv.read_image(FIXTURES / f"v360_{name}.png").astype(np.float32)


@pytest.mark.parametrize(("v360", "target", "options"), [
    ("eac", "eac", {}),                                         # YouTube EAC
    ("c3x2", "cube3x2", {}),                                    # Meta / Transform360 3×2
    ("c6x1", "hstrip", {"out_convention": "lefthanded"}),       # ffmpeg's default 6×1
])
def test_matches_ffmpeg(v360, target, options) -> None:
    ours, theirs = _ours(target, **options), _theirs(v360)
    assert ours.shape == theirs.shape
    assert psnr(ours, theirs, peak=255) > 30  # measured 33.4–34.4 dB


@pytest.mark.parametrize(("v360", "target", "options"), [
    ("c3x2", "cbmp", {}),                     # same order, up and down turned 180°
    ("c6x1", "hstrip", {}),                   # the Gear VR faces are mirrored
    ("eac", "cube3x2", {}),                   # a 3×2 cube is not equi-angular
])
def test_other_layouts_do_not(v360, target, options) -> None:
    assert psnr(_ours(target, **options), _theirs(v360), peak=255) < 27  # measured ≤ 24.3
