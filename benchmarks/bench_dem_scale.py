"""Benchmark 2: 10^4 beads at f_fr=0.01 (target < 60 s), and kernel cost at 10^5 beads.

Kernel cost is given in ns per bond per iteration (one force evaluation of every pair)
for: the plain numba bond loop with scatter (``_kernels.net_forces``), the CSR gather
(each pair evaluated from both ends), and one full solver iteration (``prox_solve`` in
its dense mode: forces, prox, momentum, restart test). Writes
``benchmarks/results/dem_scale.md``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402
from dem import _kernels as K  # noqa: E402
from dem.relax import Contacts  # noqa: E402
from _report import table, write  # noqa: E402


def kernel_costs(disk_radius=180):
    pk = dem.lattice_disk(disk_radius, delta_hat=0.1)
    m, b = pk.n_beads, len(pk.bonds)
    rng = np.random.default_rng(0)
    x = pk.positions + rng.normal(0.0, 0.01, pk.positions.shape)
    radii = pk.radii * 0.99
    c = Contacts(pk.bonds, np.ones(b, bool), x, radii)
    bonded = np.ones(b, bool)
    out = np.zeros_like(x)
    deq = 0.09
    rows = []

    def timeit(fn, n=30):
        # Best of 5 CPU-time repeats: the machine is shared, CPU time is the fair figure.
        fn()
        best = np.inf
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(n):
                fn()
            best = min(best, (time.process_time() - t0) / n)
        return best

    t = timeit(lambda: K.net_forces(x, radii, pk.bonds, bonded, deq, out))
    rows.append(("bond loop, scatter (net_forces)", m, b, t * 1e3, t / b * 1e9))
    t = timeit(lambda: K.csr_forces(x, radii, c.indptr, c.nbr, c.kind, deq, out))
    rows.append(("CSR gather, both ends (csr_forces)", m, b, t * 1e3, t / b * 1e9))
    rows_d = np.empty(m)
    K.stiffness_bound(x, radii, c.indptr, c.nbr, c.kind, deq, rows_d)
    steps = 1.0 / rows_d
    seeds = np.arange(m, dtype=np.int64)
    info = np.zeros(4)
    iters = 50

    def solve():
        xx = x.copy()
        K.prox_solve(xx, x, radii, c.indptr, c.nbr, c.kind, c.pairs, c.pair_kind, deq,
                     0.0, steps, 1e-300, iters, True, seeds, c.ref_pos, 1e9, 1e9, info)

    t = timeit(solve, n=1) / iters
    rows.append(("solver iteration, dense (prox_solve)", m, b, t * 1e3, t / b * 1e9))
    return table(("kernel", "M", "bonds", "ms / pass", "ns / bond / iteration"), rows)


def big_run():
    rows = []
    for kw in [dict(beads=10_000)]:
        p = dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, **kw)
        dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=2))
        t0, c0 = time.perf_counter(), time.process_time()
        r = dem.simulate(p)
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        s = r.summary()
        rows.append((s["M"], s["bonds_initial"], s["u"], s["N_u"], s["n_clusters"],
                     s["events"], s["relaxations"], s["iterations"],
                     r.stats["bead_updates"] / max(s["iterations"], 1), wall, cpu,
                     cpu / max(r.stats["bead_updates"], 1) * 1e9))
    return table(("M", "B0", "u", "N_u", "clusters", "events", "relaxations", "iterations",
                  "mean active beads / iteration", "wall [s]", "CPU [s]",
                  "CPU ns / bead update"), rows)


def main():
    body = "## Kernel cost at ~10^5 beads (lattice disk radius 180)\n\n"
    body += kernel_costs()
    print(body, flush=True)
    body += "\n\n## 10^4 beads, Phi=2, delta_hat=0.1, f_fr=0.01 (ordered lattice)\n\n"
    body += big_run()
    write("dem_scale", "DEM benchmark 2: large packings and kernel cost", body)


if __name__ == "__main__":
    main()
