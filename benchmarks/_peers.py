"""What a user would pick instead of our solver, for a frictionless bonded packing.

- FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584, 2020: the minimiser of
  LAMMPS, HOOMD, ASE and jax-md), written here in numba with its published defaults and
  the semi-implicit Euler integrator, unit masses;
- scipy's L-BFGS-B on the total energy;
- ``prox_fire``: FIRE 2.0's velocity adaptation carried over to static substrate
  friction, for the drying increments (``study_increment_relaxation.py``): the
  acceleration is the engine's proximal-gradient displacement, so the friction
  threshold is the engine's and ``dt = 1`` is the engine's own step.

Both use the same pair law and the same force kernel as the engine
(``dem._kernels._dense_forces``, on one thread), and stop on the same residual: the largest per-bead
force norm ``max_i |F_i|`` [force], which for zero friction is the engine's gradient
mapping. Reference implementations for ``bench_relax_peers.py`` and their tests; not
used by the engine.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

import _crackscale_io
from dem import _kernels as K

# These kernels inline the engine's: drop their cache when either side's source changed
# (numba alone would keep the engine's old code here, see _crackscale_io).
_crackscale_io.drop_stale_cache(
    Path(__file__).resolve().parent,
    _crackscale_io.kernel_sources(Path(K.__file__).resolve().parent))

__all__ = ["fire2", "lbfgs", "max_force", "energy", "objective", "prox_fire"]


@njit(cache=True)
def _energy(pos, radii, pairs, pair_kind, delta_eq):
    inv = 1.0 / delta_eq
    u = 0.0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        _, e, _ = K._pair(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1], radii[i], radii[j],
                          float(pair_kind[p]), inv)
        u += e
    return u


@njit(cache=True)
def _pair_gather(x, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force, out):
    """The engine's dense force evaluation, one thread (``_kernels._dense_forces``)."""
    for p in range(pairs.shape[0]):
        K._pair_term(p, x, radii, pairs, pair_kind, inv_deq, pair_force)
    for i in range(x.shape[0]):
        K._gather(i, indptr, slot_ref, pairs.shape[0], pair_force, out)


def energy(x, radii, contacts, delta_eq):
    """Total pair energy [energy] of positions ``x (M, 2)``."""
    return _energy(x, radii, contacts.pairs, contacts.pair_kind, delta_eq)


def _forces(x, radii, c, delta_eq, out):
    _pair_gather(x, radii, c.indptr, c.pairs, c.pair_kind, c.slot_ref, 1.0 / delta_eq,
                 c.pair_force, out)


def objective(x, x0, radii, contacts, delta_eq, f_fr):
    """The increment's objective ``U(x) + f_fr sum_i |x_i - x0_i|`` [energy]."""
    slide = float(np.sqrt(((x - x0) ** 2).sum(axis=1)).sum())
    return energy(x, radii, contacts, delta_eq) + f_fr * slide


def max_force(x, radii, contacts, delta_eq):
    """Largest per-bead net force norm [force]."""
    f = np.zeros_like(x)
    _forces(x, radii, contacts, delta_eq, f)
    return float(np.sqrt((f * f).sum(axis=1)).max()) if len(x) else 0.0


@njit(cache=True, inline="always")
def _stop_half_back(x, v, dt):
    """FIRE's uphill response: step back half a step, stop."""
    for i in range(x.shape[0]):
        x[i, 0] -= 0.5 * dt * v[i, 0]
        x[i, 1] -= 0.5 * dt * v[i, 1]
        v[i, 0] = 0.0
        v[i, 1] = 0.0


@njit(cache=True, inline="always")
def _euler_mix(x, v, acc, dt, alpha):
    """Semi-implicit Euler with FIRE's mixing: v += dt a, v towards a, x += dt v."""
    vn = 0.0
    an = 0.0
    for i in range(x.shape[0]):
        v[i, 0] += dt * acc[i, 0]
        v[i, 1] += dt * acc[i, 1]
        vn += v[i, 0] ** 2 + v[i, 1] ** 2
        an += acc[i, 0] ** 2 + acc[i, 1] ** 2
    vn = np.sqrt(vn)
    an = np.sqrt(an)
    mix = alpha * vn / an if an > 0.0 else 0.0
    for i in range(x.shape[0]):
        v[i, 0] = (1.0 - alpha) * v[i, 0] + mix * acc[i, 0]
        v[i, 1] = (1.0 - alpha) * v[i, 1] + mix * acc[i, 1]
        x[i, 0] += dt * v[i, 0]
        x[i, 1] += dt * v[i, 1]


