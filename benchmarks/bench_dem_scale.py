"""Benchmark 2: cost of one drying run against the bead count M, and kernel cost.

The case of issue 12: ordered lattice disks, Phi=2, delta_hat=0.1, f_fr=0.01, default
options. Each run is a fresh subprocess (so its peak memory is its own) that prints
one JSON line: wall and CPU time, events, relaxations, iterations, peak RSS. Runs are
appended to ``benchmarks/results/dem_scale_runs.jsonl`` as they finish, so a long
session can be split; ``--report`` writes ``benchmarks/results/dem_scale.md`` from
them (cost exponents, memory per bead, 1 against 2 threads, today's engine against
the new one when ``--baseline DIR`` runs were made: DIR is an exported tree of the
old engine put first on ``PYTHONPATH``).

    python benchmarks/bench_dem_scale.py --beads 613 3259 10969 --threads 1
    python benchmarks/bench_dem_scale.py --beads 613 3259 --baseline /tmp/base
    python benchmarks/bench_dem_scale.py --beads 10969 99943 --threads 2 \
        --param rebuild_momentum=keep
    python benchmarks/bench_dem_scale.py --report

``--param FIELD=VALUE`` runs the current engine with a ``dem.Params`` option changed;
such runs are labelled by the option (e.g. ``rebuild_momentum=keep``) and reported
against the default's in "Engine versions on one machine".

Wall time on a shared machine depends on the load (recorded with every run); CPU time
is the fairer figure and is given beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from _report import param_overrides, table, write  # noqa: E402

RUNS = HERE / "results" / "dem_scale_runs.jsonl"
PHYSICS = dict(phi=2.0, delta_hat=0.1, friction=0.01)

_CHILD = r"""
import json, os, resource, sys, time
import dem
kw = json.loads(sys.argv[1])
th = kw.pop("threads")
extra = {} if th is None else {"threads": th}
dem.simulate(dem.Params(disk_radius=2, **kw["physics"]), **extra)  # load the kernels
p = dem.Params(beads=kw["beads"], **kw["physics"])
load = os.getloadavg()[0]
t0, c0 = time.perf_counter(), time.process_time()
r = dem.simulate(p, **extra)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
run_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # before the summary
# The run's own figures first (a long run's summary can take minutes), then the record.
print(json.dumps({"stage": "run", "wall_s": wall, "cpu_s": cpu, "peak_rss_run_mb": run_peak,
                  "max_residual": r.stats["max_residual"],
                  "unconverged": r.stats["unconverged"]}), flush=True)
t_sum = time.perf_counter()
s = r.summary()
t_sum = time.perf_counter() - t_sum
print(json.dumps({"M": s["M"], "beads": kw["beads"], "threads": th, "wall_s": wall,
                  "cpu_s": cpu, "events": s["events"], "relaxations": s["relaxations"],
                  "iterations": s["iterations"], "increments": s["increments"],
                  "bead_updates": r.stats["bead_updates"], "u": s["u"], "N_u": s["N_u"],
                  "max_residual": r.stats["max_residual"],
                  "unconverged": r.stats["unconverged"],
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "peak_rss_run_mb": run_peak, "summary_s": t_sum,
                  "load_start": load, "load_end": os.getloadavg()[0],
                  "engine": os.path.dirname(dem.__file__)}))
