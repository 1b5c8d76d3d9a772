"""Wall time of ``crackvision.analyze_many`` against worker processes (a report, not a test).

``--images`` synthetic 16-bit micrographs (``voronoi_packing``, bead radius 8 px, 40
cells) written as TIFF files, analysed once in this process (``workers=1``, after one
warm-up image: the numba kernels' load from the disk cache is not counted) and then with 2, 4, ... worker
processes up to the cores available. The first pool of a process starts the fork
server, which imports the analysis and loads its kernels once
(``crackvision/_pool_preload.py``): that
one-time cost is timed on its own (two tiny images), and the rows after it include only
each pool's worker start. Every row's table must equal the sequential one (checked).

    python benchmarks/bench_vision_batch.py [--images 16] [--size 1024]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import table, write  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=int, default=16)
    ap.add_argument("--size", type=int, default=1024)
    args = ap.parse_args(argv)

    import pandas as pd
    import tifffile

    import crackvision
    from crackvision.batch import available_cores
    from crackvision.synthetic import voronoi_packing

    cores = available_cores()
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for i in range(args.images):
            s = voronoi_packing((args.size, args.size), n_cells=40, bead_radius=8, seed=i)
            p = Path(tmp) / f"img{i:03d}.tif"
            tifffile.imwrite(p, s.image)
            paths.append(p)
        crackvision.analyze(paths[0], bead_radius_px=8)  # load the numba kernels here
        t0 = time.perf_counter()
        crackvision.analyze_many(paths[:2], workers=2, bead_radius_px=8)
        start = time.perf_counter() - t0
        rows, ref = [], None
        counts = [1] + [w for w in (2, 4, 8, 16, 32) if w <= cores]
        for w in counts:
            t0 = time.perf_counter()
            df = crackvision.analyze_many(paths, workers=w, bead_radius_px=8)
            wall = time.perf_counter() - t0
            if ref is None:
                ref, base = df, wall
            same = df.drop(columns="error").equals(ref.drop(columns="error"))
            rows.append((w, wall, wall / len(paths), base / wall, "yes" if same else "NO"))
            assert df["error"].isna().all()
        body = (f"{args.images} images of {args.size}x{args.size} px, bead radius 8 px, "
                f"{cores} cores available. First pool of the process (fork server start "
                f"and its one import and kernel load, two images): {start:.3g} s, "
                "not in the rows below.\n\n"
                + table(("workers", "wall s", "s/image", "speed-up", "table equal"), rows))
    write("vision_batch", "crackvision.analyze_many: wall time against workers", body)
    return pd.DataFrame(rows)


if __name__ == "__main__":
    main()
