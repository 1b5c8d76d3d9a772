"""Numba kernels: pair forces, overlaps, stiffness bound, and the proximal solver loop.

Plain contiguous arrays in, outputs written into arrays the caller allocates (the
solver loop keeps its own scratch arrays). Reduced units (model.md section 1): length
``R_wet``, force ``2*pi*gamma*R_wet``, energy ``2*pi*gamma*R_wet**2``. Each kernel has a
plain-NumPy twin in ``dem._reference`` that the tests compare it with.

Pair law (model.md section 3), positive = repulsive, ``delta = R_i + R_j - d``,
``R_eff = R_i R_j / (R_i + R_j)``:

- bonded:     ``F = sqrt(R_eff*delta) * (delta/delta_eq - 1)``,
  ``U = sqrt(R_eff) * (2/5 delta**2.5/delta_eq - 2/3 delta**1.5)``;
- non-bonded: ``F = sqrt(R_eff*delta) * delta/delta_eq`` (Hertz only),
  ``U = sqrt(R_eff) * 2/5 delta**2.5/delta_eq``;
- ``delta <= 0``: no force, no energy (the bridge exerts none beyond contact).

All beads share one modulus ``K(rho)`` (same material, same swelling ratio), so
``delta_eq`` is the same for every pair, also in polydisperse packings.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# Solver status codes (``info[1]``).
CONVERGED = 0
MAX_ITER = 1
REBUILD = 2  # a bead moved more than half the neighbour-list skin
DIVERGED = 3
# prox_solve's carry bits (Params.rebuild_momentum="keep"): resume from the momentum a
# REBUILD exit left; on a REBUILD exit leave the momentum for such a resume.
CARRY_RESUME = 1
CARRY_KEEP = 2


@njit(cache=True, inline="always")
def _pair(dx, dy, ri, rj, bond_term, inv_deq):
    """One pair: force F (positive repulsive), energy U and ``F/d``.

    ``bond_term`` is 1.0 for a bonded pair (capillary term on), 0.0 otherwise;
    ``inv_deq = 1/delta_eq``. Pairs apart are rejected on ``d**2`` before any sqrt.
    """
    return _pair_r(dx, dy, ri + rj, _reff(ri, rj), bond_term, inv_deq)


@njit(cache=True, inline="always")
def _reff(ri, rj):
    """``R_eff = R_i R_j / (R_i + R_j)``, one expression for every caller (same bits)."""
    return ri * rj / (ri + rj)


@njit(cache=True, inline="always")
def _pair_r(dx, dy, rsum, reff, bond_term, inv_deq):
    """:func:`_pair` given ``R_i + R_j`` and ``R_eff = R_i R_j / (R_i + R_j)``, so that a
    caller can compute ``R_eff`` once per pair and solve (the same bits)."""
    d2 = dx * dx + dy * dy
    if d2 >= rsum * rsum or d2 <= 0.0:
        return 0.0, 0.0, 0.0
    d = np.sqrt(d2)
    delta = rsum - d
    a = np.sqrt(reff * delta)  # contact radius; bounded although its slope is not
    f = a * (delta * inv_deq - bond_term)
    u = a * delta * (0.4 * delta * inv_deq - (2.0 / 3.0) * bond_term)
    return f, u, f / d


@njit(cache=True)
def pair_forces(pos, radii, pairs, bonded, delta_eq, out_force, out_energy):
    """Normal force and energy of each listed pair.

    Parameters
    ----------
    pos : (M, 2) float64
        Bead centres [R_wet].
    radii : (M,) float64
        Current bead radii [R_wet].
    pairs : (P, 2) int64
        Pairs ``(i, j)``.
    bonded : (P,) bool
        Whether each pair carries a capillary bond.
    delta_eq : float
        Equilibrium compression [R_wet].
    out_force, out_energy : (P,) float64
        Written: force (positive repulsive) [force], energy [energy].
    """
    inv_deq = 1.0 / delta_eq
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        f, u, _ = _pair(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1], radii[i], radii[j],
                        1.0 if bonded[p] else 0.0, inv_deq)
        out_force[p] = f
        out_energy[p] = u


@njit(cache=True)
def net_forces(pos, radii, pairs, bonded, delta_eq, out):
    """Net pair force on each bead (bond loop with scatter), ``out (M, 2)`` [force]."""
    out[:, :] = 0.0
    inv_deq = 1.0 / delta_eq
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        _, _, g = _pair(dx, dy, radii[i], radii[j], 1.0 if bonded[p] else 0.0, inv_deq)
        if g != 0.0:
            fx = g * dx
            fy = g * dy
            out[i, 0] += fx
            out[i, 1] += fy
            out[j, 0] -= fx
            out[j, 1] -= fy


@njit(cache=True, inline="always")
def _scatter_forces(pos, radii, pairs, pair_kind, inv_deq, out):
    out[:, :] = 0.0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        _, _, g = _pair(dx, dy, radii[i], radii[j], float(pair_kind[p]), inv_deq)
        if g != 0.0:
            out[i, 0] += g * dx
            out[i, 1] += g * dy
            out[j, 0] -= g * dx
            out[j, 1] -= g * dy


@njit(cache=True)
def overlaps(pos, radii, pairs, out):
    """Overlap ``delta = R_i + R_j - d`` of each pair, ``out (P,)`` [R_wet]."""
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        out[p] = radii[i] + radii[j] - np.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def _bead_force(i, pos, radii, indptr, nbr, kind, inv_deq):
    fx = 0.0
    fy = 0.0
    xi = pos[i, 0]
    yi = pos[i, 1]
    ri = radii[i]
    for s in range(indptr[i], indptr[i + 1]):
        j = nbr[s]
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        _, _, g = _pair(dx, dy, ri, radii[j], float(kind[s]), inv_deq)
        fx += g * dx
        fy += g * dy
    return fx, fy


@njit(cache=True)
def csr_forces(pos, radii, indptr, nbr, kind, delta_eq, out):
    """Net pair force on each bead from a CSR neighbour list (gather, no scatter).

    ``indptr (M+1,) int64``, ``nbr (S,) int64``, ``kind (S,) int8`` (1 bonded, 0 not);
    each pair appears in both beads' rows. ``out (M, 2)`` [force].
    """
    inv_deq = 1.0 / delta_eq
    for i in range(pos.shape[0]):
        fx, fy = _bead_force(i, pos, radii, indptr, nbr, kind, inv_deq)
        out[i, 0] = fx
        out[i, 1] = fy


@njit(cache=True, inline="always")
def _stiffness_row(i, pos, radii, indptr, nbr, kind, delta_eq):
    """Curvature bound ``D_i`` of one bead (see :func:`stiffness_bound`)."""
    # A_i = sum_j K_ij, K_ij = k_n n n^T + k_t (I - n n^T); symmetric, so three entries.
    axx = 0.0
    axy = 0.0
    ayy = 0.0
    ri = radii[i]
    for s in range(indptr[i], indptr[i + 1]):
        j = nbr[s]
        rj = radii[j]
        reff = _reff(ri, rj)
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        d = np.sqrt(dx * dx + dy * dy)
        delta = ri + rj - d
        k_n = 0.0
        k_t = 0.0
        if delta > 0.0:
            sq = np.sqrt(delta)
            if kind[s] == 1:
                k_n = np.sqrt(reff) * (1.5 * sq / delta_eq - 0.5 / sq)
                f = np.sqrt(reff) * sq * (delta / delta_eq - 1.0)
            else:
                k_n = np.sqrt(reff) * 1.5 * sq / delta_eq
                f = np.sqrt(reff) * sq * delta / delta_eq
            if d > 0.0:
                k_t = abs(f) / d
        elif kind[s] == 0:
            continue  # a non-bonded pair apart contributes nothing until it touches
        k_n = max(k_n, np.sqrt(reff / delta_eq))
        if d > 0.0:
            nx = dx / d
            ny = dy / d
            axx += k_t + (k_n - k_t) * nx * nx
            ayy += k_t + (k_n - k_t) * ny * ny
            axy += (k_n - k_t) * nx * ny
        else:  # no direction: bound k_n n n^T + k_t (I - n n^T) by its norm, isotropically
            k = max(k_n, k_t)
            axx += k
            ayy += k
    half_gap = 0.5 * (axx - ayy)
    return 2.0 * (0.5 * (axx + ayy) + np.sqrt(half_gap * half_gap + axy * axy))


@njit(cache=True, parallel=True, nogil=True)
def stiffness_bound(pos, radii, indptr, nbr, kind, delta_eq, out_rows):
    """Per-bead curvature bounds ``out_rows (M,)`` [force/R_wet]; returns their maximum.

    ``D_i = 2 lambda_max(A_i)``, ``A_i = sum_j K_ij`` the sum of bead i's 2x2 pair
    stiffness blocks ``K_ij = k_ij n n^T + (|F_ij|/d_ij) (I - n n^T)`` (``n`` the unit
    vector between the centres), with the normal stiffness ``k_ij = dF/d delta`` taken at
    the current overlap but never below its value at ``delta_eq``, ``sqrt(R_eff/delta_eq)``
    (so the step follows the bond stiffness as it grows during drying). Each pair's
    Hessian block is ``k n n^T - (F/d) (I - n n^T) <= K_ij``, and ``(a - b)^T K (a - b) <=
    2 (a^T K a + b^T K b)`` for ``K >= 0``, so ``sum_i 2 x_i^T A_i x_i`` majorises the
    Hessian's quadratic form and ``diag(D)`` with it: per-bead steps ``1/D_i`` are safe
    (a diagonally scaled proximal gradient), and ``max D_i`` bounds the largest
    eigenvalue. Keeping each contact's direction, rather than bounding ``K_ij`` by
    ``k + |F|/d`` in every direction, halves ``D_i`` inside a packing (six contacts of
    one stiffness give ``A_i = 3k I``, where the isotropic sum is ``6k``), which doubles
    the steps. The negative stiffness of the capillary term near ``delta -> 0`` (its
    slope is infinite there) is left out: descent moves away from a concave region and
    needs no smaller step for it.
    """
    m = pos.shape[0]
    if m >= PAR_MIN:  # rows are independent; the max below is exact in any order
        for i in prange(m):
            out_rows[i] = _stiffness_row(i, pos, radii, indptr, nbr, kind, delta_eq)
    else:
        for i in range(m):
            out_rows[i] = _stiffness_row(i, pos, radii, indptr, nbr, kind, delta_eq)
    best = 0.0
    for i in range(m):
        if out_rows[i] > best:
            best = out_rows[i]
    return best


@njit(cache=True, inline="always")
def _prox(yx, yy, fx, fy, x0x, x0y, step, thr):
    """Gradient step then vector soft-threshold of the displacement from the anchor."""
    vx = yx + step * fx - x0x
    vy = yy + step * fy - x0y
    nv = np.sqrt(vx * vx + vy * vy)
    if nv <= thr:
        return x0x, x0y  # stuck: exactly at the anchor, bit for bit
    scale = 1.0 - thr / nv
    return x0x + vx * scale, x0y + vy * scale


@njit(cache=True)
def gradient_mapping(pos, x0, radii, indptr, nbr, kind, delta_eq, f_fr, step, out):
    """Proximal gradient mapping ``G_i = (x_i - prox(x_i + t_i F_i)) / t_i`` [force].

    ``step (M,)`` per-bead steps ``t_i``; ``out (M, 2)``. Returns ``max_i |G_i|``.
    ``G = 0`` exactly characterises the equilibrium with static friction (model.md
    section 4), whatever the steps: stuck beads at their anchor with ``|F_i| <= f_fr``,
    moving beads with ``F_i = f_fr`` times the unit displacement.
    """
    gmax = 0.0
    inv_deq = 1.0 / delta_eq
    for i in range(pos.shape[0]):
        fx, fy = _bead_force(i, pos, radii, indptr, nbr, kind, inv_deq)
        t = step[i]
        px, py = _prox(pos[i, 0], pos[i, 1], fx, fy, x0[i, 0], x0[i, 1], t, t * f_fr)
        gx = (pos[i, 0] - px) / t
        gy = (pos[i, 1] - py) / t
        out[i, 0] = gx
        out[i, 1] = gy
        g = np.sqrt(gx * gx + gy * gy)
        if g > gmax or g != g:
            gmax = g
    return gmax



# Active sets at least this large run their per-bead loops on numba's threads. Each
# bead's update reads only ``y`` and writes only its own entries, and every reduction
# (max, restart sum, compaction of the changed list) is done afterwards in one thread
# in a fixed order, so the result does not depend on the thread count, bit for bit
# (and the restart decision, the exact sign of its sum, not even on that order).
PAR_MIN = 16384

# An iteration is dense (every bead updated, each pair evaluated once) when more than
# 1/DENSE_DIV of the beads changed, sparse (the changed beads and their neighbours,
# listed one by one) otherwise. Either gives the same result bit for bit (a bead
# outside the sparse set would be updated to itself, and the restart decision does not
# depend on the order of the beads); DENSE_DIV only sets the cost, measured in
# ``benchmarks/bench_dense_threshold.py``.
DENSE_DIV = 2


@njit(cache=True, parallel=True, nogil=True)
def _dense_forces(y, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force, out):
    """Net force on every bead: each pair once, then a per-bead gather in CSR order.

    Bit for bit the per-bead gather ``_bead_force``: ``_pair`` is symmetric in its two
    beads, and the second bead's term is the exact negation of the first's.
    """
    _dense_forces_body(y, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force,
                       out)


# The threaded bodies are inlined into their callers (rather than called as separate
# parallel functions): numba's on-disk cache of a function that calls another parallel
# function is not reliable across processes.
@njit(cache=True, inline="always")
def _dense_forces_body(y, radii, indptr, pairs, pair_kind, slot_ref, inv_deq, pair_force,
                       out):
    n_pairs = pairs.shape[0]
    _pair_pass(y, radii, pairs, pair_kind, inv_deq, pair_force)
    m = y.shape[0]
    if m >= PAR_MIN:
        for i in prange(m):
            _gather(i, indptr, slot_ref, n_pairs, pair_force, out)
    else:
        for i in range(m):
            _gather(i, indptr, slot_ref, n_pairs, pair_force, out)


@njit(cache=True, inline="always")
def _pair_term(p, y, radii, pairs, pair_kind, inv_deq, pair_force):
    _pair_term_r(p, y, radii, pairs, pair_kind, inv_deq,
                 _reff(radii[pairs[p, 0]], radii[pairs[p, 1]]), pair_force)


@njit(cache=True, inline="always")
def _pair_term_r(p, y, radii, pairs, pair_kind, inv_deq, reff, pair_force):
    """Pair p's term ``(F/d) (x_i - x_j)`` into ``pair_force[p]``, given its ``R_eff``."""
    i = pairs[p, 0]
    j = pairs[p, 1]
    dx = y[i, 0] - y[j, 0]
    dy = y[i, 1] - y[j, 1]
    _, _, g = _pair_r(dx, dy, radii[i] + radii[j], reff, float(pair_kind[p]), inv_deq)
    pair_force[p, 0] = g * dx
    pair_force[p, 1] = g * dy


