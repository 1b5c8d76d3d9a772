"""Benchmark 4: memory is O(M). Peak traced allocation of a run (tracemalloc) vs M.

Writes ``benchmarks/results/dem_memory.md``.
"""

from __future__ import annotations

import sys
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402
from _report import table, write  # noqa: E402


def main():
    dem.simulate(dem.Params(phi=1.2, delta_hat=0.1, friction=0.05, disk_radius=2))
    rows = []
    for radius in (10, 20, 40, 80):
        p = dem.Params(phi=1.2, delta_hat=0.1, friction=0.05, disk_radius=radius)
        tracemalloc.start()
        r = dem.simulate(p)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows.append((r.M, r.bonds_initial, peak / 2 ** 20, peak / r.M))
    body = table(("M", "B0", "peak traced [MiB]", "bytes per bead"), rows)
    body += ("\n\nPhi=1.2 (a short run with a few events), f_fr=0.05. tracemalloc sees "
             "NumPy allocations, including the solver's scratch arrays allocated by numba "
             "kernels through NumPy; bytes per bead staying flat means O(M) memory.")
    write("dem_memory", "DEM benchmark 4: memory against M", body)


if __name__ == "__main__":
    main()
