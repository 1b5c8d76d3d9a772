"""Why the relaxation after each drying increment costs what it does (issue 12).

After a profile put ~95% of a run in the relaxations after each radius change (every
bead active, a few hundred FISTA iterations each, more at larger M), this study asks
which lever could cut those iterations. It runs the issue's case (ordered disks,
``Phi`` 2, ``delta_hat`` 0.1, ``f_fr`` 0.01) at two sizes, records the iterations of
every increment relaxation, and keeps a few increments' problems (anchor, radii,
bonds, ``delta_eq``, ``f_fr``, the engine's answer) to solve again:

1. iterations per increment through the drying, at both sizes, and their ratio;
2. a better predictor's ceiling: the engine's solver started from the anchor plus a
   fraction ``f`` of the engine's own answer (``f`` = 0.999 is a predictor with 0.1%
   error, better than any extrapolation from earlier increments);
3. an inertial solver instead of FISTA: ``_peers.prox_fire`` (FIRE 2.0's adaptation,
   friction as in the engine; 1.8-3.6x fewer iterations than ours on the frictionless
   benchmark in ``relax_peers.md``);
4. which equilibrium each solver lands on: the plain proximal gradient (the engine's
   ``solver="proximal"``, no momentum: the overdamped path of beads sliding against
   friction) is the reference, and the table gives each solver's distance to it and
   its objective ``U + f_fr sum |x - x0|`` less the reference's.

Every solve stops on the engine's residual (``tol`` 1e-8). Writes
``benchmarks/results/increment_relaxation.md``.

    python benchmarks/study_increment_relaxation.py [--beads 3259 10969]
        [--increments 20 60 100]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402
import dem.drying as D  # noqa: E402
from dem.relax import Contacts, relax  # noqa: E402
import _peers  # noqa: E402
from _report import table, write  # noqa: E402

CASE = dict(phi=2.0, delta_hat=0.1, friction=0.01)
TOL = 1e-8
FRACTIONS = (0.0, 0.9, 0.99, 0.999)
FIRE_DT = (1.0, 2.0)


def run_and_capture(beads, keep):
    """One drying run; returns (result, per-increment iterations, kept problems)."""
    per_increment, kept = [], {}
    original = D._Run.relax_increment

    def recording(self, drho):
        k = len(per_increment)
        x0, it0 = self.x.copy(), self.iterations
        out = original(self, drho)
        per_increment.append((self.iterations - it0, self.rho))
        if k in keep:
            kept[k] = dict(x0=x0, x=self.x.copy(), radii=self.radii.copy(), bonds=self.bonds,
                           intact=self.intact.copy(), deq=self.p.delta_eq(self.rho),
                           ffr=self.p.friction_at(self.rho), rho=self.rho,
                           iterations=per_increment[-1][0])
        return out

    D._Run.relax_increment = recording
    try:
        res = dem.simulate(dem.Params(beads=beads, **CASE))
    finally:
        D._Run.relax_increment = original
    per_increment = np.array(per_increment)
    return res, per_increment[:, 0].astype(int), per_increment[:, 1], kept


def resolve(problem):
    """The kept problem solved again from other starts and by prox-FIRE."""
    x0, radii, deq, ffr = problem["x0"], problem["radii"], problem["deq"], problem["ffr"]
    answer = problem["x"]
    out = {}
    for f in FRACTIONS:
        x = x0 + f * (answer - x0)
        c = Contacts(problem["bonds"], problem["intact"].copy(), x, radii)
        rep = relax(x, x0.copy(), radii, c, deq, ffr, tol=TOL)
        out[f"f={f:g}"] = (rep.iterations, float(np.abs(x - answer).max()), rep.converged)
    for dt in FIRE_DT:
        x = x0.copy()
        c = Contacts(problem["bonds"], problem["intact"].copy(), x, radii)
        its, _, res = _peers.prox_fire(x, x0, radii, c, deq, ffr, tol=TOL, dt_max=dt)
        out[f"fire dt_max={dt:g}"] = (its, float(np.abs(x - answer).max()), res < TOL)
        out[f"fire dt_max={dt:g} x"] = x
    x = x0.copy()
    c = Contacts(problem["bonds"], problem["intact"].copy(), x, radii)
    rep = relax(x, x0.copy(), radii, c, deq, ffr, tol=TOL, accelerate=False,
                max_iter=5_000_000)
    ref_j = _peers.objective(x, x0, radii, c, deq, ffr)
    out["proximal"] = (rep.iterations, rep.converged)
    for name, z in (("engine", answer), ("fire", out[f"fire dt_max={FIRE_DT[0]:g} x"])):
        out[f"{name} vs proximal"] = (float(np.abs(z - x).max()),
                                      _peers.objective(z, x0, radii, c, deq, ffr) - ref_j)
    moved = np.linalg.norm(answer - x0, axis=1)
    out["moved"] = (float((moved > 0).mean()), float(moved.max()))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beads", type=int, nargs="+", default=[3259, 10969])
    ap.add_argument("--increments", type=int, nargs="+", default=[20, 60, 100])
    args = ap.parse_args(argv)
    dem.simulate(dem.Params(disk_radius=2, **CASE))  # load the engine's kernels first
    runs = {}
    for m in args.beads:
        res, per_inc, rhos, kept = run_and_capture(m, set(args.increments))
        runs[res.M] = (res, per_inc, kept, rhos)
        print(f"M={res.M}: {len(per_inc)} increments, {per_inc.sum()} increment iterations",
              flush=True)
    sizes = sorted(runs)
    body = [f"The issue's case ({', '.join(f'{k}={v:g}' for k, v in CASE.items())}), "
            f"ordered disks, default options, tolerance {TOL:g} everywhere.", ""]

    body += ["## 1. Iterations per increment relaxation through the drying", "",
             "Mean over blocks of 16 increments (the same radii at every size: the drying "
             "schedule does not depend on M).", ""]
    header = ["increments", "rho at the block's end"] + [f"M={m}" for m in sizes]
    if len(sizes) > 1:
        header.append(f"ratio {sizes[-1]}/{sizes[0]}")
    rows = []
    n = min(len(runs[m][1]) for m in sizes)
    for s in range(0, n, 16):
        means = [float(runs[m][1][s:s + 16].mean()) for m in sizes]
        end = min(s + 15, n - 1)
        row = [f"{s}-{end}", f"{runs[sizes[0]][3][end]:.3f}", *[round(v) for v in means]]
        if len(sizes) > 1:
            row.append(round(means[-1] / means[0], 2))
        rows.append(row)
    totals = [int(runs[m][1].sum()) for m in sizes]
    rows.append(["all", "", *totals] + ([round(totals[-1] / totals[0], 2)] if len(sizes) > 1
                                        else []))
    body += [table(header, rows), ""]
    if len(sizes) > 1:
        expo = np.log(totals[-1] / totals[0]) / np.log(sizes[-1] / sizes[0])
        body += [f"Increment iterations grow as M^{expo:.2f} between {sizes[0]} and "
                 f"{sizes[-1]} beads (M^0.5 would be in proportion to the packing's "
                 "diameter).", ""]

    body += ["## 2-3. Kept increments solved again", "",
             "`f`: the engine's solver (FISTA) started from anchor + f x (its own answer); "
             "`f=0` repeats the engine's solve with a freshly built neighbour list (a check: the same iterations, up to a list rebuild's difference). `fire`: `_peers.prox_fire` from the anchor. "
             "`max |dx|`: largest distance to the engine's answer [R_wet]; `moved`: "
             "fraction of beads the engine's answer moved, and the largest move.", ""]
    header = ["M", "increment", "rho", "engine iterations", "moved", "max move [R_wet]"]
    labels = [f"f={f:g}" for f in FRACTIONS] + [f"fire dt_max={dt:g}" for dt in FIRE_DT]
    header += [f"{lab} iterations" for lab in labels] + ["fire max |dx|"]
    rows, paths = [], []
    for m in sizes:
        for k, prob in sorted(runs[m][2].items()):
            r = resolve(prob)
            row = [m, k, f"{prob['rho']:.3f}", prob["iterations"], f"{r['moved'][0]:.3f}", f"{r['moved'][1]:.3g}"]
            for lab in labels:
                its, _, ok = r[lab][:3]
                row.append(f"{its}" + ("" if ok else " (not converged)"))
            row.append(f"{max(r[f'fire dt_max={dt:g}'][1] for dt in FIRE_DT):.1e}")
            rows.append(row)
            its, ok = r["proximal"]
            paths.append([m, k, f"{its}" + ("" if ok else " (not converged)"),
                          *[f"{v:.2g}" for v in r["engine vs proximal"]],
                          *[f"{v:.2g}" for v in r["fire vs proximal"]]])
    body += [table(header, rows), ""]
    body += ["## 4. Which equilibrium: each solver against the overdamped path", "",
             "Reference: the plain proximal gradient (no momentum) from the anchor. "
             "`max |dx|` [R_wet] to it; `dJ`: objective less the reference's [energy] "
             f"(negative: a lower minimum). fire at dt_max {FIRE_DT[0]:g}.", "",
             table(["M", "increment", "proximal iterations", "engine max |dx|", "engine dJ",
                    "fire max |dx|", "fire dJ"], paths), ""]
    write("increment_relaxation", "Issue 12: what the increment relaxations' iterations are made of",
          "\n".join(body))


if __name__ == "__main__":
    main()
