"""Can a coarse space built on the bond graph capture an increment's slow error? (issue 12)

Session 10's two-level solver used a bilinear grid, whose cells cut across cracks, and
cut the residual only ~2.2x per cycle. An aggregation coarse space does not cross a
crack: aggregates are grown over the intact bonds (every bead joins the aggregate of
the first bead within ``hops`` bonds of it), and each aggregate moves rigidly
(translations, optionally its rotation), optionally smoothed once by the Hessian
(smoothed aggregation, ``P = (I - w D^-1 H) P0``).

On kept increment problems of the issue's case (ordered disks, ``Phi`` 2,
``delta_hat`` 0.1, ``f_fr`` 0.01) this measures:

1. **capture**: the increment's displacement ``e = x* - x0`` (``x*`` the engine's
   answer), projected onto the coarse space in the energy norm of the pair Hessian
   ``H`` (clipped to its positive part) at ``x*``. ``captured = 1 - |e - P c|_H^2 /
   |e|_H^2``. A coarse correction can remove at most that share of the error's energy
   in one step;
2. **two-grid cycles**: the engine's FISTA for ``nu`` iterations, then a coarse step
   (the linearised objective on the coarse space: ``H`` plus the friction curvature
   ``f_fr/|d| (I - e e^T)`` of the sliding beads, stuck beads held; accepted where the
   objective ``U + f_fr sum |x - x0|`` falls, halved up to 12 times), until the
   engine's certificate holds. Fine iterations against FISTA's alone, and against
   FISTA restarted every ``nu`` iterations without coarse steps (the control: what the
   cycles' loss of momentum costs by itself);
3. **coarse steps at FISTA's own restarts**: a numpy FISTA with the engine's rules
   (per-bead steps, the friction prox, gradient restart; one neighbour list with a wide
   skin, never rebuilt) takes a coarse step wherever its adaptive restart drops the
   momentum anyway, so no momentum is lost to it. The same FISTA without coarse steps
   is checked against the engine (largest distance of the answers).

Writes ``benchmarks/results/coarse_space.md``.

    python benchmarks/study_coarse_space.py [--beads 10969] [--increments 19 30 61]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem._kernels as K  # noqa: E402
from dem.relax import Contacts, free_rows, relax  # noqa: E402
import _peers  # noqa: E402
from _report import table, write  # noqa: E402
from study_newton import TOL, capture, forces_and_hessian  # noqa: E402

HOPS = (1, 2, 3, 4)
SMOOTH = 0.6      # weight of the one smoothing step (the Jacobi-scaled Hessian)
NU = 20           # FISTA iterations between coarse steps
MAX_FINE = 20_000
WIDE_SKIN = 1.5   # [R_wet] the numpy FISTA's list: wide enough never to need a rebuild


def aggregates(m, bonds, intact, hops):
    """``(M,)`` aggregate of each bead and their count: greedy, in bead order, each new
    aggregate takes the unassigned beads within ``hops`` intact bonds of its seed."""
    b = bonds[intact]
    adj = sparse.coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(m, m))
    adj = (adj + adj.T).tocsr()
    agg = np.full(m, -1)
    n = 0
    for seed in range(m):
        if agg[seed] >= 0:
            continue
        agg[seed] = n
        front = [seed]
        for _ in range(hops):
            nxt = []
            for i in front:
                for j in adj.indices[adj.indptr[i]:adj.indptr[i + 1]]:
                    if agg[j] < 0:
                        agg[j] = n
                        nxt.append(j)
            front = nxt
        n += 1
    return agg, n


def prolongation(x, agg, n, rotations):
    """``(2M, k n)`` rigid motions of the aggregates: 2 translations (+1 rotation about
    the aggregate's centroid)."""
    m = len(x)
    k = 3 if rotations else 2
    cen = np.zeros((n, 2))
    np.add.at(cen, agg, x)
    cen /= np.bincount(agg, minlength=n)[:, None]
    r = x - cen[agg]
    i = np.arange(m)
    rows, cols, vals = [2 * i, 2 * i + 1], [k * agg, k * agg + 1], [np.ones(m), np.ones(m)]
    if rotations:
        rows += [2 * i, 2 * i + 1]
        cols += [k * agg + 2, k * agg + 2]
        vals += [-r[:, 1], r[:, 0]]
    return sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows),
                              np.concatenate(cols))), shape=(2 * m, k * n)).tocsr()


def smoothed(p0, hess, weight):
    if not weight:
        return p0
    diag = hess.diagonal().copy()
    diag[diag <= 0] = 1.0
    return (p0 - weight * sparse.diags(1.0 / diag) @ (hess @ p0)).tocsr()


