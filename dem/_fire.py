"""Inertial relaxation with static substrate friction: FIRE 2.0's adaptation
(``Params.solver="fire"``, the drying increments' solver of that choice).

FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584, 2020) integrates damped
dynamics and steers the velocity towards the force. Here each bead has the mass
``D_i`` of the engine's curvature bound (``_kernels.stiffness_bound``), so that its
acceleration over a unit time is the engine's proximal-gradient displacement

    d_i = prox(x_i + t_i F_i) - x_i,    t_i = 1/D_i,

with the friction threshold exactly as in ``prox_solve``, and ``dt = 1`` without
velocity is the engine's plain proximal step. The solve stops on the engine's own
certificate, the gradient mapping ``max_i |d_i|/t_i < tol`` at the current positions.

Why an inertial solver. After a radius change the slow error is a long-wavelength
contraction of the whole packing (``benchmarks/results/increment_relaxation.md``).
FISTA with gradient restart and FIRE both converge at a rate set by the packing's
size, but FIRE's constant is smaller here: 0.5-0.7x FISTA's iterations on the scale
case's increments, 0.69x FIRE 2.0 with unit masses on the frictionless peers case
(``benchmarks/bench_relax_peers.py``).

Determinism: every per-bead loop writes only that bead's entries; the three sums
(power, and the velocity and displacement norms of the mixing) are taken afterwards
in bead order on one thread, and of the power only its exact sign is used. So the
result does not depend on the thread count, bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from dem import _kernels as K

# FIRE 2.0's adaptation (its Table 1, but N_delay 5 and dt_start dt_max/2, as measured
# in ``benchmarks/_peers.prox_fire``): after N_DELAY downhill steps dt grows by F_INC
# up to DT_MAX and the mixing alpha decays by F_ALPHA; an uphill step halves dt (not
# below DT_MIN), steps back half a step, stops every bead and resets alpha to ALPHA0.
# Times are in units of the engine's step (dt = 1: the proximal-gradient step).
DT_MAX = 1.0
DT_START = 0.5
DT_MIN = 0.02
N_DELAY = 5
F_INC = 1.1
F_DEC = 0.5
ALPHA0 = 0.25
F_ALPHA = 0.99


@njit(cache=True, inline="always")
def _displacement(i, x, x0, indptr, slot_ref, n_pairs, pair_force, step, f_fr, max_move,
                  v, d, gbuf, pbuf):
    """Bead i's proximal displacement ``d_i``, its mapping norm ``|d_i|/t_i`` (``inf``
    for a step longer than ``max_move``: DIVERGED) and its power ``d_i . v_i / t_i``."""
    fx, fy = K._gathered(i, indptr, slot_ref, n_pairs, pair_force)
    t = step[i]
    px, py = K._prox(x[i, 0], x[i, 1], fx, fy, x0[i, 0], x0[i, 1], t, t * f_fr)
    dx = px - x[i, 0]
    dy = py - x[i, 1]
    d[i, 0] = dx
    d[i, 1] = dy
    g = np.sqrt(dx * dx + dy * dy) / t
    if (fx * fx + fy * fy) * t * t > max_move * max_move:
        g = np.inf
    gbuf[i] = g
    pbuf[i] = (dx * v[i, 0] + dy * v[i, 1]) / t


@njit(cache=True, inline="always")
def _kick(i, x, v, d, dt, stop, gbuf, pbuf):
    """Optionally step back half a step and stop, then ``v += dt d``; writes the
    squared norms of the new ``v_i`` and of ``d_i`` for the mixing."""
    if stop:
        x[i, 0] -= 0.5 * dt * v[i, 0]
        x[i, 1] -= 0.5 * dt * v[i, 1]
        v[i, 0] = 0.0
        v[i, 1] = 0.0
    v[i, 0] += dt * d[i, 0]
    v[i, 1] += dt * d[i, 1]
    gbuf[i] = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
    pbuf[i] = d[i, 0] * d[i, 0] + d[i, 1] * d[i, 1]


@njit(cache=True, inline="always")
def _drift(i, x, v, d, dt, alpha, mix, ref_pos, hs2, pbuf):
    """Mix ``v_i`` towards ``d_i``, move ``x_i`` by ``dt v_i``; ``pbuf[i]`` 1 if bead i
    is now beyond half the skin from where the list was built."""
    vx = (1.0 - alpha) * v[i, 0] + mix * d[i, 0]
    vy = (1.0 - alpha) * v[i, 1] + mix * d[i, 1]
    v[i, 0] = vx
    v[i, 1] = vy
    xx = x[i, 0] + dt * vx
    xy = x[i, 1] + dt * vy
    x[i, 0] = xx
    x[i, 1] = xy
    ddx = xx - ref_pos[i, 0]
    ddy = xy - ref_pos[i, 1]
    pbuf[i] = 1.0 if ddx * ddx + ddy * ddy > hs2 else 0.0


@njit(cache=True, parallel=True, nogil=True)
def fire_solve(x, x0, radii, indptr, pairs, pair_kind, slot_ref, pair_force, pair_reff,
               delta_eq, f_fr, step, tol, max_iter, ref_pos, half_skin, max_move, v, d,
               gbuf, pbuf, state, info, resume):
    """Relax ``x`` in place to the friction-limited equilibrium anchored at ``x0``.

    Parameters
    ----------
    x : (M, 2) float64
        Start on entry, final positions on exit [R_wet].
    x0 : (M, 2) float64
        Anchor of the increment [R_wet].
    radii, indptr, pairs, pair_kind, slot_ref, pair_force, pair_reff, delta_eq, f_fr
        As :func:`dem._kernels.prox_solve` (``pair_reff`` is filled here).
    step : (M,) float64
        ``t_i = 1/D_i`` [R_wet/force]: bead i's inverse mass, in units of the step.
    tol : float
        Stop when ``max_i |d_i|/t_i < tol`` [force] at ``x``.
    max_iter : int
        Iteration cap (force evaluations after the first).
    ref_pos : (M, 2) float64; half_skin : float
        Stop with ``REBUILD`` when a bead is farther than ``half_skin`` [R_wet] from
        where the neighbour list was built.
    max_move : float
        A proximal step longer than this [R_wet] stops the solve with ``DIVERGED``.
    v, d : (M, 2) float64
        Velocity [R_wet per step] (kept across a ``REBUILD`` exit for ``resume``) and
        scratch.
    gbuf, pbuf : (M,) float64
        Scratch.
    state : (3,) float64
        ``dt``, ``alpha`` and the downhill count, written on exit, read with ``resume``.
    info : (6,) float64
        Written: iterations, status code, final mapping norm [force], bead updates
        (``M`` per iteration), touched beads (``M``).
    resume : bool
        Go on from ``v`` and ``state`` (the call after a ``REBUILD`` exit) instead of
        from rest.
    """
    m = x.shape[0]
    n_pairs = pairs.shape[0]
    par = m >= K.PAR_MIN
    if resume:
        dt = state[0]
        alpha = state[1]
        n_pos = int(state[2])
    else:
        for i in range(m):
            v[i, 0] = 0.0
            v[i, 1] = 0.0
        dt = DT_START * DT_MAX
        alpha = ALPHA0
        n_pos = 0
    inv_deq = 1.0 / delta_eq
    hs2 = half_skin * half_skin
    K._fill_reff(radii, pairs, pair_reff)
    status = K.MAX_ITER
    it = 0
    gm = 0.0
    while True:
        K._pair_pass_r(x, radii, pairs, pair_kind, inv_deq, pair_reff, pair_force)
        if par:
            for i in prange(m):
                _displacement(np.int64(i), x, x0, indptr, slot_ref, n_pairs, pair_force,
                              step, f_fr, max_move, v, d, gbuf, pbuf)
        else:
            for i in range(m):
                _displacement(i, x, x0, indptr, slot_ref, n_pairs, pair_force, step, f_fr,
                              max_move, v, d, gbuf, pbuf)
        gm = K._max_nan(gbuf, m)
        if not (gm < 1e12):  # NaN, runaway or a too-long step
            status = K.DIVERGED
            break
        if gm < tol:
            status = K.CONVERGED
            break
        if it >= max_iter:
            break
        power = 0.0
        power_abs = 0.0
        for i in range(m):
            power += pbuf[i]
            power_abs += abs(pbuf[i])
        downhill = K._sum_is_positive(pbuf, m, power, power_abs)
        if downhill:
            n_pos += 1
            if n_pos > N_DELAY:
                dt = min(dt * F_INC, DT_MAX)
                alpha *= F_ALPHA
        else:
            n_pos = 0
            dt = max(dt * F_DEC, DT_MIN * DT_MAX)
            alpha = ALPHA0
        stop = not downhill
        if par:
            for i in prange(m):
                _kick(np.int64(i), x, v, d, dt, stop, gbuf, pbuf)
        else:
            for i in range(m):
                _kick(i, x, v, d, dt, stop, gbuf, pbuf)
        vn = 0.0
        dn = 0.0
        for i in range(m):
            vn += gbuf[i]
            dn += pbuf[i]
        vn = np.sqrt(vn)
        dn = np.sqrt(dn)
        mix = alpha * vn / dn if dn > 0.0 else 0.0
        if par:
            for i in prange(m):
                _drift(np.int64(i), x, v, d, dt, alpha, mix, ref_pos, hs2, pbuf)
        else:
            for i in range(m):
                _drift(i, x, v, d, dt, alpha, mix, ref_pos, hs2, pbuf)
        it += 1
        rebuild = False
        for i in range(m):
            if pbuf[i] > 0.0:
                rebuild = True
                break
        if rebuild:
            status = K.REBUILD
            break
    state[0] = dt
    state[1] = alpha
    state[2] = n_pos
    info[0] = it
    info[1] = status
    info[2] = gm
    info[3] = it * m
    info[4] = m
