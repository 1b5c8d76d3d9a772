"""Our solver against FIRE 2.0 and scipy L-BFGS on one frictionless bonded packing.

``ours-keep`` is our solver with the momentum carried across neighbour-list rebuilds
(``Params.rebuild_momentum="keep"``); ``ours-fire`` is the engine's inertial solver of
the drying increments (``Params.solver="fire"``: FIRE 2.0's adaptation, each bead's
mass its curvature bound ``D_i``, with the engine's friction prox, rebuilds and
certificate). FIRE 2.0 here never rebuilds its list.

The packing: an ordered lattice disk (~10^5 beads by default), every bond intact,
shrunk by one radius step (rho 1 -> 0.99) and perturbed by seeded noise, then relaxed
at zero friction (the case every minimiser handles) to the same residual, the
largest per-bead force norm below ``tol`` [force]. Reports wall time, iterations,
force evaluations (ours: bead updates / M, since its active set may skip beads) and
the final residual. Writes ``benchmarks/results/relax_peers.md``.

    python benchmarks/bench_relax_peers.py [--disk-radius 166] [--tol 1e-8]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402
from dem.relax import Contacts, relax  # noqa: E402
import _peers  # noqa: E402
from _report import table, write  # noqa: E402


def problem(disk_radius, seed=0, rho=0.99, noise=2e-3):
    """Start positions, radii, bonds and delta_eq of the benchmark packing."""
    pk = dem.lattice_disk(disk_radius, delta_hat=0.1)
    rng = np.random.default_rng(seed)
    x = pk.positions + rng.normal(0.0, noise, pk.positions.shape)
    return x, pk.radii * rho, pk.bonds, 0.1 * rho ** 6.75


def solve_once(name, problem_, tol, lbfgs_max_iter):
    """One solve by ``name`` from the problem's start: (x, iterations, force evaluations,
    note, wall [s], contacts)."""
    xs, rs, bs, ds = problem_
    x = xs.copy()
    c = Contacts(bs, np.ones(len(bs), bool), x, rs)
    t0 = time.perf_counter()
    if name.startswith("ours"):
        rep = relax(x, xs.copy(), rs, c, ds, 0.0, tol=tol, max_iter=10_000_000,
                    keep_momentum=name == "ours-keep", inertial=name == "ours-fire")
        its, evals, note = rep.iterations, rep.work / len(x), (
            "converged" if rep.converged else "NOT converged")
    elif name == "fire2":
        its, evals, _ = _peers.fire2(x, rs, c, ds, tol=tol)
        note = ""
    else:
        its, evals, _, note = _peers.lbfgs(x, rs, c, ds, tol=tol, max_iter=lbfgs_max_iter)
    return x, its, evals, note, time.perf_counter() - t0, c


def run_all(disk_radius, tol, solvers=("ours", "fire2", "lbfgs"), threads=1,
            lbfgs_max_iter=1_000_000, repeat=1):
    """The table. Each solver runs ``repeat`` times, the solvers taking turns (so that
    a slow spell of the machine falls on all of them); the wall time is the fastest
    repeat, and the table gives the slowest too. Iterations and force evaluations do
    not depend on the machine."""
    import numba

    numba.set_num_threads(threads)
    big = problem(disk_radius)
    x0, radii, bonds, deq = big
    small = problem(3)
    for name in solvers:  # compile on a tiny case first
        solve_once(name, small, tol, lbfgs_max_iter)
    walls = {name: [] for name in solvers}
    out_of = {}
    for _ in range(repeat):
        for name in solvers:
            x, its, evals, note, wall, c = solve_once(name, big, tol, lbfgs_max_iter)
            walls[name].append(wall)
            out_of[name] = (x, its, evals, note, c)
    rows, finals = [], {}
    for name in solvers:
        x, its, evals, note, c = out_of[name]
        res = _peers.max_force(x, radii, c, deq)
        finals[name] = x
        rows.append([name, len(x), its, evals, min(walls[name]), res, res < tol, note,
                     max(walls[name])])
    peer = [r for r in rows if r[6] and not r[0].startswith("ours")]
    best = min(r[4] for r in peer) if peer else float("nan")
    ours = next(r for r in rows if r[0] == "ours")
    for r in rows:
        r.insert(5, r[4] / ours[4])
    hdr = ("solver", "M", "iterations", "force evaluations", "wall [s]", "wall / ours",
           "final max |F_i|", "reached tol", "note", "slowest repeat [s]")
    out = table(hdr, [tuple(r) for r in rows])
    # The same minimum? Compare bond overlaps (rigid motions are free at zero friction).
    i, j = bonds.T
    ov = {k: radii[i] + radii[j] - np.linalg.norm(v[i] - v[j], axis=1) for k, v in finals.items()}
    diffs = [(k, float(np.abs(ov[k] - ov["ours"]).max())) for k in ov if k != "ours"]
    out += "\n\nLargest bond-overlap difference to ours [R_wet]: " + ", ".join(
        f"{k} {d:.2e}" for k, d in diffs)
    if np.isfinite(best):
        out += f"\n\nFastest peer that reached the tolerance: {best:.3g} s, " \
               f"{best / ours[4]:.3g} x ours."
        for r in rows:
            if r[0].startswith("ours-") and r[7]:
                out += f" {r[0]}: {r[4]:.3g} s, the fastest peer takes {best / r[4]:.3g} x " \
                       f"its time."
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disk-radius", type=float, default=166)
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--threads", type=int, default=1)
    names = ["ours", "ours-keep", "ours-fire", "fire2", "lbfgs"]
    ap.add_argument("--solvers", nargs="+", default=names, choices=names,
                    help="ours-keep: ours with Params.rebuild_momentum='keep' (the "
                         "momentum carried across neighbour-list rebuilds); ours-fire: "
                         "ours with Params.solver='fire' (the inertial increment solver)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed solves per solver, taking turns; the fastest is reported")
    ap.add_argument("--lbfgs-max-iter", type=int, default=1_000_000,
                    help="cap on L-BFGS iterations (its per-iteration cost is large)")
    args = ap.parse_args()
    body = (f"Lattice disk of radius {args.disk_radius:g} spacings, delta_hat 0.1, radius "
            f"step rho 1 -> 0.99, position noise 2e-3 (seed 0), zero friction, tolerance "
            f"{args.tol:g} on max_i |F_i|, {args.threads} thread(s). Force evaluations of "
            f"ours: bead updates / M (its active set skips beads at rest). Wall time: the "
            f"fastest of {args.repeat} solves, the solvers taking turns.\n\n")
    if args.lbfgs_max_iter < 1_000_000:
        body += f"L-BFGS capped at {args.lbfgs_max_iter} iterations.\n\n"
    body += run_all(args.disk_radius, args.tol, solvers=args.solvers, threads=args.threads,
                    lbfgs_max_iter=args.lbfgs_max_iter, repeat=args.repeat)
    name = "relax_peers" if args.disk_radius == 166 else f"relax_peers_r{args.disk_radius:g}"
    write(name, "Relaxation: our solver against FIRE 2.0 and L-BFGS", body)


if __name__ == "__main__":
    main()
