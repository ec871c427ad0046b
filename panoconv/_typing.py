"""Type aliases shared by panoconv modules."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ConventionName",
    "CubeLayoutName",
    "Eye",
    "FloatArray",
    "Image",
    "InterpName",
    "StereoPacking",
]

FloatArray = NDArray[np.floating]
"""Float array of any shape (float32 unless stated)."""

Image = NDArray[np.generic]
"""(H, W) or (H, W, C) image array: uint8, uint16, float16, float32 or float64."""

StereoPacking = Literal["tb", "bt", "lr", "rl"]
CubeLayoutName = Literal["strip", "hstrip", "faces"]
ConventionName = Literal["gearvr", "lefthanded", "kartavr"]
InterpName = Literal["nearest", "bilinear", "bicubic", "lanczos"]
Eye = Literal["left", "right"]
