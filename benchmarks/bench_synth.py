"""Benchmark: render the reference ODS room as a 1024×1024 tb equirect at 4×4 samples.

Run by hand:  python benchmarks/bench_synth.py [--width 1024] [--samples 4] [--repeat 3]

Prints the median wall time of ``panoconv.synth.render`` in this process (target
< 30 s on 2 cores), the ray throughput, and the same for the ground-truth strip.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from panoconv.ods import RayLayout
from panoconv.synth import render


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=1024)
    parser.add_argument("--samples", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores; median of {args.repeat}")
    for layout in (RayLayout("tb", args.width), RayLayout("strip", args.width // 4)):
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            image = render(layout, samples=args.samples)
            times.append(time.perf_counter() - t)
        wall = statistics.median(times)
        rays = image.shape[0] * image.shape[1] * args.samples**2
        print(f"{layout.layout} {image.shape[1]}×{image.shape[0]} at {args.samples}×{args.samples}: "
              f"{wall:.2f} s ({rays / wall / 1e6:.2f} M rays/s){'  (target < 30 s)' if layout.layout == 'tb' else ''}")


if __name__ == "__main__":
    main()