"""


def run_case(beads, threads, baseline=None, kind=None, options=None):
    """One run in a subprocess; returns its JSON record (also appended to RUNS).

    ``kind`` labels the engine of ``baseline`` when it is not the tree before issue 12
    (``"today"``, the default there): e.g. an earlier session's engine, which has
    threads, for a same-machine comparison (section "Engine versions on one machine").
    ``options`` (a dict of ``dem.Params`` fields) changes the case; the run is then
    labelled ``FIELD=VALUE,...`` unless ``kind`` says otherwise.
    """
    options = dict(options or {})
    env = dict(os.environ)
    engine = kind or (",".join(f"{k}={v}" for k, v in sorted(options.items())) if options
                      else "today" if baseline else "new")
    if baseline:
        env["PYTHONPATH"] = str(baseline) + os.pathsep + env.get("PYTHONPATH", "")
        if engine == "today":
            threads = None  # today's engine has no threads keyword (single-threaded)
    arg = json.dumps({"beads": beads, "threads": threads, "physics": {**PHYSICS, **options}})
    out = subprocess.run([sys.executable, "-c", _CHILD, arg], env=env, check=True,
                         capture_output=True, text=True,
                         cwd=baseline or str(HERE.parent)).stdout
    rec = json.loads(out.strip().splitlines()[-1])
    rec["engine_kind"] = engine
    rec["date"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    RUNS.parent.mkdir(exist_ok=True)
    with open(RUNS, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec) + "\n")
    print(rec, flush=True)
    return rec


def kernel_costs(disk_radius=180):
    """ns per bond for one force pass and one dense solver iteration (~10^5 beads)."""
    import numba
    import numpy as np

    import dem
    from dem import _kernels as K
    from dem.relax import Contacts, Workspace

    pk = dem.lattice_disk(disk_radius, delta_hat=0.1)
    m, b = pk.n_beads, len(pk.bonds)
    rng = np.random.default_rng(0)
    x = pk.positions + rng.normal(0.0, 0.01, pk.positions.shape)
    radii = pk.radii * 0.99
    c = Contacts(pk.bonds, np.ones(b, bool), x, radii)
    bonded = np.ones(b, bool)
    out = np.zeros_like(x)
    deq = 0.09

    def timeit(fn, n=20):
        fn()
        best = np.inf
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            best = min(best, (time.perf_counter() - t0) / n)
        return best

    rows = []
    t = timeit(lambda: K.net_forces(x, radii, pk.bonds, bonded, deq, out))
    rows.append(("bond loop, scatter (net_forces)", 1, m, b, t * 1e3, t / b * 1e9))
    t = timeit(lambda: K.csr_forces(x, radii, c.indptr, c.nbr, c.kind, deq, out))
    rows.append(("CSR gather, both ends (csr_forces)", 1, m, b, t * 1e3, t / b * 1e9))
    rows_d = np.empty(m)
    K.stiffness_bound(x, radii, c.indptr, c.nbr, c.kind, deq, rows_d)
    steps = 1.0 / rows_d
    seeds = np.arange(m, dtype=np.int64)
    ws = Workspace(m)
    iters = 30
    before = numba.get_num_threads()
    for th in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        numba.set_num_threads(th)

        def pair_gather():
            K._dense_forces(x, radii, c.indptr, c.pairs, c.pair_kind, c.slot_ref, 1.0 / deq,
                            c.pair_force, out)

        t = timeit(pair_gather)
        rows.append(("pairs once, then gather (_dense_forces)", th, m, b, t * 1e3,
                     t / b * 1e9))

        def solve():
            xx = x.copy()
            ws.solve(xx, x, radii, c, deq, 0.0, steps, 1e-300, iters, True, seeds, 1e9,
                     False)

        t = timeit(solve, n=1) / iters
        rows.append(("solver iteration, dense (prox_solve)", th, m, b, t * 1e3, t / b * 1e9))
    numba.set_num_threads(before)
    return table(("kernel", "threads", "M", "bonds", "ms / pass", "ns / bond"), rows)


def _load_runs():
    if not RUNS.exists():
        return []
    return [json.loads(line) for line in open(RUNS, encoding="utf-8") if line.strip()]


def _latest(runs, kind, threads):
    """Latest record per M for one engine and thread count."""
    out = {}
    for r in runs:
        if r["engine_kind"] == kind and (kind == "today" or r["threads"] == threads):
            out[r["M"]] = r
    return out


def _when(r):
    return time.mktime(time.strptime(r["date"], "%Y-%m-%d %H:%M UTC"))


def _partner(runs, today_run):
    """The new engine's 1-thread run at the same M nearest in time to a run of today's
    engine: the back-to-back partner, in the same machine state."""
    same = [r for r in runs if r["engine_kind"] == "new" and r["threads"] == 1
            and r["M"] == today_run["M"]]
    return min(same, key=lambda r: abs(_when(r) - _when(today_run))) if same else None


def _exponent(a, b, key):
    return math.log(b[key] / a[key]) / math.log(b["M"] / a["M"])


def report(issue_note=""):
    runs = _load_runs()
    body = ""
    new1 = _latest(runs, "new", 1)
    today = _latest(runs, "today", None)
    hdr = ("M", "wall [s]", "CPU [s]", "events", "relaxations", "iterations",
           "bead updates / (M x increments)", "peak RSS [MB]", "load avg", "max residual")

    def rows_of(d):
        return [(r["M"], r["wall_s"], r["cpu_s"], r["events"], r["relaxations"],
                 r["iterations"], r["bead_updates"] / (r["M"] * max(r["increments"], 1)),
                 r["peak_rss_mb"], f"{r['load_start']:.1f}-{r['load_end']:.1f}",
                 r["max_residual"]) for _, r in sorted(d.items())]

    body += ("## The issue's case, new engine, 1 thread\n\nOrdered lattice disks, Phi=2, "
             "delta_hat=0.1, f_fr=0.01, default options. Each run a fresh process.\n\n")
    body += table(hdr, rows_of(new1)) + "\n"
    ms = sorted(new1)
    if len(ms) >= 2:
        body += "\nCost exponents d ln t / d ln M (new engine, 1 thread):\n\n"
        ex = []
        for a, b in zip(ms, ms[1:]):
            ex.append((f"{a} -> {b}", _exponent(new1[a], new1[b], "wall_s"),
                       _exponent(new1[a], new1[b], "cpu_s"),
                       _exponent(new1[a], new1[b], "iterations")))
        body += table(("M range", "wall", "CPU", "iterations"), ex) + "\n"
        # The two largest runs: the fixed part (interpreter, numba, kernels loaded from
        # the cache; a run that compiled them peaks higher) cancels.
        big, small = new1[ms[-1]], new1[ms[-2]]
        per_bead = (big["peak_rss_mb"] - small["peak_rss_mb"]) * 1024 * 1024 / (
            big["M"] - small["M"])
        body += (f"\nMemory: peak RSS {big['peak_rss_mb']:.0f} MB at M={big['M']}, "
                 f"{small['peak_rss_mb']:.0f} MB at M={small['M']}: {per_bead:.0f} bytes "
                 f"per additional bead.\n")
    if today:
        body += ("\n## Today's engine against the new one, back to back\n\nSame machine "
                 "state (each pair of rows run one after the other); today's engine is "
                 "the tree before issue 12, single-threaded.\n\n")
        rows = []
        for m in sorted(today):
            n = _partner(runs, today[m])
            if n is not None:
                t = today[m]
                rows.append((m, t["wall_s"], n["wall_s"], t["cpu_s"], n["cpu_s"],
                             t["cpu_s"] / n["cpu_s"], t["events"], n["events"],
                             t["iterations"], n["iterations"]))
        body += table(("M", "wall today [s]", "wall new [s]", "CPU today [s]", "CPU new [s]",
                       "CPU speed-up", "events today", "events new", "iterations today",
                       "iterations new"), rows) + "\n"
    new2 = _latest(runs, "new", 2)
    # Runs since session 10 also record the peak before the result's summary (the
    # crack observables' post-processing), i.e. the engine's own.
    for label, d in (("1 thread", new1), ("2 threads", new2)):
        ms_run = sorted(m for m, r in d.items() if "peak_rss_run_mb" in r)
        if len(ms_run) >= 2:
            big, small = d[ms_run[-1]], d[ms_run[-2]]
            per = (big["peak_rss_run_mb"] - small["peak_rss_run_mb"]) * 1024 * 1024 / (
                big["M"] - small["M"])
            body += (f"\nMemory of the run alone ({label}, peak before the summary): "
                     f"{big['peak_rss_run_mb']:.0f} MB at M={big['M']}, "
                     f"{small['peak_rss_run_mb']:.0f} MB at M={small['M']}: {per:.0f} bytes "
                     f"per additional bead (with the summary: {big['peak_rss_mb']:.0f} and "
                     f"{small['peak_rss_mb']:.0f} MB).\n")
    if new2:
        body += "\n## 1 against 2 threads (new engine)\n\n"
        rows = []
        for m in sorted(new2):
            b = new2[m]
            if m in new1:
                a = new1[m]
                rows.append((m, a["wall_s"], b["wall_s"], a["cpu_s"], b["cpu_s"],
                             a["wall_s"] / b["wall_s"],
                             "yes" if (a["events"], a["iterations"], a["u"]) ==
                             (b["events"], b["iterations"], b["u"]) else "NO",
                             f"{b['load_start']:.1f}"))
            else:  # only run threaded (the largest packings)
                rows.append((m, "-", b["wall_s"], "-", b["cpu_s"], "-", "-",
                             f"{b['load_start']:.1f}"))
        body += table(("M", "wall 1 thr [s]", "wall 2 thr [s]", "CPU 1 thr [s]",
                       "CPU 2 thr [s]", "wall speed-up", "same events/iterations/u",
                       "load avg"), rows) + "\n"
    others = sorted({r["engine_kind"] for r in runs} - {"new", "today"})
    if others:
        body += ("\n## Engine versions on one machine\n\nEach earlier engine (an exported "
                 "tree, labelled by the commit it was taken from) against the latest run "
                 "of the new one at the same M and thread count; `same path`: the same "
                 "events, iterations and u.\n\n")
        rows = []
        for kind in others:
            for th in (1, 2):
                new_th = _latest(runs, "new", th)
                for m, r in sorted(_latest(runs, kind, th).items()):
                    n = new_th.get(m)
                    if n is None:
                        continue
                    rows.append((kind, th, m, r["wall_s"], n["wall_s"],
                                 r["wall_s"] / n["wall_s"], r["bead_updates"],
                                 n["bead_updates"], r["date"], n["date"],
                                 "yes" if (r["events"], r["iterations"], r["u"]) ==
                                 (n["events"], n["iterations"], n["u"]) else "no"))
        body += table(("engine", "threads", "M", "wall then [s]", "wall new [s]",
                       "speed-up", "bead updates then", "bead updates new", "run then",
                       "run new", "same path"), rows) + "\n"
    body += issue_note
    return body


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beads", type=int, nargs="*", default=[])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--baseline", help="exported tree of today's engine (runs it instead)")
    ap.add_argument("--kind", help="label of the --baseline engine when it is not the "
                    "tree before issue 12 (e.g. the commit it was exported from)")
    ap.add_argument("--param", action="append", default=[], metavar="FIELD=VALUE",
                    help="run with a dem.Params option changed (e.g. "
                         "rebuild_momentum=keep); repeatable")
    ap.add_argument("--kernels", action="store_true", help="time the kernels too")
    ap.add_argument("--report", action="store_true", help="write dem_scale.md from the runs")
    ap.add_argument("--note", default="", help="markdown file appended to the report")
    args = ap.parse_args()
    for m in args.beads:
        run_case(m, args.threads, args.baseline, args.kind,
                 param_overrides(args.param))
    if args.report:
        body = report(Path(args.note).read_text() if args.note else "")
        if args.kernels:
            body = "## Kernel cost at ~10^5 beads (lattice disk radius 180)\n\n" + \
                kernel_costs() + "\n\n" + body
        write("dem_scale", "DEM benchmark 2: cost against the bead count", body)


if __name__ == "__main__":
    main()
