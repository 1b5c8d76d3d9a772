"""N against packing disorder, from the perfect lattice to the random packing (issue 11.1).

For each disorder level and seed the wet packing is built once (``dem.drying.
build_packing``, timed) and dried at each ``Phi`` (the packing does not depend on
``Phi``). Reports the packing's structure (``dem.packing_stats``), and the mean and sd
over seeds of ``N_u``, ``N_crack`` and the cluster count, a two-point ``Phi`` exponent,
and wall times. The second ``Phi`` is run for the levels in ``SECOND_PHI_LEVELS``
only (two shared cores). Writes the raw rows, as each packing's runs end (a killed
study resumes where it stopped), to ``benchmarks/results/disorder.jsonl`` and the
tables to ``benchmarks/results/disorder.md``.

    nice -n 10 python benchmarks/study_disorder.py               # the study (resumes)
    nice -n 10 python benchmarks/study_disorder.py --jobs 2      # on two cores
    python benchmarks/study_disorder.py --report-only            # re-render the tables
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import RESULTS, table, write  # noqa: E402

PHYSICS = dict(delta_hat=0.1, friction=0.01)
ORDERED_SIZE = dict(disk_radius=30)               # 3259 beads
DISORDERED_SIZE = dict(beads=3259, disordered=True)
# label -> Params fields; ordered levels from the perfect lattice up, then random ones
LEVELS = {
    "perfect lattice": dict(ORDERED_SIZE),
    "lattice p=0.01": dict(ORDERED_SIZE, lattice_polydispersity=0.01),
    "lattice p=0.02": dict(ORDERED_SIZE, lattice_polydispersity=0.02),
    "lattice p=0.05": dict(ORDERED_SIZE, lattice_polydispersity=0.05),
    "lattice p=0.10": dict(ORDERED_SIZE, lattice_polydispersity=0.10),
    "lattice jitter 0.05": dict(ORDERED_SIZE, site_jitter=0.05),
    "lattice jitter 0.1": dict(ORDERED_SIZE, site_jitter=0.1),
    "random jammed": dict(DISORDERED_SIZE),
    "random pendular": dict(DISORDERED_SIZE, preparation="pendular"),
}
STRUCTURE = ("coordination", "interior_coordination", "packing_fraction", "overlap_mean",
             "overlap_std", "overlap_min", "overlap_max", "radius_polydispersity")
OBSERVABLES = ("N_u", "N_crack", "n_clusters")
JSONL = RESULTS / "disorder.jsonl"
# the order the study runs them in, most informative first (a study cut short by the
# machine's load still answers the main question)
PRIORITY = ("perfect lattice", "lattice p=0.02", "lattice p=0.05", "random jammed",
            "random pendular", "lattice p=0.10", "lattice p=0.01", "lattice jitter 0.05",
            "lattice jitter 0.1")
# the levels also dried at the second Phi (the others at the first only)
SECOND_PHI_LEVELS = ("perfect lattice", "lattice p=0.02", "lattice p=0.05", "random jammed",
                     "random pendular")

NOTES = """\
## What "ordered" means for a physical packing

At this point (`Phi` 2, `delta_hat` 0.1, `f_fr` 0.01, 3259 beads) the perfect lattice
is a singular limit, not a reference. A radius scatter of 1.2% (sd/mean, p = 0.02),
well below a real bead batch's several percent, keeps every lattice bond at the start
(coordination 5.87, as the perfect lattice) and moves the crack length by only +10%
(`N_crack` 22.0 ± 0.3 against 20.1), but it changes how the network fails: 45% more
bonds break (about 3330 against 2290), `N_u` halves (10.2 against 20.4), and the
cracks close into about 5 clusters instead of 37. p = 0.05 (2.9%) gives the same
(`N_u` 8.4, `N_crack` 21.7, 2-3 clusters): the response saturates at the smallest
disorder measured, so the outcome does not hinge on the exact scatter of a batch once
it is a percent or more; p = 0.10 (5.8%) loses 13% of the bonds at the start
(coordination 5.10) and gives `N_u` 7.7, `N_crack` 19.5. The random packings (coordination 4.1 jammed, 4.4 pendular)
crack into `N_crack` 15.5 and 15.2, `N_u` 5.8 and 6.4: the pendular re-bonding
changes neither much, and the random packings sit at 0.7 times the disordered
lattice's `N_crack` and 0.55-0.75 times its `N_u`. So "ordered" for a physical packing
should mean a triangular lattice with seeded radius scatter of a few percent
(`lattice_polydispersity` 0.05, sd/mean 2.9%, a typical "monodisperse" batch), judged
over seeds; the perfect lattice stays the idealised limit (the paper's bond-counting
facts). `site_jitter` alone is no disorder in this model: with equal radii the
frictionless relaxation returns the beads to the lattice within 1e-5 (tests), so it
only matters together with polydispersity. Caveats: one parameter point, near crack
onset for the disordered lattices (2-6 clusters), where `N_u` and `N_crack` part
(issue 11, point 3); the quick experiment of the issue (radii ±2% cuts `N_crack` by a
third) was at another centre and is not reproduced here, where `N_crack` barely moves
and the cluster count and `N_u` carry the effect. At `Phi` 3 an interrupted first
pass of this script (same code, its log) gave: perfect lattice `N_u` 11.4, `N_crack`
9.3, 140 clusters; random jammed (3 seeds) `N_u` 4.36 ± 0.03, `N_crack` 4.71 ± 0.11;
random pendular (seed 0) `N_u` 4.71, `N_crack` 4.60; i.e. two-point `Phi` exponents
of `N_crack` -1.9 (perfect lattice) and -2.9 (random jammed), of `N_u` -1.45 and
-0.69 (theory -1.72).

