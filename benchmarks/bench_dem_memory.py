"""Benchmark 4: memory is O(M).

Two measures per packing size, each run in a fresh subprocess: the peak of NumPy/Python
allocations traced by ``tracemalloc`` (numba's own scratch arrays come from its runtime
and are not traced), and the growth of the peak resident set size (``ru_maxrss``) over a
warmed-up baseline (imports, numba cache, a tiny run), which sees everything. Writes
``benchmarks/results/dem_memory.md``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import table, write  # noqa: E402

_CHILD = r"""
import json, resource, sys, tracemalloc
sys.path.insert(0, {root!r})
import dem
dem.simulate(dem.Params(phi=1.2, delta_hat=0.1, friction=0.05, disk_radius=2))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
p = dem.Params(phi=1.2, delta_hat=0.1, friction=0.05, disk_radius={radius})
tracemalloc.start()
r = dem.simulate(p)
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base
print(json.dumps(dict(M=r.M, B=r.bonds_initial, traced=peak, rss_kib=rss)))
"""


def main():
    root = str(Path(__file__).resolve().parents[1])
    rows = []
    for radius in (10, 20, 40, 80):
        out = subprocess.run([sys.executable, "-c", _CHILD.format(root=root, radius=radius)],
                             capture_output=True, text=True, check=True).stdout
        d = json.loads(out.strip().splitlines()[-1])
        rows.append((d["M"], d["B"], d["traced"] / 2 ** 20, d["traced"] / d["M"],
                     d["rss_kib"] / 1024, d["rss_kib"] * 1024 / d["M"]))
        print(rows[-1], flush=True)
    body = table(("M", "B0", "peak traced [MiB]", "traced bytes / bead",
                  "peak RSS growth [MiB]", "RSS bytes / bead"), rows)
    body += ("\n\nPhi=1.2 (a short run with a few events), f_fr=0.05, ordered disks of radius "
             "10, 20, 40, 80. Flat bytes per bead means O(M) memory. RSS growth is coarse "
             "for small M (allocator pages, already-mapped memory).")
    write("dem_memory", "DEM benchmark 4: memory against M", body)


if __name__ == "__main__":
    main()