@njit(cache=True)
def _fire2_loop(x, radii, indptr, pairs, pair_kind, slot_ref, pair_force, inv_deq, tol,
                max_iter, dt, dt_max, dt_min, n_delay, f_inc, f_dec, alpha0, f_alpha,
                n_neg_max, out_info):
    m = x.shape[0]
    v = np.zeros_like(x)
    f = np.zeros_like(x)
    _pair_gather(x, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force, f)
    alpha = alpha0
    n_pos = 0
    n_neg = 0
    evals = 1
    it = 0
    fmax = 0.0
    for i in range(m):
        fmax = max(fmax, np.sqrt(f[i, 0] ** 2 + f[i, 1] ** 2))
    while it < max_iter and fmax >= tol:
        p_dot = 0.0
        for i in range(m):
            p_dot += f[i, 0] * v[i, 0] + f[i, 1] * v[i, 1]
        if p_dot > 0.0:
            n_pos += 1
            n_neg = 0
            if n_pos > n_delay:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_alpha
        else:
            n_pos = 0
            n_neg += 1
            if n_neg > n_neg_max:
                break
            if it >= n_delay:  # "initial delay": no slow-down in the first steps
                if dt * f_dec >= dt_min:
                    dt *= f_dec
                alpha = alpha0
            _stop_half_back(x, v, dt)
        _euler_mix(x, v, f, dt, alpha)
        _pair_gather(x, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force, f)
        evals += 1
        it += 1
        fmax = 0.0
        for i in range(m):
            fmax = max(fmax, np.sqrt(f[i, 0] ** 2 + f[i, 1] ** 2))
    out_info[0] = it
    out_info[1] = evals
    out_info[2] = fmax


def fire2(x, radii, contacts, delta_eq, *, tol=1e-8, max_iter=1_000_000, dt_max=None):
    """Relax ``x (M, 2)`` in place with FIRE 2.0; returns ``(iterations, force evals,
    final max force)``.

    ``dt_max`` defaults to ``1/sqrt(max D_i)`` (``D_i`` the engine's per-bead curvature
    bound, a bound on the largest Hessian eigenvalue; unit masses, so the MD step is
    stable below ``2/sqrt(lambda_max)``); ``dt_start = dt_max/10``, ``dt_min =
    dt_max/50``; N_delay 20, f_inc 1.1, f_dec 0.5, alpha 0.25, f_alpha 0.99,
    N_P<0,max 2000 (the paper's Table 1).
    """
    c = contacts
    if dt_max is None:
        rows = np.empty(len(x))
        lip = K.stiffness_bound(x, radii, c.indptr, c.nbr, c.kind, delta_eq, rows)
        dt_max = 1.0 / np.sqrt(max(lip, 1e-300))
    info = np.zeros(3)
    _fire2_loop(x, radii, c.indptr, c.pairs, c.pair_kind, c.slot_ref, c.pair_force,
                1.0 / delta_eq, tol, max_iter, 0.1 * dt_max, dt_max, 0.02 * dt_max, 20, 1.1,
                0.5, 0.25, 0.99, 2000, info)
    return int(info[0]), int(info[1]), float(info[2])


def lbfgs(x, radii, contacts, delta_eq, *, tol=1e-8, max_iter=1_000_000, maxcor=10):
    """Relax ``x (M, 2)`` in place with scipy L-BFGS-B on the total energy; returns
    ``(iterations, force evals, final max force, scipy message)``.

    scipy stops on the largest gradient component, so it is given ``tol/sqrt(2)``
    (which bounds every per-bead norm by ``tol``) and no energy-decrease test
    (``ftol=0``); it can still stop early when the line search cannot resolve energy
    changes at float precision (reported in the message).
    """
    from scipy.optimize import minimize

    c = contacts
    f = np.zeros_like(x)
    evals = [0]

    def fun(z):
        xx = z.reshape(-1, 2)
        evals[0] += 1
        _forces(xx, radii, c, delta_eq, f)
        return _energy(xx, radii, c.pairs, c.pair_kind, delta_eq), -f.ravel()

    res = minimize(fun, x.ravel().copy(), jac=True, method="L-BFGS-B",
                   options=dict(maxcor=maxcor, gtol=tol / np.sqrt(2.0), ftol=0.0,
                                maxiter=max_iter, maxfun=max_iter))
    x[:] = res.x.reshape(-1, 2)
    return int(res.nit), evals[0], max_force(x, radii, c, delta_eq), str(res.message)