@njit(cache=True, inline="always")
def _gathered(i, indptr, slot_ref, n_pairs, pair_force):
    """Net force on bead i from the pair terms, summed in its CSR order."""
    fx = 0.0
    fy = 0.0
    for s in range(indptr[i], indptr[i + 1]):
        r = slot_ref[s]
        if r < n_pairs:
            fx += pair_force[r, 0]
            fy += pair_force[r, 1]
        else:
            fx += -pair_force[r - n_pairs, 0]
            fy += -pair_force[r - n_pairs, 1]
    return fx, fy


@njit(cache=True, inline="always")
def _gather(i, indptr, slot_ref, n_pairs, pair_force, out):
    fx, fy = _gathered(i, indptr, slot_ref, n_pairs, pair_force)
    out[i, 0] = fx
    out[i, 1] = fy


@njit(cache=True, inline="always")
def _pair_pass(y, radii, pairs, pair_kind, inv_deq, pair_force):
    n_pairs = pairs.shape[0]
    if n_pairs >= PAR_MIN:
        for p in prange(n_pairs):
            _pair_term(p, y, radii, pairs, pair_kind, inv_deq, pair_force)
    else:
        for p in range(n_pairs):
            _pair_term(p, y, radii, pairs, pair_kind, inv_deq, pair_force)


