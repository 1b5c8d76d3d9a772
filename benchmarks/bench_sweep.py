"""Sweep throughput and overhead: local process pool against a Dask LocalCluster.

Usage::

    python benchmarks/bench_sweep.py [--runs 8] [--repeat 3] [--out benchmarks/results/sweep.md]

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

The configurations are timed in round robin, ``--repeat`` rounds, and each figure is
the best of its rounds (the machine may be shared: load drifts). Prints a Markdown
report and writes it to ``--out``.
"""

from __future__ import annotations

import argparse
import logging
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
    """Wall time of one sweep into a fresh catalog, and the mean in-run time [s]."""
    import json

    from compare.sweep import run_sweep

    out = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        t0 = time.perf_counter()
        s = run_sweep(runs, out, workers=workers, scheduler=scheduler, run_fn=run_fn,
                      progress=False)
        wall = time.perf_counter() - t0
        assert s.ok and s.done == len(runs), s.line()
        in_run = [json.loads((out / k / "summary.json").read_text())["wall_s"] for k in s.keys]
        return wall, float(np.mean(in_run))
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="613-bead runs per sweep (default 8)")
    ap.add_argument("--instant-runs", type=int, default=40,
                    help="stand-in runs for the overhead measurement (default 40)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds; each figure is the best of them (default 3)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sweep.md"))
    args = ap.parse_args(argv)

    import dem
    from distributed import LocalCluster

    logging.getLogger("distributed").setLevel(logging.WARNING)

    n, ni = args.runs, args.instant_runs
    load0 = os.getloadavg()
    dem.simulate(_runs(1)[0])  # compile / load the numba cache outside the timings

    def serial():
        t0 = time.perf_counter()
        for p in _runs(n):
            dem.simulate(p)
        return time.perf_counter() - t0

    # Start-up costs paid once per process (fork server) or per cluster, kept apart.
    t0 = time.perf_counter()
    _timed_sweep(_runs(1, offset=10_000), workers=1, run_fn=instant_run)
    t_forkserver = time.perf_counter() - t0
    clusters, t_cluster = {}, {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        clusters[workers] = LocalCluster(n_workers=workers, threads_per_worker=1,
                                         processes=True, dashboard_address=None,
                                         silence_logs=logging.ERROR)
        t_cluster[workers] = time.perf_counter() - t0
        # Warm every worker (imports, numba cache) with one run each.
        _timed_sweep(_runs(workers, offset=20_000), scheduler=clusters[workers].scheduler_address)
    configs = {("local pool", 1): {"workers": 1}, ("local pool", 2): {"workers": 2},
               ("Dask LocalCluster", 1): {"scheduler": clusters[1].scheduler_address},
               ("Dask LocalCluster", 2): {"scheduler": clusters[2].scheduler_address}}
    # Round robin over the configurations, best of the rounds: load from other users of
    # the machine drifts, and this spreads it over all configurations alike.
    best = {"serial": np.inf, **{c: (np.inf, np.nan) for c in configs}}
    best_inst = {c: (np.inf, np.nan) for c in configs}
    try:
        for _ in range(args.repeat):
            best["serial"] = min(best["serial"], serial())
            for c, kw in configs.items():
                best[c] = min(best[c], _timed_sweep(_runs(n), **kw))  # by wall time
                best_inst[c] = min(best_inst[c],
                                   _timed_sweep(_runs(ni), run_fn=instant_run, **kw))
    finally:
        for cluster in clusters.values():
            cluster.close()
    t_serial = best["serial"]
    per_run = t_serial / n
    rows = [(name, w, *best[(name, w)]) for name, w in configs]
    overhead = [(name, w, best_inst[(name, w)][0]) for name, w in configs]
    load1 = os.getloadavg()

    def speedup(kind):
        return best[(kind, 1)][0] / best[(kind, 2)][0]

    def speedup_equal_cost(kind):
        # The speed-up had each run cost the same with 2 workers as with 1: removes the
        # slow-down of the runs themselves by other load, keeps the sweep's own losses.
        return speedup(kind) * best[(kind, 2)][1] / best[(kind, 1)][1]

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
        f"{per_run:.2f} s per run ({60 / per_run:.1f} runs/min). Start-up, not in the "
        f"timings below: local fork server {t_forkserver:.1f} s (once per process: imports "
        f"and warm kernels), Dask LocalCluster {t_cluster[1]:.1f} s / {t_cluster[2]:.1f} s "
        "(1 / 2 workers).",
        "",
        "| back end | workers | wall [s] | runs/min | overhead per run [s] | time in one run [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, workers, wall, in_run in rows:
        # Overhead: wall time beyond the ideal share of the serial compute time.
        ovh = (wall - t_serial / workers) / n * workers
        lines.append(f"| {name} | {workers} | {wall:.2f} | {60 * n / wall:.1f} | {ovh:+.3f} "
                     f"| {in_run:.2f} |")
    lines += [
        "",
        f"Speed-up from 1 to 2 workers: local pool {speedup('local pool'):.2f}x, "
        f"Dask {speedup('Dask LocalCluster'):.2f}x. At equal cost per run (scaled by the "
        f"runs' own time, i.e. what idle cores would give): local pool "
        f"{speedup_equal_cost('local pool'):.2f}x, Dask "
        f"{speedup_equal_cost('Dask LocalCluster'):.2f}x.",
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
        "pool start, pickling, writing "
        "`params.json`, `state.npz`, `summary.json`, the rename, and the table rebuild, "
        "spread over the runs; negative values are timing noise. \"Time in one run\" is "
        "the mean `wall_s` the runs report themselves: when it grows with the worker "
        "count, the workers compete for cores (other load on the machine, or memory "
        "bandwidth), which caps the speed-up whatever the sweep machinery does. Each local "
        "sweep starts "
        "its own pool (workers forked from the warm fork server) inside its wall time; the "
        "Dask workers already run.",
    ]
    report = "\n".join(lines) + "\n"
    print(report)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(report, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