@njit(cache=True)
def _prox_fire_loop(x, x0, radii, indptr, pairs, pair_kind, slot_ref, pair_force, inv_deq,
                    f_fr, step, tol, max_iter, dt_max, n_delay, f_inc, f_dec, alpha0, f_alpha,
                    out_info):
    m = x.shape[0]
    v = np.zeros_like(x)
    f = np.zeros_like(x)
    d = np.zeros_like(x)
    dt = 0.5 * dt_max
    alpha = alpha0
    n_pos = 0
    n_neg = 0
    it = 0
    gmax = np.inf
    while it < max_iter:
        _pair_gather(x, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force, f)
        # d_i = prox(x_i + t_i F_i) - x_i: the engine's step, friction included;
        # |d_i| / t_i is its gradient-mapping norm (the residual both solvers stop on).
        gmax = 0.0
        power = 0.0
        for i in range(m):
            t = step[i]
            px, py = K._prox(x[i, 0], x[i, 1], f[i, 0], f[i, 1], x0[i, 0], x0[i, 1], t,
                             t * f_fr)
            d[i, 0] = px - x[i, 0]
            d[i, 1] = py - x[i, 1]
            g = np.sqrt(d[i, 0] ** 2 + d[i, 1] ** 2) / t
            if g > gmax or g != g:
                gmax = g
            power += (d[i, 0] * v[i, 0] + d[i, 1] * v[i, 1]) / t
        if gmax < tol or gmax != gmax:
            break
        if power > 0.0:
            n_pos += 1
            if n_pos > n_delay:
                dt = min(dt * f_inc, dt_max)
                alpha *= f_alpha
        else:
            n_pos = 0
            n_neg += 1
            dt = max(dt * f_dec, 0.02 * dt_max)
            alpha = alpha0
            _stop_half_back(x, v, dt)
        _euler_mix(x, v, d, dt, alpha)
        it += 1
    out_info[0] = it
    out_info[1] = n_neg
    out_info[2] = gmax


def prox_fire(x, x0, radii, contacts, delta_eq, f_fr, *, tol=1e-8, max_iter=1_000_000,
              dt_max=1.0, alpha0=0.25):
    """Relax ``x (M, 2)`` in place to the friction-limited equilibrium anchored at ``x0``
    with FIRE 2.0's adaptation; returns ``(iterations, uphill restarts, final residual)``.

    Mass-scaled: bead i has mass ``D_i`` (the engine's curvature bound), so its
    acceleration over a unit time is the engine's proximal-gradient displacement
    ``d_i = prox(x_i + F_i/D_i) - x_i`` (friction included exactly as in the engine)
    and ``dt = 1`` with no velocity is the engine's plain step. Stops on the engine's
    residual, ``max_i |d_i| D_i < tol`` [force]. A stuck bead approaches its anchor
    only asymptotically (there is no exact snap as in the engine's iterates), which
    the residual accounts for. Semi-implicit Euler, ``dt_start = dt_max/2``, N_delay
    5, f_inc 1.1, f_dec 0.5, f_alpha 0.99.
    """
    c = contacts
    rows = np.empty(len(x))
    K.stiffness_bound(x, radii, c.indptr, c.nbr, c.kind, delta_eq, rows)
    free = rows <= 0
    if free.any():
        from dem.relax import free_rows

        rows[free] = free_rows(radii[free], delta_eq)
    info = np.zeros(3)
    _prox_fire_loop(x, np.ascontiguousarray(x0), radii, c.indptr, c.pairs, c.pair_kind,
                    c.slot_ref, c.pair_force, 1.0 / delta_eq, float(f_fr), 1.0 / rows, tol,
                    max_iter, dt_max, 5, 1.1, 0.5, alpha0, 0.99, info)
    return int(info[0]), int(info[1]), float(info[2])