@njit(cache=True, inline="always")
def _fill_reff(radii, pairs, pair_reff):
    """``pair_reff[p]``: pair p's ``R_eff`` (:func:`_reff`)."""
    n_pairs = pairs.shape[0]
    if n_pairs >= PAR_MIN:
        for p in prange(n_pairs):
            pair_reff[p] = _reff(radii[pairs[p, 0]], radii[pairs[p, 1]])
    else:
        for p in range(n_pairs):
            pair_reff[p] = _reff(radii[pairs[p, 0]], radii[pairs[p, 1]])


@njit(cache=True, inline="always")
def _pair_pass_r(y, radii, pairs, pair_kind, inv_deq, pair_reff, pair_force):
    """:func:`_pair_pass` with each pair's ``R_eff`` read, not divided out (~12 % of a
    dense iteration)."""
    n_pairs = pairs.shape[0]
    if n_pairs >= PAR_MIN:
        for p in prange(n_pairs):
            _pair_term_r(p, y, radii, pairs, pair_kind, inv_deq, pair_reff[p], pair_force)
    else:
        for p in range(n_pairs):
            _pair_term_r(p, y, radii, pairs, pair_kind, inv_deq, pair_reff[p], pair_force)


@njit(cache=True, inline="always")
def _bead_update(k, i, y, x, x0, radii, indptr, nbr, kind, inv_deq, step, f_fr,
                 max_move, xn, gbuf, rbuf, dense, slot_ref, pair_force):
    """Prox-gradient update of bead ``i``, the ``k``-th active one, from ``y``: ``xn``,
    ``|G|``, restart term.

    ``dense``: its force gathered from the pair terms of this iteration
    (``_pair_pass``) instead of summed over its neighbours.
    """
    if dense:
        fx, fy = _gathered(i, indptr, slot_ref, pair_force.shape[0], pair_force)
    else:
        fx, fy = _bead_force(i, y, radii, indptr, nbr, kind, inv_deq)
    t = step[i]
    px, py = _prox(y[i, 0], y[i, 1], fx, fy, x0[i, 0], x0[i, 1], t, t * f_fr)
    xn[i, 0] = px
    xn[i, 1] = py
    gx = y[i, 0] - px
    gy = y[i, 1] - py
    g = np.sqrt(gx * gx + gy * gy) / t
    if (fx * fx + fy * fy) * t * t > max_move * max_move:
        g = np.inf  # step too long for the current stiffness: DIVERGED
    gbuf[k] = g
    rbuf[k] = gx * (px - x[i, 0]) + gy * (py - x[i, 1])


