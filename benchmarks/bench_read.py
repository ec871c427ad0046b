"""Benchmark: reading RGB only vs all channels of a big multi-channel (AOV) EXR.

Run by hand:  python benchmarks/bench_read.py [--size 8192] [--repeat 3]
              [--kinds dwaa,zip,zip-tiled] [--convert]

Writes (once, cached in --dir) a size² half-float EXR with the 11 channels a
renderer typically writes (R G B A Z N.xyz P.xyz: smooth values plus a little
noise) for each kind: scanline DWAA, scanline ZIP, 64² tiled ZIP. Then, each
variant in a fresh process (median wall time of --repeat runs, peak RSS of the
process, which includes ~0.1 GB of interpreter and libraries; CPU seconds of
all its threads during the read, steadier than wall time on a busy machine):

* ``panoconv read_image`` of all 11 channels, and of ``channels=["R","G","B"]``
  (256-row bands of ``read_scanlines``/``read_tiles`` with a channel range);
* OpenImageIO's ``ImageBuf.read(chbegin, chend)`` + ``get_pixels`` for 3 and 11
  channels — the other way to read a channel range;
* ``ImageInput.read_image`` of the range in one call.

``--convert`` also times ``panoconv equi2cube FILE strip.jpg`` (whatever channels
the pipeline reads today) for the whole-job figure, and ``--convert-exr`` every
channel into an EXR strip against ``--channels R,G,B`` alone: wall and CPU
seconds, peak RSS, and the cost per channel of each (a frame that would hold
more than 1 GiB decoded is converted a few channels at a time, each group a new
decode: ``panoconv.pipeline.passes``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import OpenImageIO as oiio

AOVS = ("R", "G", "B", "A", "Z", "N.x", "N.y", "N.z", "P.x", "P.y", "P.z")

# name: (imports, the timed read of channels [0, N) as a float32 array)
VARIANTS = {
    "panoconv read_image": (
        "from panoconv.io import read_image",
        "a = read_image(PATH, channels=None if N == 11 else ['R', 'G', 'B'])"),
    "OIIO ImageBuf.read(ch range)": (
        "import OpenImageIO as oiio",
        "b = oiio.ImageBuf(PATH); assert b.read(0, 0, 0, N, True, 'float')\n"
        "a = b.get_pixels('float')"),
    "OIIO ImageInput.read_image": (
        "import OpenImageIO as oiio",
        "i = oiio.ImageInput.open(PATH); a = i.read_image(0, 0, 0, N, 'float'); i.close()"),
}


def make_file(path: str, size: int, kind: str) -> None:
    """Write the benchmark EXR band by band (tiled: whole, as OpenImageIO needs)."""
    compression, tiled = kind.split("-")[0], kind.endswith("tiled")
    spec = oiio.ImageSpec(size, size, len(AOVS), "half")
    spec.channelnames = AOVS
    spec.attribute("compression", compression)
    if tiled:
        spec.tile_width = spec.tile_height = 64
    out = oiio.ImageOutput.create(path)
    assert out.open(path, spec), out.geterror()
    rng = np.random.default_rng(0)
    x = np.linspace(0, 40, size, dtype=np.float32)[None, :]
    whole = np.empty((size, size, len(AOVS)), np.float16) if tiled else None
    for y0 in range(0, size, 512):
        y = np.linspace(y0 / size * 30, (y0 + 512) / size * 30, 512, dtype=np.float32)[:, None]
        base = np.sin(x + y) * np.cos(0.7 * x - y)
        rows = np.stack([1.5 + base * 0.3 * (c + 1)
                         + rng.standard_normal(base.shape, dtype=np.float32) * 0.01
                         for c in range(len(AOVS))], axis=-1).astype(np.float16)
        if whole is not None:
            whole[y0:y0 + 512] = rows
        else:
            assert out.write_scanlines(y0, y0 + 512, 0, rows), out.geterror()
    if whole is not None:
        assert out.write_image(whole), out.geterror()
    assert out.close(), out.geterror()


def run(setup: str, code: str, path: str, channels: int) -> tuple[float, float, float]:
    """Wall and CPU seconds of ``code`` alone, and the peak RSS (GB) of a fresh process."""
    script = (f"import time\n{setup}\nPATH, N = {path!r}, {channels}\n"
              f"t, c = time.perf_counter(), time.process_time()\n{code}\n"
              f"print(time.perf_counter() - t, time.process_time() - c)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    out = proc.stdout.read() if proc.stdout else ""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise SystemExit(f"variant failed ({proc.returncode}):\n{script}")
    wall, cpu = map(float, out.split())
    return wall, cpu, usage.ru_maxrss / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=8192)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--kinds", default="dwaa,zip,zip-tiled")
    parser.add_argument("--dir", default=os.path.join(tempfile.gettempdir(), "panoconv-bench"))
    parser.add_argument("--convert", action="store_true")
    parser.add_argument("--convert-exr", action="store_true")
    args = parser.parse_args()
    os.makedirs(args.dir, exist_ok=True)
    print(f"{args.size}² half EXR, {len(AOVS)} channels; medians of {args.repeat} runs "
          f"(OpenImageIO threads: {oiio.get_int_attribute('threads')})")
    for kind in args.kinds.split(","):
        path = os.path.join(args.dir, f"aov_{args.size}_{kind}.exr")
        if not os.path.exists(path):
            start = time.perf_counter()
            make_file(path, args.size, kind)
            print(f"  (wrote {path} in {time.perf_counter() - start:.0f} s)")
        print(f"{kind}: {os.path.getsize(path) / 1e6:.0f} MB")
        rgb_ours = 0.0
        for name, (setup, code) in VARIANTS.items():
            cells = []
            for channels in (3, 11):
                runs = [run(setup, code, path, channels) for _ in range(args.repeat)]
                seconds = statistics.median(r[0] for r in runs)
                cpu = statistics.median(r[1] for r in runs)
                peak = max(r[2] for r in runs)
                if name.startswith("panoconv") and channels == 3:
                    rgb_ours = seconds
                cells.append(f"{channels:2d} ch {seconds:6.2f} s (cpu {cpu:5.1f} s) "
                             f"{peak:5.2f} GB")
            ratio = f"  (11 ch / panoconv RGB: {seconds / rgb_ours:4.1f}×)"
            print(f"  {name:30s} " + " | ".join(cells) + ratio)
        if args.convert:
            out = os.path.join(args.dir, "strip.jpg")
            times, peaks = [], []
            for _ in range(args.repeat):
                start = time.perf_counter()
                proc = subprocess.Popen([sys.executable, "-m", "panoconv", "equi2cube", path,
                                         out, "-q"], stderr=subprocess.DEVNULL)
                _, status, usage = os.wait4(proc.pid, 0)
                times.append(time.perf_counter() - start)
                peaks.append(usage.ru_maxrss / 1e6)
                assert os.waitstatus_to_exitcode(status) == 0
            print(f"  panoconv equi2cube → strip.jpg (whole job, as the pipeline reads today):"
                  f" {statistics.median(times):.1f} s, {max(peaks):.2f} GB")
        if args.convert_exr:
            _convert_exr(path, args)


def _job(cmd: list[str]) -> tuple[float, float, float]:
    """Wall and CPU seconds (children's, all threads) and peak RSS (GB) of a command."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, cmd
    return time.perf_counter() - start, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1e6


def _convert_exr(path: str, args: argparse.Namespace) -> None:
    out = os.path.join(args.dir, "strip.exr")
    base = [sys.executable, "-m", "panoconv", "equi2cube", path, out, "-q", "--face-size", "1536"]
    rows = {}
    for name, extra, channels in (("R G B", ["--channels", "R,G,B"], 3),
                                  ("all 11", [], len(AOVS))):
        runs = [_job(base + extra) for _ in range(args.repeat)]
        wall = statistics.median(r[0] for r in runs)
        cpu = statistics.median(r[1] for r in runs)
        rows[name] = (wall, cpu, max(r[2] for r in runs), channels)
        print(f"  equi2cube → 1536 EXR strip, {name:6s}: {wall:6.1f} s wall, {cpu:6.1f} CPU s, "
              f"peak {rows[name][2]:.2f} GB")
    (w3, c3, _, n3), (w11, c11, _, n11) = rows["R G B"], rows["all 11"]
    print(f"  per channel, all ÷ RGB: {(w11 / n11) / (w3 / n3):.2f} wall, "
          f"{(c11 / n11) / (c3 / n3):.2f} CPU (target ≤ 2)")


if __name__ == "__main__":
    main()
