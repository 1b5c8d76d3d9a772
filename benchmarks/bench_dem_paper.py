"""Benchmark 1: the paper's case (613 beads, Phi=2, delta_hat=0.1, f_fr=0.05), converged.

Target: under 0.5 s per run after JIT warm-up. Prints a table and writes
``benchmarks/results/dem_paper.md``. Run: ``python benchmarks/bench_dem_paper.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402
from _report import table, write  # noqa: E402


def main(repeats=5):
    rows = []
    for label, kw in [("ordered, paper case", dict(disk_radius=13)),
                      ("disordered seed 0, M=613", dict(beads=613, disordered=True))]:
        p = dem.Params(phi=2.0, delta_hat=0.1, friction=0.05, **kw)
        t0 = time.perf_counter()
        dem.simulate(p)  # JIT warm-up (numba cache) and, for disordered, packing warm-up
        first = time.perf_counter() - t0
        times, cpu, r = [], [], None
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            r = dem.simulate(p)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        s = r.summary()
        rows.append((label, s["M"], s["bonds_initial"], s["bonds_intact"], s["u"], s["N_u"],
                     s["events"], s["increments"], s["relaxations"], s["iterations"],
                     first, min(times), statistics.median(times), min(cpu)))
    body = table(("case", "M", "B0", "B", "u", "N_u=12M²/u²", "events", "increments",
                  "relaxations", "iterations", "first run [s]", "best wall [s]", "median wall [s]",
                  "best CPU [s]"),
                 rows)
    body += ("\n\nDefaults: volume-linear schedule, n_steps=100, max_overlap_step=0.1, "
             "events='one', criterion='contact_loss', FISTA with restart, tol=1e-8. "
             "'first run' includes numba cache loading (and, for the disordered case, "
             "building the packing, which the later runs also do). The machine is shared "
             "(2 cores, other jobs running), so CPU time is the fairer figure.")
    write("dem_paper", "DEM benchmark 1: the paper's case", body)


if __name__ == "__main__":
    main()