@njit(cache=True, inline="always")
def _bead_mapping(k, beads, x, x0, radii, indptr, nbr, kind, inv_deq, step, f_fr, gbuf):
    """``|G_i|`` of bead ``beads[k]`` at ``x`` (as :func:`gradient_mapping`)."""
    i = beads[k]
    fx, fy = _bead_force(i, x, radii, indptr, nbr, kind, inv_deq)
    t = step[i]
    px, py = _prox(x[i, 0], x[i, 1], fx, fy, x0[i, 0], x0[i, 1], t, t * f_fr)
    gx = (x[i, 0] - px) / t
    gy = (x[i, 1] - py) / t
    gbuf[k] = np.sqrt(gx * gx + gy * gy)


# Roundoff of float64 (half an ulp of 1).
_UNIT_ROUNDOFF = 2.0 ** -53
# A non-overlapping expansion of float64 values has at most ~41 components (the
# exponent range over the mantissa length); room for more.
_EXPANSION_MAX = 64


@njit(cache=True, inline="always")
def _exact_sum_sign(terms, n):
    """Sign (-1, 0 or 1) of the exact sum of ``terms[:n]``, whatever their order.

    Shewchuk's expansion: each term is added into a list of non-overlapping partial
    sums by error-free transformations (two-sum), so the list represents the exact sum;
    its sign is that of the largest-magnitude partial, the last one. Terms whose
    absolute sum is finite (no partial sum may overflow).
    """
    partials = np.empty(_EXPANSION_MAX)
    n_part = 0
    for k in range(n):
        x = terms[k]
        i = 0
        for j in range(n_part):
            y = partials[j]
            if abs(x) < abs(y):
                x, y = y, x
            hi = x + y
            lo = y - (hi - x)
            if lo != 0.0:
                partials[i] = lo
                i += 1
            x = hi
        if i >= _EXPANSION_MAX:  # cannot happen for finite float64 terms
            raise ValueError("exact sum: expansion overflow")
        partials[i] = x
        n_part = i + 1
    for j in range(n_part - 1, -1, -1):
        if partials[j] > 0.0:
            return 1
        if partials[j] < 0.0:
            return -1
    return 0


