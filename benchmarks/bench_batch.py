"""Benchmark: a frame sequence, 4096×4096 over/under 8-bit JPEGs → Gear VR strips (face 1024).

Run by hand (not part of the test suite; these machines are shared and noisy):

    python benchmarks/bench_batch.py [--frames 24] [--size 4096] [--face 1024] [--jobs 2]

Measured in one run, on the same frames, each as one wall-clock time:

* ``panoconv equi2cube in.####.jpg out.####.jpg -j N`` in a fresh process (start-up,
  table, every frame), next to the ideal: the sum over frames of decoding the
  input and encoding the output alone, divided by N (target: within 1.25×); its
  JSON summary says how the table was fetched (once, while the workers start)
  and each worker's peak memory; and the floor no engine can beat,
  (decode + resampling + encode) / N, with the resampling measured alone;
* a shell loop of one-frame ``panoconv equi2cube`` calls (what a farm script did
  before), with the table cache warm;
* ffmpeg's v360 over the same image sequence in one process (``-i in.%04d.jpg``:
  tables built once), Gear VR order and orientation, right eye first (split, two
  v360, vstack), if ``ffmpeg`` is on PATH;

and prints frames per second and the ratios. The shell loop's outputs are
checked byte for byte against the batch's.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

import panoconv

# v360's c1x6 with these options is panoconv's gearvr strip (checked face by face
# against panoconv: mean difference ~1.5 codes, interpolation only): faces
# X+ X− Y+ Y− Z+ Z−, mirrored, top and bottom turned 180°.
GEARVR_V360 = "out_forder=lrudbf:out_frot=002200:h_flip=1"


def _make_frames(folder: str, count: int, size: int) -> list[str]:
    """Detailed tb equirect JPEGs (q95), a little different each frame."""
    rng = np.random.default_rng(0)
    h, w = size // 2, size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    paths = []
    for f in range(1, count + 1):
        eye = np.stack([
            127 + 100 * np.sin((x + 7 * f) / 37.0) * np.cos(y / 23.0),
            127 + 100 * np.sin((x + y + 5 * f) / 51.0),
            127 + 100 * np.cos(x / 13.0 - y / 29.0 + f),
        ], -1)
        eye += rng.normal(0, 3, eye.shape).astype(np.float32)
        img = np.clip(np.concatenate([eye, eye[:, ::-1]]), 0, 255).astype(np.uint8)
        path = os.path.join(folder, f"in.{f:04d}.jpg")
        panoconv.write_image(path, img, quality=95)
        paths.append(path)
    return paths


def _cpu_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # every waited-for descendant
    return usage.ru_utime + usage.ru_stime


def _wall(cmd: list[str] | str, **kwargs: object) -> tuple[float, float, subprocess.CompletedProcess]:
    """Run ``cmd``: (wall seconds, CPU seconds of it and its children, the process)."""
    cpu = _cpu_children()
    start = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                         check=False, **kwargs)  # type: ignore[call-overload]
    seconds = time.perf_counter() - start
    if run.returncode:
        sys.exit(f"failed: {cmd}\n{run.stderr}")
    return seconds, _cpu_children() - cpu, run


def _decode_encode(inputs: list[str], outputs: list[str]) -> tuple[float, float, float]:
    """Sum over frames of decoding each input and encoding each output alone:
    (decode wall, encode wall, CPU of both)."""
    decode = encode = cpu = 0.0
    scratch = tempfile.mkdtemp(prefix="bench-encode-")
    try:
        for src, out in zip(inputs, outputs):
            start, c0 = time.perf_counter(), time.process_time()
            panoconv.read_image(src)
            decode += time.perf_counter() - start
            cpu += time.process_time() - c0
            strip = panoconv.read_image(out)
            start, c0 = time.perf_counter(), time.process_time()
            panoconv.write_image(os.path.join(scratch, os.path.basename(out)), strip, quality=95)
            encode += time.perf_counter() - start
            cpu += time.process_time() - c0
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return decode, encode, cpu


def _resample_cpu(inputs: list[str], face: int, antialias: str, sample: int = 4) -> float:
    """CPU seconds per frame of the resampling alone (decoded frame → strip in memory)."""
    frames = [panoconv.read_image(path) for path in inputs[:sample]]
    panoconv.equi2cube(frames[0], packing="tb", face_size=face, antialias=antialias)  # table
    c0 = time.process_time()
    for frame in frames:
        panoconv.equi2cube(frame, packing="tb", face_size=face, antialias=antialias)
    return (time.process_time() - c0) / len(frames)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--size", type=int, default=4096, help="tb frame edge (square)")
    parser.add_argument("--face", type=int, default=1024)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    n, count = args.face, args.frames
    tmp = tempfile.mkdtemp(prefix="bench-batch-")
    env = dict(os.environ, PANOCONV_CACHE_DIR=os.path.join(tmp, "cache"))  # cold cache
    panoconv_cmd = [sys.executable, "-m", "panoconv"]
    try:
        print(f"making {count} frames of {args.size}×{args.size} tb 8-bit JPEG …", flush=True)
        inputs = _make_frames(tmp, count, args.size)
        for name in ("batch", "loop", "ffmpeg"):
            os.makedirs(os.path.join(tmp, name))
        print(f"{count} frames {args.size}² tb JPEG → {n}×{12 * n} strips, "
              f"{os.cpu_count()} cores, jobs {args.jobs}, load average "
              f"{os.getloadavg()[0]:.1f} (wall times inflate with load; CPU seconds less)\n")

        batch_s, batch_cpu, run = _wall([*panoconv_cmd, "equi2cube", os.path.join(tmp, "in.####.jpg"),
                              os.path.join(tmp, "batch", "s.####.jpg"), "--face-size", str(n),
                              "-j", str(args.jobs), "--json", "--progress", "none"], env=env)
        summary = json.loads(run.stdout)
        outputs = [os.path.join(tmp, "batch", f"s.{f:04d}.jpg") for f in range(1, count + 1)]
        decode, encode, io_cpu = _decode_encode(inputs, outputs)
        ideal = (decode + encode) / args.jobs
        frames_cpu = sum(f["cpu_seconds"] for f in summary["per_frame"])
        batch_cpu += frames_cpu  # the workers are the forkserver's children, not ours
        print(f"panoconv -j {args.jobs}: {batch_s:.2f} s wall ({count / batch_s:.2f} frames/s), "
              f"{batch_cpu:.2f} CPU s ({frames_cpu:.2f} in frames); fresh process, "
              f"cold table cache")
        print(f"  ideal (decode {decode:.2f} s + encode {encode:.2f} s) / {args.jobs} = "
              f"{ideal:.2f} s; batch / ideal = {batch_s / ideal:.2f}× (target ≤ 1.25×)")
        print(f"  CPU: frames {frames_cpu:.2f} s vs decode + encode alone {io_cpu:.2f} s = "
              f"{frames_cpu / io_cpu:.2f}× (the remap is the difference); with start-up and "
              f"table {batch_cpu:.2f} s")
        # What no batch engine can beat: every frame's resampling CPU on top.
        for antialias in ("auto", "off"):
            per_frame = _resample_cpu(inputs, n, antialias)
            floor = (decode + encode + per_frame * count) / args.jobs
            print(f"  floor with resampling ({antialias} antialias, {per_frame:.3f} CPU s a "
                  f"frame alone): {floor:.2f} s = {floor / ideal:.2f}× ideal; batch / floor = "
                  f"{batch_s / floor:.2f}×")
        sources = sorted({w["table_source"] for w in summary["workers"]})
        print(f"  table: {summary['table']['source']} once in {summary['table']['seconds']:.3f} s "
              f"while the workers start; workers got it from: {', '.join(sources)}")
        for w in summary["workers"]:
            print(f"  worker {w['pid']}: {w['frames']} frames, table {w['table_source']} in "
                  f"{w['table_seconds'] * 1000:.1f} ms, peak RSS {w['peak_rss_bytes'] / 2**20:.0f} MiB")
        print(f"  mean frame {summary['seconds_per_frame']:.3f} s in a worker")

        loop = " ; ".join(
            f"{' '.join(panoconv_cmd)} equi2cube {src} {os.path.join(tmp, 'loop', os.path.basename(out))}"
            f" --face-size {n} -q" for src, out in zip(inputs, outputs))
        loop_s, loop_cpu, _ = _wall(["bash", "-c", f"set -e; {loop}"], env=env)  # warm cache
        same = all(filecmp.cmp(out, os.path.join(tmp, "loop", os.path.basename(out)),
                               shallow=False) for out in outputs)
        print(f"\nshell loop of {count} one-frame panoconv calls: {loop_s:.2f} s "
              f"({count / loop_s:.2f} frames/s), {loop_cpu:.2f} CPU s; batch is "
              f"{loop_s / batch_s:.2f}× faster; outputs byte-identical to the batch's: {same}")

        ffmpeg = shutil.which("ffmpeg")
        if ffmpeg:
            v360 = f"v360=e:c1x6:w={n}:h={6 * n}:{GEARVR_V360}"
            graph = (f"[0:v]split[a][b];[a]crop=iw:ih/2:0:ih/2,{v360}[r];"
                     f"[b]crop=iw:ih/2:0:0,{v360}[l];[r][l]vstack")
            ff_s, ff_cpu, _ = _wall([ffmpeg, "-v", "error", "-y", "-start_number", "1", "-i",
                             os.path.join(tmp, "in.%04d.jpg"), "-filter_complex", graph,
                             "-q:v", "2", "-pix_fmt", "yuvj444p", "-start_number", "1",
                             os.path.join(tmp, "ffmpeg", "s.%04d.jpg")])
            made = len(os.listdir(os.path.join(tmp, "ffmpeg")))
            print(f"ffmpeg v360 (one process, Gear VR order, right eye first): {ff_s:.2f} s "
                  f"({made / ff_s:.2f} frames/s, {made} frames), {ff_cpu:.2f} CPU s; "
                  f"panoconv -j {args.jobs} is {ff_s / batch_s:.2f}× faster "
                  f"({ff_cpu / batch_cpu:.2f}× less CPU)")
        else:
            print("ffmpeg: not on PATH (apt-get install ffmpeg to compare)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
