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
size, but FIRE's constant is smaller here: 0.48-0.74x FISTA's iterations on the scale
case's increments, 0.69x FIRE 2.0 with unit masses on the frictionless peers case
(``benchmarks/bench_relax_peers.py``).

Determinism: every per-bead loop writes only that bead's entries, and the sums (the
power, and the norms of the mixing) are taken in fixed chunks of beads, each in bead
order, then over the chunks in order; of the power only its exact sign is used. So
the result does not depend on the thread count, bit for bit.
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


# Beads are summed in fixed chunks of this many (each chunk in bead order, then the
# chunks in order): the sums are the same at any thread count, and the threads take
# whole chunks.
CHUNK = 4096


@njit(cache=True, inline="always")
def _displacement_chunk(c, m, x, x0, indptr, slot_ref, n_pairs, pair_force, step,
                        inv_step, f_fr, max_move, v, d, pbuf, part):
    """Chunk c of the beads: each bead's proximal displacement ``d_i`` (into ``d``) and
    power ``d_i . v_i / t_i`` (into ``pbuf``); into ``part[c]`` the chunk's largest
    squared mapping norm ``|d_i|^2 / t_i^2`` (``inf`` for a step longer than
    ``max_move``, NaN if any), its power sum and absolute power sum, and its sums of
    ``|v_i|^2``, ``v_i . d_i`` and ``|d_i|^2``.

    Without friction the prox is the identity and ``d_i = t_i F_i`` exactly (the prox
    would round it through the anchor). The norms are squared and the divisions by
    ``t_i`` are products with ``D_i``: a divide and a square root per bead cost as much
    as gathering its force.
    """
    gm = 0.0
    pw = 0.0
    pa = 0.0
    vv = 0.0
    vd = 0.0
    dd = 0.0
    frictionless = f_fr == 0.0
    for i in range(c * CHUNK, min(m, (c + 1) * CHUNK)):
        fx, fy = K._gathered(i, indptr, slot_ref, n_pairs, pair_force)
        t = step[i]
        if frictionless:
            dx = t * fx
            dy = t * fy
        else:
            px, py = K._prox(x[i, 0], x[i, 1], fx, fy, x0[i, 0], x0[i, 1], t, t * f_fr)
            dx = px - x[i, 0]
            dy = py - x[i, 1]
        d[i, 0] = dx
        d[i, 1] = dy
        di = inv_step[i]
        d2 = dx * dx + dy * dy
        g2 = d2 * (di * di)
        if (fx * fx + fy * fy) * t * t > max_move * max_move:
            g2 = np.inf
        if g2 > gm or g2 != g2:
            gm = g2 if gm == gm else gm  # a NaN stays
        vx = v[i, 0]
        vy = v[i, 1]
        pi = (dx * vx + dy * vy) * di
        pbuf[i] = pi
        pw += pi
        pa += abs(pi)
        vv += vx * vx + vy * vy
        vd += vx * dx + vy * dy
        dd += d2
    part[c, 0] = gm
    part[c, 1] = pw
    part[c, 2] = pa
    part[c, 3] = vv
    part[c, 4] = vd
    part[c, 5] = dd


@njit(cache=True, inline="always")
def _update_chunk(c, m, x, v, d, dt, stop, alpha, mix, ref_pos, hs2, part):
    """Chunk c: FIRE's step of each bead. If ``stop``, step back half a step and stop;
    then ``v += dt d``, mix ``v`` towards ``d``, ``x += dt v``. ``part[c, 0]`` 1 if a
    bead of the chunk is now beyond half the skin from where the list was built."""
    far = 0.0
    for i in range(c * CHUNK, min(m, (c + 1) * CHUNK)):
        vx = v[i, 0]
        vy = v[i, 1]
        xx = x[i, 0]
        xy = x[i, 1]
        if stop:
            xx -= 0.5 * dt * vx
            xy -= 0.5 * dt * vy
            vx = 0.0
            vy = 0.0
        vx += dt * d[i, 0]
        vy += dt * d[i, 1]
        vx = (1.0 - alpha) * vx + mix * d[i, 0]
        vy = (1.0 - alpha) * vy + mix * d[i, 1]
        xx += dt * vx
        xy += dt * vy
        v[i, 0] = vx
        v[i, 1] = vy
        x[i, 0] = xx
        x[i, 1] = xy
        ddx = xx - ref_pos[i, 0]
        ddy = xy - ref_pos[i, 1]
        if ddx * ddx + ddy * ddy > hs2:
            far = 1.0
    part[c, 0] = far


