"""End-to-end speed of ``crackvision.analyze`` against image size (a report, not a test).

Synthetic 16-bit micrographs (``crackvision.synthetic.voronoi_packing``), bead radius
8 px, 60 cells; the generator's time is not counted. Each size is analysed once to
warm up (numba compilation in skan, caches), then timed ``--repeat`` times; the table
gives the best and median wall time, the median CPU time of the process and seconds
per megapixel (of the median wall time).

The **dense case** (``--dense``, on by default) is the issue-15 image: 4096 x 4096,
bead radius 8 px, 400 cells, bead radius given. It is analysed by ``crackvision`` and
by a **naive scikit-image + skan pipeline** of the textbook kind (Otsu packing and
crack masks, Zhang thinning, skan branch lengths with one round of spur pruning,
``skimage.measure.perimeter`` for the outline), side by side: time and L_c error.

Runs on one core (``os.sched_setaffinity`` and ``cv2.setNumThreads(1)``) unless
``--all-cores``. ``--reuse-freed-memory`` first calls
``crackvision.reuse_freed_memory()``, as the ``crackscale`` command and the batch
workers do (a library import does not): run the script with and without it for the
two rows of the results file.

    python benchmarks/bench_vision_speed.py [--sizes 512 1024 2048 4096] [--repeat 3]
        [--no-dense] [--reuse-freed-memory] [--out benchmarks/results/vision_speed.md]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def naive_length(image, bead_radius):
    """L_c [px] by a naive scikit-image + skan pipeline (bright cracks, disk packing)."""
    import skan
    from scipy import ndimage
    from skimage import filters, measure, morphology

    g = image.astype(np.float32)
    coarse = filters.gaussian(g, 2 * bead_radius, preserve_range=True)
    packing = ndimage.binary_fill_holes(coarse < filters.threshold_otsu(coarse))
    lab = measure.label(packing)
    packing = lab == np.argmax(np.bincount(lab.ravel())[1:]) + 1
    smooth = filters.gaussian(g, 1, preserve_range=True)
    inner = ndimage.binary_erosion(packing, iterations=2)
    cracks = (smooth > filters.threshold_otsu(smooth[packing])) & inner
    lab, n = ndimage.label(cracks, structure=np.ones((3, 3)))
    big = np.bincount(lab.ravel()) >= np.pi * bead_radius ** 2  # specks (pores) out
    big[0] = False
    cracks = big[lab]
    skel = morphology.skeletonize(cracks)
    length = 0.0
    if skel.any():
        table = skan.summarize(skan.Skeleton(skel), separator="_")
        spur = (table["branch_type"] == 1) & (table["branch_distance"] < 3 * bead_radius)
        length = float(table.loc[~spur, "branch_distance"].sum())
    return length + float(measure.perimeter(packing))


def _time(fn, repeat):
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return walls, cpus, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[512, 1024, 2048, 4096])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bead-radius", type=float, default=8.0)
    ap.add_argument("--no-dense", action="store_true", help="skip the dense 16-MP case")
    ap.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    ap.add_argument("--reuse-freed-memory", action="store_true",
                    help="call crackvision.reuse_freed_memory() first, as the crackscale "
                         "command does")
    ap.add_argument("--out", help="also write the tables to this markdown file")
    args = ap.parse_args(argv)

    import cv2

    if not args.all_cores:
        if hasattr(os, "sched_setaffinity"):
            os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        cv2.setNumThreads(1)

    import crackvision
    from crackvision.synthetic import voronoi_packing

    allocator = "default allocator"
    if args.reuse_freed_memory:
        allocator = ("reuse_freed_memory()" if crackvision.reuse_freed_memory()
                     else "reuse_freed_memory() unavailable: default allocator")

    lines = []

    def say(text=""):
        print(text, flush=True)
        lines.append(text)

    warm = voronoi_packing((256, 256), n_cells=4, bead_radius=4, seed=0)
    crackvision.analyze(warm.image, bead_radius_px=4)  # compile numba kernels once
    naive_length(warm.image, 4)
    cores = "1 core" if not args.all_cores else f"{os.cpu_count()} cores"
    say(f"{cores}, bead radius {args.bead_radius:g} px, uint16 input, {allocator}, load average "
        f"{os.getloadavg()[0]:.1f}")
    say(f"{'size':>11} {'MP':>6} {'best s':>8} {'median s':>9} {'cpu s':>7} {'s/MP':>6} {'L_c err':>8}")
    rows = []
    R = args.bead_radius
    for n in args.sizes:
        s = voronoi_packing((n, n), n_cells=60, bead_radius=R, seed=1)
        assert s.image.dtype == np.uint16
        crackvision.analyze(s.image, bead_radius_px=R)  # warm-up at this size
        walls, cpus, res = _time(lambda: crackvision.analyze(s.image, bead_radius_px=R), args.repeat)
        mp = n * n / 1e6
        err = res.crack_length_px / s.total_length_px - 1
        med = statistics.median(walls)
        rows.append((n, mp, min(walls), med, med / mp, err))
        say(f"{n:>5}x{n:<5} {mp:6.2f} {min(walls):8.2f} {med:9.2f} {statistics.median(cpus):7.2f} "
            f"{med / mp:6.3f} {err:+8.2%}")
    if not args.no_dense:
        n = 4096
        s = voronoi_packing((n, n), n_cells=400, bead_radius=R, seed=1)
        mp = n * n / 1e6
        say()
        say(f"dense case: {n}x{n}, 400 cells, bead radius {R:g} px given; median of {args.repeat}")
        say(f"{'pipeline':>24} {'median s':>9} {'cpu s':>7} {'s/MP':>6} {'L_c err':>8}")
        for name, fn in (("crackvision.analyze", lambda: crackvision.analyze(
                              s.image, bead_radius_px=R).crack_length_px),
                         ("naive skimage + skan", lambda: naive_length(s.image, R))):
            walls, cpus, length = _time(fn, args.repeat)
            med = statistics.median(walls)
            err = length / s.total_length_px - 1
            rows.append((name, mp, min(walls), med, med / mp, err))
            say(f"{name:>24} {med:9.2f} {statistics.median(cpus):7.2f} {med / mp:6.3f} {err:+8.2%}")
    if args.out:
        from crackvision._fileio import atomic_output

        with atomic_output(args.out) as tmp:
            with open(tmp, "w") as fh:
                fh.write("# crackvision speed (benchmarks/bench_vision_speed.py)\n\n```\n"
                         + "\n".join(lines) + "\n```\n")
    return rows


if __name__ == "__main__":
    main()
