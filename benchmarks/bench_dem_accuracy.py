"""Benchmark 3: speed against error, over drying resolution, event mode, solver and its
tolerance.

For each case a reference is run at 8x the default drying resolution (``n_steps`` x8,
``max_overlap_step`` /8) and ``tol=1e-9``. Each variant is run on the same packings;
the table gives its mean wall time per run, the error of the ensemble-mean ``u`` and
``N_u = 12 M**2/u**2`` against the reference ensemble mean, and the mean per-run
``|u - u_ref|/u_ref`` (the path error of single runs; static friction makes the path,
and so individual events, depend on every numerical choice, model.md section 8).

Cases: Phi=2 (delta_hat=0.1, f_fr=0.03) and Phi=8.5 (delta_hat=0.3, f_fr=0.004) on
disordered packings of 200 beads (4 seeds), and the ordered paper case (613 beads,
Phi=2, delta_hat=0.1, f_fr=0.05) as single runs. Writes
``benchmarks/results/dem_accuracy.md``. Takes several minutes.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402
from _report import table, write  # noqa: E402

VARIANTS = [
    ("resolution x1/4", dict(res=0.25)),
    ("resolution x1/2", dict(res=0.5)),
    ("default (x1, one, tol 1e-8)", dict(res=1)),
    ("resolution x2", dict(res=2)),
    ("resolution x4", dict(res=4)),
    ("events=batch", dict(res=1, events="batch")),
    ("events=bisection", dict(res=1, events="bisection")),
    ("tol=1e-6", dict(res=1, tol=1e-6)),
    ("tol=1e-7", dict(res=1, tol=1e-7)),
    ("tol=1e-10", dict(res=1, tol=1e-10)),
    ("solver=proximal", dict(res=1, solver="proximal")),
    ("solver=fire", dict(res=1, solver="fire")),
    ("solver=fire, tol=1e-6", dict(res=1, solver="fire", tol=1e-6)),
    ("solver=fire, tol=1e-10", dict(res=1, solver="fire", tol=1e-10)),
]


def _params(base, res=1, **kw):
    return dem.Params(**base, n_steps=max(1, int(round(100 * res))),
                      max_overlap_step=0.1 / res, **kw)


def _runs(packings, base, **kw):
    us, t0 = [], time.process_time()
    for extra in packings:
        r = dem.simulate(_params({**base, **extra}, **kw))
        us.append(r.u)
        m = r.M
    return np.array(us, float), (time.process_time() - t0) / len(packings), m


def case(label, base, packings):
    ref_u, ref_t, m = _runs(packings, base, res=8, tol=1e-9)
    nu = lambda u: 12 * m ** 2 / u ** 2  # noqa: E731
    rows = [(f"reference (x8, tol 1e-9)", ref_t, ref_u.mean(), 0.0, 0.0, 0.0)]
    for name, kw in VARIANTS:
        u, t, _ = _runs(packings, base, **kw)
        rows.append((name, t, u.mean(),
                     100 * (u.mean() / ref_u.mean() - 1),
                     100 * (nu(u.mean()) / nu(ref_u.mean()) - 1),
                     100 * np.mean(np.abs(u / ref_u - 1))))
        print(label, rows[-1], flush=True)
    return (f"## {label}\n\n" + table(("variant", "CPU [s/run]", "mean u", "err mean u [%]",
                                       "err N_u [%]", "mean per-run |du|/u [%]"), rows))


def main():
    t0 = time.perf_counter()
    seeds = [dict(beads=200, disordered=True, seed=s) for s in range(4)]
    parts = [
        case("Phi=2, delta_hat=0.1, f_fr=0.03, disordered M=200 (4 seeds)",
             dict(phi=2.0, delta_hat=0.1, friction=0.03), seeds),
        case("Phi=8.5, delta_hat=0.3, f_fr=0.004, disordered M=200 (4 seeds)",
             dict(phi=8.5, delta_hat=0.3, friction=0.004), seeds),
        case("Paper case: ordered M=613, Phi=2, delta_hat=0.1, f_fr=0.05 (single run)",
             dict(phi=2.0, delta_hat=0.1, friction=0.05), [dict(disk_radius=13)]),
    ]
    body = "\n\n".join(parts)
    body += (f"\n\nResolution xk: n_steps = 100k, max_overlap_step = 0.1/k. Total time "
             f"{time.perf_counter() - t0:.0f} s. Disordered runs include building the "
             "packing (~0.3 s for 200 beads). The paper case is one run of a perfect "
             "lattice, whose crack count is set by the solver's dynamics "
             "(`solver_path.md`); its reference is a FISTA run, so the rows of the other "
             "solvers there hold a path difference as well as an error.")
    write("dem_accuracy", "DEM benchmark 3: speed against error", body)


if __name__ == "__main__":
    main()
