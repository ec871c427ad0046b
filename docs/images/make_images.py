"""Regenerate the pictures the README shows, with panoconv's own commands.

    python docs/images/make_images.py

Writes, beside this script:

* ``room_sheet.jpg`` — ``panoconv sheet`` of the shipped sample
  ``fixtures/room_TB.exr`` (an HDR over/under render: a lon/lat grid per eye);
* ``probe_sheet.png`` — ``panoconv sheet`` of ``fixtures/probe_strip.jpg`` (a
  Gear VR strip: an unmirrored cross per eye);
* ``room_view.jpg`` — ``panoconv persp`` of the sample, 30° right and 10° up.

The outputs are deterministic (dither seeded from the file name), so a rerun
only changes them when the code that draws them changes.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
FIXTURES = ROOT / "fixtures"

COMMANDS = [
    ["sheet", FIXTURES / "room_TB.exr", HERE / "room_sheet.jpg", "--width", "720",
     "--quality", "85"],
    ["sheet", FIXTURES / "probe_strip.jpg", HERE / "probe_sheet.png", "--width", "720"],
    ["persp", FIXTURES / "room_TB.exr", HERE / "room_view.jpg", "--yaw", "30", "--pitch", "10",
     "--fov", "80", "--size", "640x360", "--quality", "85"],
]


def main() -> int:
    from panoconv_cli.main import main as panoconv

    for args in COMMANDS:
        code = panoconv([str(a) for a in args])
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