@njit(cache=True, parallel=True, nogil=True)
def fire_solve(x, x0, radii, indptr, pairs, pair_kind, slot_ref, pair_force, pair_reff,
               delta_eq, f_fr, step, inv_step, tol, max_iter, ref_pos, half_skin, max_move,
               v, pbuf, d, state, info, resume):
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
    inv_step : (M,) float64
        ``D_i`` [force/R_wet], the same steps' inverses.
    tol : float
        Stop when ``max_i |d_i|/t_i < tol`` [force] at ``x``.
    max_iter : int
        Iteration cap (force evaluations after the first).
    ref_pos : (M, 2) float64; half_skin : float
        Stop with ``REBUILD`` when a bead is farther than ``half_skin`` [R_wet] from
        where the neighbour list was built.
    max_move : float
        A proximal step longer than this [R_wet] stops the solve with ``DIVERGED``.
    v : (M, 2) float64
        Velocity [R_wet per step], kept across a ``REBUILD`` exit for ``resume``.
    pbuf : (M,) float64; d : (M, 2) float64
        Scratch.
    state : (3,) float64
        ``dt``, ``alpha`` and the downhill count, written on exit, read with ``resume``.
    info : (6,) float64
        Written: iterations, status code, final mapping norm [force], bead updates
        (``M`` per iteration), touched beads (``M``).
    resume : bool
        Go on from ``v`` and ``state`` (the call after a ``REBUILD`` exit) instead of
        from rest.

    Notes
    -----
    The mixing needs ``|v + dt d|``, known only once the power's sign has set ``dt``;
    it is expanded as ``|v|^2 + 2 dt v.d + dt^2 |d|^2`` from sums taken with the
    displacements, so that each iteration passes over the beads twice (displacements,
    then the step), as unit-mass FIRE does.
    """
    m = x.shape[0]
    n_pairs = pairs.shape[0]
    par = m >= K.PAR_MIN
    n_chunks = (m + CHUNK - 1) // CHUNK
    part = np.zeros((max(n_chunks, 1), 6))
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
            for c in prange(n_chunks):
                _displacement_chunk(np.int64(c), m, x, x0, indptr, slot_ref, n_pairs,
                                    pair_force, step, inv_step, f_fr, max_move, v, d, pbuf,
                                    part)
        else:
            for c in range(n_chunks):
                _displacement_chunk(c, m, x, x0, indptr, slot_ref, n_pairs, pair_force,
                                    step, inv_step, f_fr, max_move, v, d, pbuf, part)
        gm = 0.0
        power = 0.0
        power_abs = 0.0
        vv = 0.0
        vd = 0.0
        dd = 0.0
        for c in range(n_chunks):
            g = part[c, 0]
            if g > gm or g != g:
                gm = g if gm == gm else gm
            power += part[c, 1]
            power_abs += part[c, 2]
            vv += part[c, 3]
            vd += part[c, 4]
            dd += part[c, 5]
        gm = np.sqrt(gm)  # the largest mapping norm (a NaN stays)
        if not (gm < 1e12):  # NaN, runaway or a too-long step
            status = K.DIVERGED
            break
        if gm < tol:
            status = K.CONVERGED
            break
        if it >= max_iter:
            break
        # Of the power only its exact sign is used (blocked summation errs less than
        # the recursive sum that _sum_is_positive bounds).
        downhill = K._sum_is_positive(pbuf, m, power, power_abs)
        if downhill:
            n_pos += 1
            if n_pos > N_DELAY:
                dt = min(dt * F_INC, DT_MAX)
                alpha *= F_ALPHA
            vn2 = vv + 2.0 * dt * vd + dt * dt * dd
        else:
            n_pos = 0
            dt = max(dt * F_DEC, DT_MIN * DT_MAX)
            alpha = ALPHA0
            vn2 = dt * dt * dd
        mix = alpha * np.sqrt(max(vn2, 0.0) / dd) if dd > 0.0 else 0.0
        stop = not downhill
        if par:
            for c in prange(n_chunks):
                _update_chunk(np.int64(c), m, x, v, d, dt, stop, alpha, mix, ref_pos, hs2,
                              part)
        else:
            for c in range(n_chunks):
                _update_chunk(c, m, x, v, d, dt, stop, alpha, mix, ref_pos, hs2, part)
        it += 1
        rebuild = False
        for c in range(n_chunks):
            if part[c, 0] > 0.0:
                rebuild = True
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