@njit(cache=True, inline="always")
def _sum_is_positive(terms, n, total, total_abs):
    """Whether the exact sum of ``terms[:n]`` is positive, independently of their order.

    ``total`` and ``total_abs`` are ``sum terms`` and ``sum |terms|`` as summed in any
    order. Recursive summation errs by at most ``gamma_{n-1} sum |t|`` (``gamma_k = k u /
    (1 - k u)``), and ``total_abs`` by a relative ``gamma``; outside twice that bound
    ``total`` has the exact sum's sign. Inside it (sums that nearly cancel), the exact
    sign is computed. Where ``sum |terms|`` is not below 2**1000 (a partial sum of the
    exact one could overflow; never in a solve that has not diverged): ``total > 0``.
    """
    if not (total_abs < 2.0 ** 1000):
        return total > 0.0
    if total_abs == 0.0:
        return False
    nu = n * _UNIT_ROUNDOFF
    bound = 4.0 * nu / (1.0 - 2.0 * nu) * total_abs
    if total > bound:
        return True
    if total < -bound:
        return False
    return _exact_sum_sign(terms, n) > 0


@njit(cache=True, inline="always")
def _max_nan(gbuf, n):
    """Largest of ``gbuf[:n]``, NaN if any is NaN (fixed order, one thread)."""
    gm = 0.0
    for k in range(n):
        g = gbuf[k]
        if g > gm or g != g:
            gm = g
            if g != g:
                break
    return gm


@njit(cache=True, inline="always")
def _mapping_over(beads, n, x, x0, radii, indptr, nbr, kind, inv_deq, step, f_fr, gbuf):
    if n >= PAR_MIN:
        for k in prange(n):
            _bead_mapping(k, beads, x, x0, radii, indptr, nbr, kind, inv_deq, step, f_fr,
                          gbuf)
    else:
        for k in range(n):
            _bead_mapping(k, beads, x, x0, radii, indptr, nbr, kind, inv_deq, step, f_fr,
                          gbuf)
    return _max_nan(gbuf, n)


