"""Sweep throughput and overhead: local process pool against a Dask LocalCluster.

Usage::

    python benchmarks/bench_sweep.py [--runs 8] [--repeat 2] [--out benchmarks/results/sweep.md]

What it measures, on a sweep of identical-cost 613-bead runs (ordered lattice disk of
radius 13, the paper's Fig. 2a-c size; the runs differ only in ``seed``, which an ordered
packing ignores, so every run costs the same and speed-ups are not blurred by uneven
tasks):

- ``serial``: ``dem.simulate`` in a loop in this process, no catalog: the compute cost.
- ``local``/``dask`` with 1 and 2 workers: ``run_sweep`` wall time, start of the pool
  included (a Dask cluster is started beforehand, as a user's cluster already runs),
  every run written to a fresh catalog and the run table rebuilt.
- per-run overhead of the machinery alone: the same sweeps with an instant stand-in for
  ``dem.simulate`` (still writing each run directory and the table).

Each figure is the best of ``--repeat`` tries (the machine may be shared). Prints a
Markdown report and writes it to ``--out``.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

BASE = {"phi": 2.0, "delta_hat": 0.1, "friction": 0.05, "disk_radius": 13}


class _InstantResult:
    def __init__(self, params):
        self.params = params

    def summary(self):
        return {"M": 613, "u": 93, "N_u": 12 * 613**2 / 93**2, "bonds_initial": 1746,
                "bonds_intact": 1746, "phi": self.params.phi,
                "delta_hat": self.params.delta_hat, "friction": self.params.friction,
                "m": self.params.m, "H_eff": self.params.H_eff, "wall_s": 0.0}

    def save(self, path):
        np.savez(path, positions=np.zeros((613, 2)))


def instant_run(params, **kwargs):
    """Stand-in for ``dem.simulate`` that costs nothing: isolates the sweep overhead."""
    return _InstantResult(params)


def _runs(n, offset=0):
    import dem

    return [dem.Params(**BASE, seed=offset + k) for k in range(n)]


def _timed_sweep(runs, *, workers=None, scheduler=None, run_fn=None):
    from compare.sweep import run_sweep

    out = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        t0 = time.perf_counter()
        s = run_sweep(runs, out, workers=workers, scheduler=scheduler, run_fn=run_fn,
                      progress=False)
        wall = time.perf_counter() - t0
        assert s.ok and s.done == len(runs), s.line()
        return wall
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _best(fn, repeat):
    return min(fn() for _ in range(repeat))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="613-bead runs per sweep (default 8)")
    ap.add_argument("--instant-runs", type=int, default=40,
                    help="stand-in runs for the overhead measurement (default 40)")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many (default 2)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sweep.md"))
    args = ap.parse_args(argv)

    import dem
    from distributed import LocalCluster

    n, ni = args.runs, args.instant_runs
    load0 = os.getloadavg()
    dem.simulate(_runs(1)[0])  # compile / load the numba cache outside the timings

    def serial():
        t0 = time.perf_counter()
        for p in _runs(n):
            dem.simulate(p)
        return time.perf_counter() - t0

    t_serial = _best(serial, args.repeat)
    per_run = t_serial / n
    rows, overhead = [], []
    for workers in (1, 2):
        wall = _best(lambda: _timed_sweep(_runs(n), workers=workers), args.repeat)
        inst = _best(lambda: _timed_sweep(_runs(ni), workers=workers, run_fn=instant_run),
                     args.repeat)
        rows.append(("local pool", workers, wall))
        overhead.append(("local pool", workers, inst))
    for workers in (1, 2):
        t0 = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:
            t_start = time.perf_counter() - t0
            addr = cluster.scheduler_address
            _timed_sweep(_runs(1, offset=10_000), scheduler=addr)  # warm the workers
            wall = _best(lambda: _timed_sweep(_runs(n), scheduler=addr), args.repeat)
            inst = _best(lambda: _timed_sweep(_runs(ni), scheduler=addr, run_fn=instant_run),
                         args.repeat)
        rows.append((f"Dask LocalCluster (start {t_start:.1f} s, not counted)", workers, wall))
        overhead.append(("Dask LocalCluster", workers, inst))
    load1 = os.getloadavg()

    def speedup(kind):
        w = {k: v for name, k, v in rows if name.startswith(kind)}
        return w[1] / w[2]

    lines = [
        "# Sweep benchmark (`benchmarks/bench_sweep.py`)",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, {platform.system()}; load average "
        f"{load0[0]:.1f} before, {load1[0]:.1f} after (the machine is shared, so timings "
        "are noisy; each figure is the best of "
        f"{args.repeat}).",
        "",
        f"Sweep: {n} runs of 613 beads (lattice disk radius 13, Phi=2, delta_hat=0.1, "
        f"friction=0.05). Serial `dem.simulate` in one process: {t_serial:.2f} s, "
        f"{per_run:.2f} s per run ({60 / per_run:.1f} runs/min).",
        "",
        "| back end | workers | wall [s] | runs/min | overhead per run [s] |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, workers, wall in rows:
        # Overhead: wall time beyond the ideal share of the serial compute time.
        ovh = (wall - t_serial / workers) / n * workers
        lines.append(f"| {name} | {workers} | {wall:.2f} | {60 * n / wall:.1f} | {ovh:+.3f} |")
    lines += [
        "",
        f"Speed-up from 1 to 2 workers: local pool {speedup('local'):.2f}x, "
        f"Dask {speedup('Dask'):.2f}x.",
        "",
        f"Machinery alone ({ni} instant stand-in runs: submit, write the run directory, "
        "rebuild the table):",
        "",
        "| back end | workers | wall [s] | ms per run | runs/min |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, workers, wall in overhead:
        lines.append(f"| {name} | {workers} | {wall:.2f} | {1000 * wall / ni:.1f} | "
                     f"{60 * ni / wall:.0f} |")
    lines += [
        "",
        "Overhead per run in the first table is `(wall - serial/workers) * workers / runs`: "
        "pool start (worker processes importing numpy, numba, dem), pickling, writing "
        "`params.json`, `state.npz`, `summary.json`, the rename, and the table rebuild, "
        "spread over the runs; negative values are timing noise. The local pool's start "
        "is inside its wall time, the Dask cluster's is not.",
    ]
    report = "\n".join(lines) + "\n"
    print(report)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(report, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
