"""When should a solver iteration be dense? Wall time against ``dense_div``, same answer.

``prox_solve`` updates every bead (a dense iteration: each pair evaluated once, then
gathered) when more than ``1/dense_div`` of the beads changed, and only the changed
beads and their neighbours (a sparse iteration: each active bead sums its own pairs)
otherwise. Since session 19 the two give the same result bit for bit, so the threshold
is a pure cost knob: this script runs one drying case at several values, checks that
every run has the same positions, bonds and events as the default's, and tabulates wall
time and bead updates. ``dense_div`` 1 is never dense; a huge value is dense wherever
allowed (every bead active or already updated in the call).

    python benchmarks/bench_dense_threshold.py --beads 36295 --divs 1 2 3 4 8
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import dem  # noqa: E402
from _report import table, write  # noqa: E402
from dem import _kernels as K  # noqa: E402
from dem import relax as R  # noqa: E402


def _digest(result):
    h = hashlib.sha1()
    for a in (result.positions, result.intact, result.events.to_numpy()):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def run(beads, divs, threads, repeats):
    params = dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, beads=beads)
    dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=3),
                 threads=threads)  # compile outside the timings
    rows = []
    digests = {}
    try:
        for rep in range(repeats):
            for div in divs:
                R.Workspace.dense_div = div
                t0 = time.perf_counter()
                r = dem.simulate(params, threads=threads)
                wall = time.perf_counter() - t0
                digests.setdefault(div, set()).add(_digest(r))
                rows.append((div, rep, r.M, wall, r.iterations, r.stats["bead_updates"]))
                print(f"dense_div {div} run {rep}: {wall:.1f} s", flush=True)
    finally:
        R.Workspace.dense_div = K.DENSE_DIV
    same = len(set().union(*digests.values())) == 1
    return rows, same


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--beads", type=int, default=36295, help="ordered disk size (default 36295)")
    ap.add_argument("--divs", type=int, nargs="+", default=[1, 2, 3, 4, 8],
                    help="dense_div values (default 1 2 3 4 8; the engine's is "
                         f"{K.DENSE_DIV})")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=2,
                    help="rounds over the values, interleaved (default 2)")
    a = ap.parse_args(argv)
    rows, same = run(a.beads, a.divs, a.threads, a.repeats)
    best = {}
    for div, _, m, wall, its, work in rows:
        if div not in best or wall < best[div][1]:
            best[div] = (m, wall, its, work)
    ref = best[K.DENSE_DIV][1] if K.DENSE_DIV in best else min(b[1] for b in best.values())
    body = table(("dense_div", "M", "best wall [s]", "wall / default", "iterations",
                  "bead updates"),
                 [(d, m, w, w / ref, its, work) for d, (m, w, its, work) in sorted(best.items())])
    body = (f"Issue 12's case (ordered disk, Phi 2, delta_hat 0.1, friction 0.01), "
            f"{a.threads} threads, best of {a.repeats} interleaved rounds.\n\n" + body +
            f"\n\nSame positions, bonds and events in every run: **{'yes' if same else 'NO'}**"
            " (the error of every setting against the default is exactly zero).\n")
    write("dense_threshold", "Solver iterations: dense or sparse (a cost knob)", body)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
