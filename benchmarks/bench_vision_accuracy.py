"""Speed against error for ``crackvision.analyze`` (a report, not a test).

Two sweeps on synthetic Voronoi packings (``crackvision.synthetic``) with known L_c:

1. resolution: pixels per bead radius 2, 4, 8, 16 at fixed geometry in bead radii
   (packing radius 60 R, 30 cells, crack widths 0.25-1 R, at least 1 px; blur 1 px,
   noise 0.02, gradient 0.3);
2. noise: standard deviation 0 ... 0.2 of full scale at 6 px per bead radius.

Each row: mean wall time, mean and worst relative L_c error (boundary included) over
``--seeds`` images, and the mean cluster-count error (detected minus true cells).

    python benchmarks/bench_vision_accuracy.py [--seeds 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _one(ppr, noise, seed, cracks):
    import crackvision
    from crackvision.synthetic import voronoi_packing

    rp = 60 * ppr
    n = int(np.ceil(2 * rp / 0.9))
    width = (max(1.0, 0.25 * ppr), max(1.0, 1.0 * ppr))
    s = voronoi_packing((n, n), n_cells=30, packing_radius=rp, bead_radius=ppr,
                        crack_width=width, cracks=cracks, blur=1.0, noise=noise,
                        gradient=0.3, seed=seed)
    t0 = time.perf_counter()
    res = crackvision.analyze(s.image, bead_radius_px=ppr)
    dt = time.perf_counter() - t0
    return dt, res.crack_length_px / s.total_length_px - 1, res.n_clusters - len(s.seeds), n


def _sweep(label, settings, seeds):
    print(f"\n{label}")
    print(f"{'setting':>22} {'image':>10} {'time s':>7} {'mean err':>9} {'worst err':>10} "
          f"{'d clusters':>11}")
    rows = []
    for name, ppr, noise in settings:
        out = [_one(ppr, noise, 100 + k, ("bright", "dark")[k % 2]) for k in range(seeds)]
        dt = np.mean([o[0] for o in out])
        err = np.array([o[1] for o in out])
        dcl = np.mean([o[2] for o in out])
        worst = err[np.argmax(np.abs(err))]
        rows.append((name, out[0][3], dt, err.mean(), worst, dcl))
        print(f"{name:>22} {out[0][3]:>4}x{out[0][3]:<5} {dt:7.2f} {err.mean():+9.2%} "
              f"{worst:+10.2%} {dcl:+11.1f}", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args(argv)
    import crackvision
    from crackvision.synthetic import voronoi_packing

    crackvision.analyze(voronoi_packing((256, 256), n_cells=4, bead_radius=4, seed=0).image,
                        bead_radius_px=4)  # warm-up
    res = _sweep("resolution (noise 0.02)",
                 [(f"{p} px / bead radius", p, 0.02) for p in (2, 4, 8, 16)], args.seeds)
    noi = _sweep("noise (6 px / bead radius)",
                 [(f"noise {v:g}", 6, v) for v in (0.0, 0.02, 0.05, 0.1, 0.2)], args.seeds)
    return res, noi


if __name__ == "__main__":
    main()