@njit(cache=True, inline="always")
def _goes_dense(n_changed, n_touched, m, dense_div):
    """Whether the next iteration updates every bead instead of the active set only.

    Only where that gives the same result: when more than ``1/dense_div`` of the beads
    changed, and every bead is either in the active set (all changed) or was updated
    earlier in this call. A bead updated in this call and outside the active set since
    is a fixed point of its update (the same inputs as its last one, ``y == x``,
    :func:`_momentum`); a bead not yet updated is only certified, ``|G| < tol``, and a
    dense update would move it.
    """
    return dense_div * n_changed > m and (n_touched == m or n_changed == m)


@njit(cache=True, parallel=True, nogil=True)
def prox_solve(x, x0, radii, indptr, nbr, kind, pairs, pair_kind, slot_ref, pair_force,
               pair_reff, delta_eq, f_fr, step, tol, max_iter,
               accelerate, seeds, ref_pos, half_skin, max_move, info, y, xn, gbuf, rbuf,
               flag, stamp, tstamp, active, changed, touched, epoch, local, carry=0,
               dense_div=DENSE_DIV):
    """Minimise ``U(x) + f_fr * sum_i |x_i - x0_i|`` by (accelerated) proximal gradient.

    Parameters
    ----------
    x : (M, 2) float64
        Start on entry, final iterate on exit (in place) [R_wet].
    x0 : (M, 2) float64
        Anchor: positions at the start of the load increment [R_wet].
    radii, indptr, nbr, kind, delta_eq
        As :func:`csr_forces`.
    pairs : (P, 2) int64, pair_kind : (P,) int8, slot_ref : (S,) int64
        The same list as unique pairs, and the pair of each CSR slot (``p`` from the
        pair's first bead, ``P + p`` from its second), for dense iterations.
    pair_force : (P, 2) float64
        Scratch of dense iterations (each pair's term, gathered by the bead update).
    pair_reff : (P,) float64
        Scratch: each pair's ``R_eff`` at ``radii``, written at the call's first dense
        iteration (so never stale, whatever happened to ``radii`` before the call).
    f_fr : float
        Friction threshold [force].
    step : (M,) float64
        Per-bead gradient steps ``t_i = 1/D_i`` [R_wet/force] (:func:`stiffness_bound`).
    tol : float
        Stop when the max gradient-mapping norm is below this [force], certified at the
        final iterate (all beads, or with ``local`` the beads that can have changed).
    max_iter : int
        Iteration cap.
    accelerate : bool
        FISTA momentum with gradient-based adaptive restart (O'Donoghue & Candes) if
        True; plain proximal gradient if False.
    seeds : (K,) int64
        Beads whose force may have changed since ``x`` was last in equilibrium (all
        beads after a radius change; the two ends after a bond breaks).
    ref_pos : (M, 2) float64
        Positions when the neighbour list was built; the loop stops with ``REBUILD``
        when a bead moves farther than ``half_skin`` [R_wet] from them.
    max_move : float
        A gradient step ``t_i |F_i|`` longer than this [R_wet] means the step is too
        long for the current stiffness (a legitimate one is a fraction of an overlap):
        the loop stops with ``DIVERGED`` so the caller can retry with shorter steps.
    info : (6,) float64
        Written: iterations, status code, final gradient-mapping norm [force] (over the
        certified beads), bead updates (active-set sizes summed), touched-bead count,
        the momentum parameter ``theta`` at exit (read back with ``CARRY_RESUME``).
    y, xn : (M, 2) float64
        Scratch kept by the caller. With ``local``, ``y`` must equal ``x`` on entry, and
        does again on exit (only touched rows are written).
    gbuf, rbuf : (M,) float64; flag : (M,) int8
        Per-active-bead scratch.
    stamp, tstamp : (M,) int64; epoch : (2,) int64
        Marks: ``stamp[i] == epoch[0]`` (this iteration's set), ``tstamp[i] ==
        epoch[1]`` (touched in this call); the epochs only grow, so no O(M) reset.
    active, changed, touched : (M,) int64
        Index lists; on exit ``touched[:info[4]]`` lists every bead whose position
        (or extrapolated position) was written, in first-touch order.
    local : bool
        Certify convergence over the seeds, the touched beads and their neighbours
        only. Valid when every other bead was certified (``|G| < tol``) at the same
        radii, ``delta_eq`` and ``f_fr`` with the same contact kinds, and ``x0`` equals
        the start ``x`` (the relaxation after a bond breaks), see Notes.
    carry : int
        Momentum across a neighbour-list rebuild (``Params.rebuild_momentum``).
        ``CARRY_KEEP``: on a ``REBUILD`` exit, leave ``y`` extrapolated and ``theta`` in
        ``info[5]``. ``CARRY_RESUME``: start from that ``y`` and ``theta`` instead of
        from rest (the call after such an exit, non-local). 0 (default): every call
        starts from rest and leaves ``y == x``.
    dense_div : int
        Iterate densely when more than ``1/dense_div`` of the beads changed
        (:data:`DENSE_DIV`); it sets the cost, not the result.

    Notes
    -----
    Active set: only beads that are not at rest (``y`` changed in the last iteration,
    or differs from ``x``), and their neighbours, get their force recomputed and their
    position updated. A bead outside that set was updated earlier in the call from the
    same ``y`` and neighbours, and has ``y == x``, so its update would be the identity:
    a sparse iteration is the dense one, bit for bit (tested at ``dense_div`` 1, 2, 2**40).
    The restart sum's order differs between the two, so only its exact sign is used.
    Stuck beads with ``|F| <= f_fr`` whose neighbourhood is at rest thus cost nothing.
    Beads not yet updated in a call are only certified (``|G| < tol``), not fixed points,
    so a call iterates densely only once every bead is active or has been updated.

    Why the local certificate is a proof. Let bead i be outside the certified set: it
    was never touched, so ``x_i = x0_i`` (the start), and neither were its neighbours,
    and its contact kinds did not change (the ends of a broken bond are seeds). So its
    force ``F_i`` is the one it had at the previous certified equilibrium, where its
    mapping ``G_i^old`` (anchor ``a``, step ``t``) had ``|G_i^old| < tol``. Anchored at
    its own position, its mapping now is ``|G_i| = max(|F_i| - f_fr, 0)`` whatever the
    step. And ``|F_i| - f_fr <= |G_i^old|``: if the old prox left bead i stuck at ``a``,
    ``|x_i - a + t F_i| <= t f_fr``, so ``|F_i| <= f_fr + |x_i - a|/t = f_fr +
    |G_i^old|``; otherwise ``G_i^old = f_fr v/|v| - F_i``, and ``| |F_i| - f_fr | <=
    |F_i - f_fr v/|v||``. Hence ``|G_i| <= |G_i^old| < tol``: re-anchoring never raises
    a residual, and the bound holds by induction over the events at one radius.
    """
    m = x.shape[0]
    if not local and not (carry & CARRY_RESUME):
        for i in range(m):
            y[i, 0] = x[i, 0]
            y[i, 1] = x[i, 1]
    ep = epoch[0]
    rel = epoch[1] + 1
    epoch[1] = rel
    n_touched = 0
    n_changed = seeds.shape[0]
    for k in range(n_changed):
        changed[k] = seeds[k]
    inv_deq = 1.0 / delta_eq
    theta = info[5] if carry & CARRY_RESUME else 1.0
    it = 0
    status = MAX_ITER
    gm = 0.0
    work = 0
    reff_ready = False
    while it < max_iter:
        # Dense iteration (most beads changed): every bead, each pair evaluated once and
        # gathered in the update. Sparse iteration: the changed beads and their
        # neighbours only.
        ep += 1
        n_active = 0
        dense = _goes_dense(n_changed, n_touched, m, dense_div)
        if dense:
            if not reff_ready:
                _fill_reff(radii, pairs, pair_reff)
                reff_ready = True
            _pair_pass_r(y, radii, pairs, pair_kind, inv_deq, pair_reff, pair_force)
            n_active = m  # bead k itself is the k-th active one
        else:
            for k in range(n_changed):
                c = changed[k]
                if stamp[c] != ep:
                    stamp[c] = ep
                    active[n_active] = c
                    n_active += 1
                for s in range(indptr[c], indptr[c + 1]):
                    j = nbr[s]
                    if stamp[j] != ep:
                        stamp[j] = ep
                        active[n_active] = j
                        n_active += 1
        if n_touched < m:
            for k in range(n_active):
                i = k if dense else active[k]
                if tstamp[i] != rel:
                    tstamp[i] = rel
                    touched[n_touched] = i
                    n_touched += 1
        work += n_active
        # y is not written until the next loop, so forces and prox can share one. (Dense
        # iterations index bead k itself; np.int64(k), because numba types a prange
        # index unsigned and would unify it with the int64 of active[k] as a float.)
        if n_active >= PAR_MIN:
            for k in prange(n_active):
                _bead_update(k, np.int64(k) if dense else active[k], y, x, x0, radii,
                             indptr, nbr, kind, inv_deq, step, f_fr, max_move, xn, gbuf,
                             rbuf, dense, slot_ref, pair_force)
        else:
            for k in range(n_active):
                _bead_update(k, np.int64(k) if dense else active[k], y, x, x0, radii,
                             indptr, nbr, kind, inv_deq, step, f_fr, max_move, xn, gbuf,
                             rbuf, dense, slot_ref, pair_force)
        # One pass for both reductions. The max is exact in any order; of the restart
        # sum only the exact sum's sign is used, so that the decision does not depend on
        # the order of the active list (nor on whether the iteration is dense).
        gm = 0.0
        restart = 0.0
        restart_abs = 0.0
        for k in range(n_active):
            gk = gbuf[k]
            if gk > gm or gk != gk:
                gm = gk
                if gk != gk:
                    break
            rk = rbuf[k]
            restart += rk
            restart_abs += abs(rk)
        uphill = False
        if gm == gm:  # NaN: the restart sum is not needed (DIVERGED below)
            uphill = _sum_is_positive(rbuf, n_active, restart, restart_abs)
        if accelerate:
            theta_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * theta * theta))
            beta = (theta - 1.0) / theta_new
            if uphill:  # momentum points uphill: drop it
                theta_new = 1.0
                beta = 0.0
        else:
            theta_new = 1.0
            beta = 0.0
        hs2 = half_skin * half_skin
        if n_active >= PAR_MIN:
            for k in prange(n_active):
                flag[k] = _momentum(np.int64(k) if dense else active[k], x, y, xn, beta,
                                    ref_pos, hs2)
        else:
            for k in range(n_active):
                flag[k] = _momentum(np.int64(k) if dense else active[k], x, y, xn, beta,
                                    ref_pos, hs2)
        # flag: 1 changed, 3 changed and beyond half the skin. The changed list is
        # written only when the next iteration is sparse (a dense one takes every bead).
        n_changed = 0
        rebuild = False
        for k in range(n_active):
            fk = flag[k]
            n_changed += fk & 1
            if fk > 1:
                rebuild = True
        if not _goes_dense(n_changed, n_touched, m, dense_div):
            n_changed = 0
            for k in range(n_active):
                if flag[k]:
                    changed[n_changed] = k if dense else active[k]
                    n_changed += 1
        theta = theta_new
        it += 1
        if not (gm < 1e12):  # NaN, runaway or a too-long step
            status = DIVERGED
            break
        if rebuild:
            status = REBUILD
            break
        if gm < tol:
            # Certify at x itself: over all beads, or (local) over the beads whose
            # mapping can have changed, the touched ones and their neighbours.
            if local:
                ep += 1
                n_cert = 0
                for k in range(n_touched):
                    c = touched[k]
                    if stamp[c] != ep:
                        stamp[c] = ep
                        changed[n_cert] = c
                        n_cert += 1
                    for s in range(indptr[c], indptr[c + 1]):
                        j = nbr[s]
                        if stamp[j] != ep:
                            stamp[j] = ep
                            changed[n_cert] = j
                            n_cert += 1
            else:
                n_cert = m
                for i in range(m):
                    changed[i] = i
            gm = _mapping_over(changed, n_cert, x, x0, radii, indptr, nbr, kind, inv_deq,
                               step, f_fr, gbuf)
            if gm < tol:
                status = CONVERGED
                break
            # Not there yet: drop the momentum and go on from x, with every bead whose
            # mapping was checked marked changed.
            theta = 1.0
            for k in range(n_touched):
                i = touched[k]
                y[i, 0] = x[i, 0]
                y[i, 1] = x[i, 1]
            n_changed = n_cert
    info[5] = theta
    if not (status == REBUILD and carry & CARRY_KEEP):
        # Leave y == x (the caller's invariant for the next local call).
        for k in range(n_touched):
            i = touched[k]
            y[i, 0] = x[i, 0]
            y[i, 1] = x[i, 1]
    epoch[0] = ep
    info[0] = it
    info[1] = status
    info[2] = gm
    info[3] = work
    info[4] = n_touched


