"""Can Newton steps finish an increment relaxation? A lever study for issue 12.

The increment relaxations are ~95% of a run, and their FISTA iterations grow with the
packing (``increment_relaxation.md``: 25-45 iterations per decade of residual at the
end, the long-wavelength contraction). A second-order method converges in a number of
steps that does not depend on the conditioning, once the stick/slip set is settled.
This study measures, on kept increment problems of the issue's case (ordered disks,
``Phi`` 2, ``delta_hat`` 0.1, ``f_fr`` 0.01; the problem of one increment in the dense
regime, where 99% of the beads slide):

1. how many of FISTA's iterations go to each decade of the residual (the engine's own
   solver, ``dem.relax``, stopped at each tolerance: its path is deterministic, so each
   count is where the full run passes that residual);
2. a semismooth Newton method on the proximal-gradient fixed point
   ``R(x) = x - prox(x + T F(x)) = 0``, started where FISTA reaches a switch residual:
   - beads the prox leaves at their anchor are held there;
   - the sliding beads solve ``(H + f_fr / |d+| (I - e e^T)) dx = -P^-1 G``, with ``H``
     the pair Hessian, ``d+`` the prox displacement and ``e`` its direction. This is
     the generalised Jacobian of ``R``, reduced to a symmetric system;
   - the step is accepted where the objective ``U + f_fr sum |x - x0|`` does not rise
     (halved up to twice). Otherwise it is damped, ``H + mu |diag H|``, with ``mu``
     from 1e-3 to 1;
   - the linear systems are solved by SuperLU (``scipy.sparse.linalg.spsolve``), the
     reference that an O(M) solver would have to match;
3. the same with the Hessian clipped to its positive part (negative bond stiffness and
   compressive tangential terms set to zero, a Gauss-Newton-like model that is always
   positive semi-definite);
4. which equilibrium each lands on: the largest distance to the engine's answer and the
   objective against the engine's.

Every solve stops on the engine's residual (max gradient-mapping norm below ``tol``
1e-8). Writes ``benchmarks/results/newton_tail.md``.

    python benchmarks/study_newton.py [--beads 3259 10969 99943] [--increment 30]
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

import dem  # noqa: E402
import dem._kernels as K  # noqa: E402
import dem.drying as D  # noqa: E402
from dem.relax import Contacts, relax  # noqa: E402
import _peers  # noqa: E402
from _report import table, write  # noqa: E402

CASE = dict(phi=2.0, delta_hat=0.1, friction=0.01)
TOL = 1e-8
MILESTONES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
SWITCHES = (1e-3,)
DAMPING = (0.0, 1e-3, 1e-2, 1e-1, 1.0)
MAX_STEPS = 20


def capture(beads: int, increments) -> list[dict]:
    """The relaxation problems of the drying increments ``increments`` (1-based) of the
    case, from one run: each anchored at the state after the increment before."""
    p = dem.Params(beads=beads, **CASE)
    schedule = D.drying_schedule(p)
    run = D._Run(p, D.build_packing(p), "local")
    run.relax(run.x)
    run.break_until_stable()
    out = []
    for k in range(1, max(increments) + 1):
        if k in increments:
            rho = float(schedule[k - 1])
            out.append(dict(x0=run.x.copy(), radii=run.wet * rho, bonds=run.bonds,
                            intact=run.intact.copy(), deq=float(p.delta_eq(rho)),
                            ffr=float(p.friction_at(rho)), M=len(run.x), increment=k))
        run.step_index = k
        run.advance(float(schedule[k - 1]))
    return out


def _pair_geometry(x, radii, contacts, delta_eq):
    """Per listed pair: beads, unit normal, distance, force F (repulsive > 0, the
    engine's pair law, ``dem._kernels``), stiffness ``k = dF/d delta``, and whether the
    beads touch."""
    i, j = contacts.pairs[:, 0], contacts.pairs[:, 1]
    dx = x[i] - x[j]
    d = np.hypot(dx[:, 0], dx[:, 1])
    force = np.empty(len(i))
    K.pair_forces(x, radii, contacts.pairs, contacts.pair_kind.astype(np.bool_), delta_eq,
                  force, np.empty(len(i)))
    rsum = radii[i] + radii[j]
    on = rsum - d > 0
    sq = np.sqrt(np.where(on, rsum - d, 0.0))
    inv_sq = np.divide(1.0, sq, out=np.zeros_like(sq), where=sq > 0)
    bond = contacts.pair_kind.astype(float)
    sr = np.sqrt(radii[i] * radii[j] / rsum)
    stiffness = np.where(on, sr * (1.5 * sq / delta_eq - 0.5 * bond * inv_sq), 0.0)
    return i, j, dx / d[:, None], d, force, stiffness, on


#: The increment's objective ``U(x) + f_fr sum_i |x_i - x0_i|`` [energy], from the
#: engine's pair law (the peers' benchmark's).
objective = _peers.objective


def forces_and_hessian(x, radii, contacts, delta_eq, *, clipped=False):
    """Net forces ``(M, 2)`` and the pair Hessian of ``U`` as a ``(2M, 2M)`` CSR matrix.

    A pair's block on bead i is ``k n n^T - (F/d) (I - n n^T)`` (``-`` that on the pair's
    off-diagonal blocks). ``clipped``: ``k`` and ``-F/d`` at least 0 (positive
    semi-definite)."""
    m = len(x)
    i, j, n, d, f, k, on = _pair_geometry(x, radii, contacts, delta_eq)
    force = np.zeros_like(x)
    K.csr_forces(x, radii, contacts.indptr, contacts.nbr, contacts.kind, delta_eq, force)
    tangential = -f / d
    if clipped:
        k, tangential = np.maximum(k, 0.0), np.maximum(tangential, 0.0)
    i, j, n, k, tangential = i[on], j[on], n[on], k[on], tangential[on]
    nn = n[:, :, None] * n[:, None, :]
    block = k[:, None, None] * nn + tangential[:, None, None] * (np.eye(2) - nn)
    rows, cols, vals = [], [], []
    for a, b, sign in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
        for r in range(2):
            for s in range(2):
                rows.append(2 * a + r)
                cols.append(2 * b + s)
                vals.append(sign * block[:, r, s])
    hess = sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows),
                              np.concatenate(cols))), shape=(2 * m, 2 * m)).tocsr()
    return force, hess


def _steps(x, radii, contacts, delta_eq):
    rows = np.empty(len(x))
    K.stiffness_bound(x, radii, contacts.indptr, contacts.nbr, contacts.kind, delta_eq, rows)
    rows[rows <= 0] = 1.0
    return 1.0 / rows


def semismooth_newton(prob, *, switch, clipped=False, max_steps=MAX_STEPS):
    """FISTA until the residual is below ``switch``, then semismooth Newton steps.

    Returns a dict: FISTA iterations, Newton steps, damped steps, residual per step,
    final state, wall and linear-solve times [s]."""
    x0, radii, deq, ffr = prob["x0"], prob["radii"], prob["deq"], prob["ffr"]
    x = x0.copy()
    c = Contacts(prob["bonds"], prob["intact"].copy(), x, radii)
    t0 = time.perf_counter()
    fista = relax(x, x0, radii, c, deq, ffr, tol=switch).iterations
    steps = damped = 0
    t_solve = 0.0
    history = []
    while True:
        t = _steps(x, radii, c, deq)
        force, hess = forces_and_hessian(x, radii, c, deq, clipped=clipped)
        v = x + t[:, None] * force - x0
        nv = np.hypot(v[:, 0], v[:, 1])
        thr = t * ffr
        slide = nv > thr
        xp = x0.copy()
        xp[slide] = x0[slide] + v[slide] * (1.0 - thr[slide] / nv[slide])[:, None]
        g_map = (x - xp) / t[:, None]
        res = float(np.hypot(g_map[:, 0], g_map[:, 1]).max())
        history.append(res)
        if res < TOL or steps >= max_steps:
            break
        # Held beads step to their anchor; the sliding ones solve the reduced system.
        dx = np.where(slide[:, None], 0.0, x0 - x)
        e = np.zeros_like(x)
        e[slide] = v[slide] / nv[slide, None]
        d_plus = nv - thr
        fb = np.flatnonzero(slide)
        ee = e[fb][:, :, None] * e[fb][:, None, :]
        fric = (ffr / d_plus[fb])[:, None, None] * (np.eye(2) - ee)
        rr = np.concatenate([2 * fb, 2 * fb, 2 * fb + 1, 2 * fb + 1])
        cc = np.concatenate([2 * fb, 2 * fb + 1, 2 * fb, 2 * fb + 1])
        fv = np.concatenate([fric[:, 0, 0], fric[:, 0, 1], fric[:, 1, 0], fric[:, 1, 1]])
        jac = hess + sparse.csr_matrix((fv, (rr, cc)), shape=hess.shape)
        # Right-hand side -P^-1 G: P^-1 scales G's part across e by |v| / |d+|.
        along = (g_map * e).sum(axis=1)[:, None] * e
        rhs_b = along.copy()
        rhs_b[slide] += (g_map[slide] - along[slide]) * (nv[slide] / d_plus[slide])[:, None]
        free = np.flatnonzero(np.repeat(slide, 2))
        held = np.flatnonzero(~np.repeat(slide, 2))
        rhs = -rhs_b.ravel()[free] - jac[free][:, held] @ dx.ravel()[held]
        a_ff = jac[free][:, free].tocsc()
        diag = np.abs(a_ff.diagonal())
        e0 = objective(x, x0, radii, c, deq, ffr)
        accepted = None
        for mu in DAMPING:
            a_mu = a_ff if mu == 0 else (a_ff + sparse.diags(mu * diag)).tocsc()
            ts = time.perf_counter()
            sol = spsolve(a_mu, rhs)
            t_solve += time.perf_counter() - ts
            trial_dx = dx.ravel().copy()
            trial_dx[free] = sol
            trial_dx = trial_dx.reshape(-1, 2)
            alpha = 1.0
            for _ in range(3):
                trial = x + alpha * trial_dx
                if objective(trial, x0, radii, c, deq, ffr) <= e0:
                    accepted = trial
                    break
                alpha *= 0.5
            if accepted is not None:
                damped += mu > 0
                break
        steps += 1
        if accepted is None:
            break  # no damping gives descent: stop (reported as not converged)
        x = accepted
    return dict(x=x, fista=fista, steps=steps, damped=damped, history=history,
                residual=history[-1], wall=time.perf_counter() - t0, t_solve=t_solve,
                objective=objective(x, x0, radii, c, deq, ffr))


def engine(prob):
    """The engine's relaxation: iterations to each milestone, answer, wall time."""
    x0, radii, deq, ffr = prob["x0"], prob["radii"], prob["deq"], prob["ffr"]
    out = {}
    for tol in MILESTONES:
        x = x0.copy()
        c = Contacts(prob["bonds"], prob["intact"].copy(), x, radii)
        t0 = time.perf_counter()
        rep = relax(x, x0, radii, c, deq, ffr, tol=tol)
        out[tol] = (rep.iterations, time.perf_counter() - t0)
    return dict(milestones=out, x=x, objective=objective(x, x0, radii, c, deq, ffr),
                iterations=out[TOL][0], wall=out[TOL][1],
                sliding=float((np.hypot(*(x - x0).T) > 0).mean()))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--beads", type=int, nargs="*", default=[3259, 10969, 99943])
    ap.add_argument("--increments", type=int, nargs="*", default=[30, 45, 60])
    args = ap.parse_args(argv)
    import numba

    numba.set_num_threads(1)
    mile_rows, newton_rows = [], []
    for beads in args.beads:
        for prob in capture(beads, set(args.increments)):
            ref = engine(prob)
            per_s = ref["wall"] / ref["iterations"]
            mile_rows.append((prob["M"], prob["increment"], f"{ref['sliding']:.3f}",
                              *(ref["milestones"][t][0] for t in MILESTONES),
                              f"{1e3 * per_s:.2f}"))
            print(mile_rows[-1], flush=True)
            for clipped in (False, True):
                for switch in SWITCHES:
                    r = semismooth_newton(prob, switch=switch, clipped=clipped)
                    ok = r["residual"] < TOL
                    solve = r["t_solve"] / max(r["steps"], 1)
                    newton_rows.append((
                        prob["M"], prob["increment"], "clipped" if clipped else "exact",
                        f"{switch:g}", r["fista"],
                        r["steps"] if ok else f"{r['steps']} (not converged: {r['residual']:.1e})",
                        r["damped"], " ".join(f"{h:.0e}" for h in r["history"][:8])
                        + (" ..." if len(r["history"]) > 8 else ""),
                        f"{np.abs(r['x'] - ref['x']).max():.1e}",
                        f"{r['objective'] - ref['objective']:+.1e}", f"{solve:.3f}",
                        f"{solve / per_s:.0f}", ref["iterations"],
                        f"{r['fista'] / ref['iterations']:.2f}"))
                    print(newton_rows[-1], flush=True)
    body = "\n".join([
        f"Problems: the relaxations of drying increments {sorted(set(args.increments))} of "
        f"the issue's case ({CASE}, ordered disks), each anchored at the state after the "
        f"increment before (of {len(D.drying_schedule(dem.Params(beads=args.beads[0], **CASE)))}); "
        f"tolerance {TOL:g} on the max gradient-mapping norm.",
        "", "## 1. FISTA (the engine): iterations to each residual", "",
        table(("M", "increment", "beads sliding", *(f"to {t:g}" for t in MILESTONES),
               "ms per iteration"), mile_rows),
        "", "## 2-4. Semismooth Newton after FISTA reaches the switch residual", "",
        "`steps`: Newton steps (each one linear solve, more when damped); `damped`: steps "
        "that needed `H + mu |diag H|`; `residual per step`: max gradient-mapping norm "
        "before each step; `distance`: largest |x - x_engine| [R_wet]; `objective`: "
        "against the engine's answer; `solve`: SuperLU time per step and the same in "
        "FISTA iterations of this packing; `FISTA share`: FISTA iterations of the "
        "hybrid over the engine's.", "",
        table(("M", "increment", "Hessian", "switch", "FISTA iterations", "Newton steps",
               "damped", "residual per step", "distance", "objective", "solve [s]",
               "solve in FISTA iterations", "engine iterations", "FISTA share"),
              newton_rows),
    ])
    write("newton_tail", "Newton steps for the tail of an increment relaxation (issue 12)",
          body)


if __name__ == "__main__":
    main()