Not measured in the committed pass (stopped by hand after 28 min, with the machine's
load average near 8 on its 2 cores from other work; build and run times above are
wall times under that load, several times a quiet machine's): p = 0.01, site jitter
0.05 and 0.1, and the second `Phi` (rerunning the script resumes and adds them).
"""


def _task(label, seed, phis):
    """Build one packing, dry it at every ``Phi`` in ``phis``; one row per ``Phi``."""
    import dem
    import dem.drying

    fields = dict(LEVELS[label], **PHYSICS, seed=seed)
    t0 = time.perf_counter()
    packing = dem.drying.build_packing(dem.Params(phi=phis[0], **fields))
    build_s = time.perf_counter() - t0
    stats = dem.packing_stats(packing, PHYSICS["delta_hat"])
    real = dem.drying.build_packing
    dem.drying.build_packing = lambda params: packing  # reuse it for every Phi
    rows = []
    try:
        for phi in phis:
            r = dem.simulate(dem.Params(phi=phi, **fields))
            s = r.summary()
            rows.append(dict(level=label, seed=seed, phi=phi, build_s=build_s,
                             run_s=s["wall_s"], converged=s["converged"],
                             **{k: s[k] for k in OBSERVABLES}, **stats))
    finally:
        dem.drying.build_packing = real
    print(f"{label} seed {seed}: built in {build_s:.1f} s, "
          + ", ".join(f"Phi {w['phi']:g}: N_u {w['N_u']:.3g} N_crack {w['N_crack']:.3g} "
                      f"({w['run_s']:.1f} s)" for w in rows), flush=True)
    return rows


def run(phis, seeds, jobs, t0, second_phi_for=SECOND_PHI_LEVELS):
    """Run every (level, seed) not yet in ``JSONL``, appending its rows as it ends (a
    killed study resumes); the first ``Phi`` for every level, the others only for the
    levels in ``second_phi_for`` (to stay within minutes on two shared cores)."""
    done = {(r["level"], r["seed"], r["phi"]) for r in _load() if "level" in r}
    tasks = []
    for label in sorted(LEVELS, key=PRIORITY.index):
        # the perfect lattice has no randomness: the seed does not enter, one run says all
        for seed in range(1) if label == "perfect lattice" else range(seeds):
            todo = [phi for phi in (phis if label in second_phi_for else phis[:1])
                    if (label, seed, phi) not in done]
            if todo:
                tasks.append((label, seed, todo))
    RESULTS.mkdir(exist_ok=True)
    with open(JSONL, "a", encoding="utf-8") as fh:
        def keep(rows):
            for row in rows:
                fh.write(json.dumps(row) + "\n")
            fh.flush()

        if jobs == 1:
            for task in tasks:
                keep(_task(*task))
        else:
            with ProcessPoolExecutor(jobs) as pool:
                for fut in as_completed([pool.submit(_task, *t) for t in tasks]):
                    keep(fut.result())
        fh.write(json.dumps({"session_wall_s": time.perf_counter() - t0, "jobs": jobs})
                 + "\n")
    return _rows_and_wall()


def _load():
    if not JSONL.exists():
        return []
    return [json.loads(x) for x in JSONL.read_text(encoding="utf-8").splitlines() if x]


def _rows_and_wall():
    lines = _load()
    rows = [x for x in lines if "level" in x]
    rows.sort(key=lambda r: (list(LEVELS).index(r["level"]), r["seed"], r["phi"]))
    return rows, sum(x["session_wall_s"] for x in lines if "session_wall_s" in x)


def _ms(v):
    v = np.asarray(v, dtype=float)
    sd = v.std(ddof=1) if len(v) > 1 else 0.0
    return f"{v.mean():.4g} ± {sd:.2g}"


def report(rows, wall):
    phis = sorted({r["phi"] for r in rows})
    by = {}
    for r in rows:
        by.setdefault((r["level"], r["phi"]), []).append(r)
    levels = [lv for lv in LEVELS if (lv, phis[0]) in by]
    first = [by[(lv, phis[0])] for lv in levels]
    structure = table(
        ("packing", "seeds", "M", "Z", "Z interior", "packing fraction", "overlap mean",
         "overlap sd", "overlap min", "overlap max", "radius sd/mean", "build s"),
        [(lv, len(g), g[0]["M"], *(float(np.mean([r[k] for r in g])) for k in STRUCTURE),
          float(np.mean([r["build_s"] for r in g]))) for lv, g in zip(levels, first)])
    n_rows = []
    for lv in levels:
        for phi in phis:
            if (lv, phi) not in by:
                continue
            g = by[(lv, phi)]
            # broken = B0 - B_end, with B_end = 3M - u and u = M sqrt(12/N_u)
            broken = [r["B"] - 3 * r["M"] + r["M"] * math.sqrt(12 / r["N_u"]) for r in g]
            n_rows.append((lv, f"{phi:g}", len(g), *(_ms([r[k] for r in g]) for k in OBSERVABLES),
                           _ms(broken),
                           float(np.mean([r["run_s"] for r in g])),
                           "yes" if all(r["converged"] for r in g) else "NO"))
    observables = table(("packing", "Phi", "seeds", "N_u", "N_crack", "clusters",
                         "broken bonds", "run s",
                         "converged"), n_rows)
    body = [
        f"Every run: `delta_hat` {PHYSICS['delta_hat']}, `friction` {PHYSICS['friction']}, "
        f"`m` 9/4, defaults otherwise; ordered packings `disk_radius` 30 (3259 beads), "
        f"random ones `beads` 3259 (polydispersity 0.1). Mean ± sd over seeds 0..n-1 "
        f"(the perfect lattice has no seed: one run). `N_u = 12 M^2/u^2` with "
        f"`u = 3M - B` counts the bonds missing at the start too; `N_crack` is from the "
        f"crack length (`Result.summary()`). Z = 2B/M at the start; Z interior: beads "
        f"farther than 4 radii inside the convex hull; overlaps `(r_i+r_j-d)/delta_hat` "
        f"of the initial bonds. Total wall time {wall / 60:.1f} min.",
        "## Packings", structure, "## Cracking", observables]
    if len(phis) >= 2:
        lo, hi = phis[0], phis[-1]
        ex = []
        for lv in (lv for lv in levels if (lv, hi) in by):
            cells = []
            for k in ("N_u", "N_crack"):
                a = np.mean([r[k] for r in by[(lv, lo)]])
                b = np.mean([r[k] for r in by[(lv, hi)]])
                cells.append(math.log(b / a) / math.log(hi / lo) if a > 0 and b > 0
                             else float("nan"))
            ex.append((lv, *cells))
        body += [f"## Two-point `Phi` exponent, {lo:g} to {hi:g} (of the seed means; "
                 f"theory -(2m/3 + 2/9) = -1.72)",
                 table(("packing", "N_u", "N_crack"), ex)]
    body.append(NOTES)
    write("disorder", "N against packing disorder (benchmarks/study_disorder.py)",
          "\n\n".join(body))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phi", type=float, nargs="+", default=[2.0, 3.0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--report-only", action="store_true",
                    help=f"re-render the tables from {JSONL.name} without running")
    ap.add_argument("--fresh", action="store_true",
                    help=f"discard {JSONL.name} first (default: resume, skipping the "
                         f"packings it has)")
    args = ap.parse_args(argv)
    if args.fresh and JSONL.exists():
        JSONL.unlink()
    if args.report_only:
        rows, wall = _rows_and_wall()
    else:
        rows, wall = run(args.phi, args.seeds, args.jobs, time.perf_counter())
    report(rows, wall)


if __name__ == "__main__":
    main()