def _solve(a, b):
    reg = 1e-12 * max(float(abs(a.diagonal()).max()), 1.0)
    return spsolve((a + reg * sparse.identity(a.shape[0])).tocsc(), b)


def captured(e, hess, p):
    """Share of ``e``'s energy ``e^T H e`` that its H-projection onto range(p) holds."""
    c = _solve(p.T @ hess @ p, p.T @ (hess @ e))
    r = e - p @ c
    return 1.0 - float(r @ (hess @ r)) / float(e @ (hess @ e))


def coarse_step(x, x0, radii, contacts, deq, ffr, p0):
    """One coarse correction of ``x`` in place; returns the accepted step length."""
    force, hess = forces_and_hessian(x, radii, contacts, deq, clipped=True)
    s = x - x0
    ns = np.hypot(s[:, 0], s[:, 1])
    slip = ns > 0
    m = len(x)
    e = np.zeros_like(x)
    e[slip] = s[slip] / ns[slip, None]
    g = ffr * e
    curv = np.zeros(m)
    curv[slip] = np.minimum(ffr / ns[slip], 1e6)
    blocks = curv[:, None, None] * (np.eye(2)[None] - e[:, :, None] * e[:, None, :])
    ii = np.repeat(np.arange(m), 4)
    hess = hess + sparse.coo_matrix(
        (blocks.reshape(-1), (2 * ii + np.tile([0, 0, 1, 1], m),
                              2 * ii + np.tile([0, 1, 0, 1], m))), shape=(2 * m, 2 * m))
    hess = hess.tocsr()
    held = sparse.diags(np.repeat(slip, 2).astype(float))  # stuck beads stay
    p = held @ smoothed(held @ p0, hess, SMOOTH)
    d = (p @ _solve(p.T @ hess @ p, p.T @ (force - g).reshape(-1))).reshape(-1, 2)
    j0 = _peers.objective(x, x0, radii, contacts, deq, ffr)
    step = 1.0
    for _ in range(12):
        trial = x + step * d
        if _peers.objective(trial, x0, radii, contacts, deq, ffr) < j0:
            x[:] = trial
            return step
        step *= 0.5
    return 0.0


def fista(x0, radii, contacts, deq, ffr, coarse=None, max_iter=MAX_FINE):
    """FISTA as the engine's kernel runs it, in numpy, with ``coarse(x)`` (in place)
    applied at each adaptive restart; returns (answer, iterations, coarse steps). It
    stops where the mapping norm of the update is below ``TOL`` (the engine then
    certifies it once more at the answer itself)."""
    m = len(x0)
    rows = np.empty(m)
    K.stiffness_bound(x0, radii, contacts.indptr, contacts.nbr, contacts.kind, deq, rows)
    free = rows <= 0
    rows[free] = free_rows(radii[free], deq)
    step = 1.0 / rows
    x, y, force = x0.copy(), x0.copy(), np.empty_like(x0)
    theta, it, n_coarse = 1.0, 0, 0
    while it < max_iter:
        K.csr_forces(y, radii, contacts.indptr, contacts.nbr, contacts.kind, deq, force)
        v = y + step[:, None] * force - x0
        nv = np.hypot(v[:, 0], v[:, 1])
        thr = step * ffr
        xn = x0 + v * np.where(nv > thr, 1.0 - thr / np.maximum(nv, 1e-300), 0.0)[:, None]
        g = (y - xn) / step[:, None]
        it += 1
        if np.hypot(g[:, 0], g[:, 1]).max() < TOL:
            return xn, it, n_coarse
        theta_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * theta * theta))
        beta = (theta - 1.0) / theta_new
        if np.sum((y - xn) * (xn - x)) > 0.0:  # momentum uphill: the engine restarts
            theta_new, beta = 1.0, 0.0
            if coarse is not None:
                coarse(xn)
                n_coarse += 1
        y = xn + beta * (xn - x)
        x, theta = xn, theta_new
    return x, it, n_coarse


