"""Benchmark: the cost of panoconv's checked, atomic writes on a 1536×18432 strip.

Run by hand (not part of the test suite; these machines are shared and noisy):

    python benchmarks/bench_write.py [--repeat 5] [--folder DIR]

For a JPEG (8-bit, q95, 4:4:4) and a half-float EXR (zip), each written band
by band (12 bands of 1536 rows, as the streaming convert does), prints the
median of --repeat writes of:

* ``bare``: OpenImageIO alone (open, write_scanlines per band, close, rename),
  which is what panoconv did before writes were checked;
* ``panoconv``: :class:`panoconv.io.ImageWriter` (memfd for JPEG, error checks,
  fsync, read-back, owner-named temporary, folder recovery);
* the parts: fsync of the finished file, read-back, and a folder scan with
  ``recover_folder`` in a folder of 10 000 files;

and the ratio panoconv / bare. Target: the checks cost ≤ 10 % of the write.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np
import OpenImageIO as oiio

from _timing import median_time
from panoconv.io import ImageWriter, recover_folder
from panoconv.io.writer import verify_written

SHAPE = (18432, 1536, 3)
BAND = 1536


def _strip() -> np.ndarray:
    """Smooth detail plus grain, like a rendered strip (noise alone would flatter nothing)."""
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:SHAPE[0], 0:SHAPE[1]].astype(np.float32)
    img = np.stack([0.5 + 0.4 * np.sin(x / 37.0) * np.cos(y / 23.0),
                    0.5 + 0.4 * np.sin((x + y) / 51.0),
                    0.5 + 0.4 * np.cos(x / 13.0 - y / 29.0)], -1)
    img += rng.normal(0, 0.01, img.shape).astype(np.float32)
    return np.clip(img, 0, 1)


def _bare(path: str, pixels: np.ndarray, fmt: str) -> None:
    type_name = "uint8" if pixels.dtype == np.uint8 else "half"
    spec = oiio.ImageSpec(SHAPE[1], SHAPE[0], 3, type_name)
    if fmt == "jpeg":
        spec.attribute("Compression", "jpeg:95")
        spec.attribute("jpeg:subsampling", "4:4:4")
    else:
        spec.attribute("compression", "zip")
    tmp = os.path.join(os.path.dirname(path), "." + os.path.basename(path))
    out = oiio.ImageOutput.create(path)
    out.open(tmp, spec)
    for r in range(0, SHAPE[0], BAND):
        out.write_scanlines(r, r + BAND, 0, pixels[r:r + BAND])
    out.close()
    os.replace(tmp, path)


def _panoconv(path: str, pixels: np.ndarray) -> None:
    with ImageWriter(path, SHAPE, pixels.dtype, quality=95) as writer:
        for r in range(0, SHAPE[0], BAND):
            writer.write_rows(pixels[r:r + BAND])
        writer.commit()


def _copy_from_memory(path: str) -> float:
    """Seconds to copy ``path``'s bytes from a memfd to a new file (the JPEG path's extra step)."""
    data = open(path, "rb").read()
    source = os.memfd_create("bench")
    os.write(source, data)
    start = time.perf_counter()
    fd = os.open(path + ".copy", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
    offset = 0
    while offset < len(data):
        offset += os.sendfile(fd, source, offset, len(data) - offset)
    os.close(fd)
    seconds = time.perf_counter() - start
    os.close(source)
    os.remove(path + ".copy")
    return seconds


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    os.fsync(fd)
    os.close(fd)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--folder", default=None, help="where to write (default: a temp dir)")
    args = parser.parse_args()
    folder = args.folder or tempfile.mkdtemp(prefix="panoconv-bench-write-")
    strip = _strip()
    images = {"jpeg": (strip * 255 + 0.5).astype(np.uint8), "openexr": strip.astype(np.float16)}
    for fmt, ext in (("jpeg", ".jpg"), ("openexr", ".exr")):
        path = os.path.join(folder, f"strip{ext}")
        pixels = images[fmt]
        _panoconv(path, pixels)  # warm up (allocations, thread pools)
        times: dict[str, list[float]] = {"bare": [], "panoconv": [], "fsync": [], "read": []}
        for _ in range(args.repeat):  # interleaved: the machine's load hits both alike
            times["bare"].append(median_time(lambda: _bare(path, pixels, fmt), 1))
            times["fsync"].append(median_time(lambda: _fsync(path), 1))  # fresh dirty pages
            times["read"].append(median_time(lambda: verify_written(path, fmt, SHAPE, path), 1))
            times["panoconv"].append(median_time(lambda: _panoconv(path, pixels), 1))
        bare, ours, fsync, read = (statistics.median(times[k])
                                   for k in ("bare", "panoconv", "fsync", "read"))
        size = os.path.getsize(path) / 1e6
        copy = ""
        if fmt == "jpeg":
            seconds = statistics.median(_copy_from_memory(path) for _ in range(args.repeat))
            copy = f", memfd copy {seconds * 1e3:5.1f} ms"
        print(f"{fmt:8} {size:6.1f} MB  bare {bare:6.3f} s  panoconv {ours:6.3f} s  "
              f"ratio {ours / bare:4.2f}   (of which fsync {fsync * 1e3:5.1f} ms, "
              f"read-back {read * 1e3:5.1f} ms{copy})")
    crowd = os.path.join(folder, "crowd")
    os.makedirs(crowd, exist_ok=True)
    for i in range(10000):
        open(os.path.join(crowd, f"frame.{i:05d}.exr"), "wb").close()
    scan = median_time(lambda: recover_folder(crowd), args.repeat)
    print(f"recover_folder in a folder of 10000 files: {scan * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