@njit(cache=True, inline="always")
def _momentum(i, x, y, xn, beta, ref_pos, hs2):
    """Accept ``xn`` for bead i and extrapolate ``y``: 0 if the bead is at rest, 1 if its
    next update can differ from this one, 3 if ``y`` changed and bead i is farther than
    ``sqrt(hs2)`` from ``ref_pos``.

    At rest means ``y`` unchanged *and* equal to ``x``: only then is the bead's next
    update (same ``y``, same neighbours) the identity. A ``y`` that rounds to its old
    value while ``x`` moved by an ulp still carries momentum: the next update would set
    ``y = x``, so the bead stays in the active set (flag 1, which ``y`` itself did not
    move: no rebuild). This makes the sparse iterations the dense ones, bit for bit.
    """
    xnx = xn[i, 0]
    xny = xn[i, 1]
    yx = xnx + beta * (xnx - x[i, 0])
    yy = xny + beta * (xny - x[i, 1])
    x[i, 0] = xnx
    x[i, 1] = xny
    if yx != y[i, 0] or yy != y[i, 1]:
        y[i, 0] = yx
        y[i, 1] = yy
        ddx = xnx - ref_pos[i, 0]
        ddy = xny - ref_pos[i, 1]
        return 3 if ddx * ddx + ddy * ddy > hs2 else 1
    if yx != xnx or yy != xny:
        return 1
    return 0