def study(prob):
    x0, radii, deq, ffr = prob["x0"], prob["radii"], prob["deq"], prob["ffr"]
    x = x0.copy()
    t = time.perf_counter()
    ref = relax(x, x0.copy(), radii, Contacts(prob["bonds"], prob["intact"], x0, radii),
                deq, ffr, tol=TOL)
    t_ref = time.perf_counter() - t
    xs = x.copy()
    contacts = Contacts(prob["bonds"], prob["intact"], xs, radii)
    _, hess = forces_and_hessian(xs, radii, contacts, deq, clipped=True)
    e = (xs - x0).reshape(-1)
    capture_rows = []
    for hops in HOPS:
        agg, n = aggregates(len(x0), prob["bonds"], prob["intact"], hops)
        shares = [captured(e, hess, smoothed(prolongation(xs, agg, n, rot), hess, w))
                  for rot in (False, True) for w in (0.0, SMOOTH)]
        capture_rows.append((prob["increment"], hops, n, *(f"{v:.3f}" for v in shares)))
    # two-grid cycles with the 2-hop aggregates, rotations, smoothed
    agg, n = aggregates(len(x0), prob["bonds"], prob["intact"], 2)
    x = x0.copy()
    contacts = Contacts(prob["bonds"], prob["intact"], x0, radii)
    fine = cycles = 0
    t = time.perf_counter()
    while True:
        rep = relax(x, x0, radii, contacts, deq, ffr, tol=TOL, max_iter=NU)
        fine += rep.iterations
        if rep.converged or fine >= MAX_FINE:
            break
        coarse_step(x, x0, radii, contacts, deq, ffr, prolongation(x, agg, n, True))
        cycles += 1
    t_cycles = time.perf_counter() - t
    x_cycles = x.copy()
    x = x0.copy()  # the control: the same restarts without the coarse steps
    contacts = Contacts(prob["bonds"], prob["intact"], x0, radii)
    control = 0
    while control < MAX_FINE:
        rep_c = relax(x, x0, radii, contacts, deq, ffr, tol=TOL, max_iter=NU)
        control += rep_c.iterations
        if rep_c.converged:
            break
    cycle_row = (prob["increment"], prob["M"], ref.iterations, f"{t_ref:.2f}", control, fine,
                 cycles, f"{t_cycles:.2f}", rep.converged, f"{np.abs(x_cycles - xs).max():.2e}")
    wide = Contacts(prob["bonds"], prob["intact"], x0, radii, skin=WIDE_SKIN)
    x_np, it_np, _ = fista(x0, radii, wide, deq, ffr)
    restart_rows = [(prob["increment"], "-", it_np, 0, f"{np.abs(x_np - xs).max():.1e}")]
    for hops in HOPS[:3]:
        agg, n = aggregates(len(x0), prob["bonds"], prob["intact"], hops)

        def coarse(z, agg=agg, n=n):
            coarse_step(z, x0, radii, wide, deq, ffr, prolongation(z, agg, n, True))

        x_c, it_c, n_c = fista(x0, radii, wide, deq, ffr, coarse)
        restart_rows.append((prob["increment"], hops, it_c, n_c,
                             f"{np.abs(x_c - xs).max():.1e}"))
    return capture_rows, cycle_row, restart_rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beads", type=int, default=10969)
    ap.add_argument("--increments", type=int, nargs="+", default=[19, 30, 61])
    args = ap.parse_args()
    caps, cycles, restarts = [], [], []
    for prob in capture(args.beads, set(args.increments)):
        c, r, rr = study(prob)
        caps += c
        cycles.append(r)
        restarts += rr
        print(r, rr, flush=True)
    m = cycles[0][1]
    body = (f"Issue 12's case at M = {m} (ordered disk, Phi 2, delta_hat 0.1, f_fr 0.01), "
            f"increments {', '.join(map(str, args.increments))} (1-based; the onset of "
            "sliding is the first).\n\n"
            "## 1. Share of the increment's displacement energy the coarse space holds\n\n"
            "Aggregates grown over intact bonds to `hops`; rigid translations (T) or "
            f"translations and rotations (T+R); smoothed once with weight {SMOOTH:g} or "
            "not. Energy norm of the clipped pair Hessian at the engine's answer.\n\n"
            + table(("increment", "hops", "aggregates", "T", "T, smoothed", "T+R",
                     "T+R, smoothed"), caps)
            + f"\n\n## 2. Two-grid cycles ({NU} FISTA iterations, then one coarse step; "
            "2-hop aggregates, T+R, smoothed)\n\n"
            + table(("increment", "M", "FISTA alone: iterations", "wall [s]",
                     f"FISTA restarted every {NU}", "two-grid: fine iterations",
                     "coarse steps", "wall [s]", "converged",
                     "distance to the FISTA answer [R_wet]"), cycles)
            + "\n\n## 3. Coarse steps at FISTA's own restarts (T+R, smoothed)\n\n"
            f"numpy FISTA with the engine's rules, one neighbour list of skin {WIDE_SKIN:g}; "
            "`hops` - is that FISTA without coarse steps. Distance to the engine's "
            "answer (the engine rebuilds its list, and each rebuild restarts it).\n\n"
            + table(("increment", "hops", "iterations", "coarse steps",
                     "distance to the engine's answer [R_wet]"), restarts))
    write("coarse_space", "An aggregation coarse space for the increment relaxations", body)


if __name__ == "__main__":
    main()
