"""End-to-end speed of ``crackvision.analyze`` against image size (a report, not a test).

Synthetic 16-bit micrographs (``crackvision.synthetic.voronoi_packing``), bead radius
8 px, 60 cells; the generator's time is not counted. Each size is analysed once to
warm up (numba compilation in skan, caches), then timed ``--repeat`` times; the table
gives the best and median wall time and seconds per megapixel.

    python benchmarks/bench_vision_speed.py [--sizes 512 1024 2048 4096] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[512, 1024, 2048, 4096])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bead-radius", type=float, default=8.0)
    args = ap.parse_args(argv)

    import crackvision
    from crackvision.synthetic import voronoi_packing

    warm = voronoi_packing((256, 256), n_cells=4, bead_radius=4, seed=0)
    crackvision.analyze(warm.image, bead_radius_px=4)  # compile numba kernels once
    print(f"cores: {os.cpu_count()}, bead radius {args.bead_radius:g} px, uint16 input")
    print(f"{'size':>11} {'MP':>6} {'best s':>8} {'median s':>9} {'s/MP':>6} {'L_c err':>8}")
    rows = []
    for n in args.sizes:
        s = voronoi_packing((n, n), n_cells=60, bead_radius=args.bead_radius, seed=1)
        assert s.image.dtype == np.uint16
        crackvision.analyze(s.image, bead_radius_px=args.bead_radius)  # warm-up at this size
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = crackvision.analyze(s.image, bead_radius_px=args.bead_radius)
            times.append(time.perf_counter() - t0)
        mp = n * n / 1e6
        err = res.crack_length_px / s.total_length_px - 1
        med = statistics.median(times)
        rows.append((n, mp, min(times), med, med / mp, err))
        print(f"{n:>5}x{n:<5} {mp:6.2f} {min(times):8.2f} {med:9.2f} {med / mp:6.3f} {err:+8.2%}",
              flush=True)
    return rows


if __name__ == "__main__":
    main()
