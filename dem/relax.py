"""Mechanical equilibrium with static substrate friction (model.md section 4).

Each load increment (a radius change, a broken bond) starts from positions ``x0`` and
solves the rate-independent problem

    min_x  U(x) + f_fr * sum_i |x_i - x0_i|

by proximal gradient: a gradient step, then a vector soft-threshold of each bead's
displacement from ``x0``. ``solver="fista"`` adds Nesterov momentum with gradient-based
adaptive restart; ``solver="proximal"`` is the plain method kept as the reference;
``solver="fire"`` relaxes the drying increments with FIRE 2.0's inertial adaptation
over the same proximal displacement (``dem._fire``) and the events with FISTA. The
step of bead i is ``1/D_i``, with ``D_i`` twice the largest eigenvalue of the sum of its
contacts' 2x2 stiffness blocks (normal stiffness ``~ sqrt(R_eff/delta_eq)`` each, which
grows steeply as beads dry), a diagonal majoriser of the pair Hessian
(``_kernels.stiffness_bound``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from dem import _fire
from dem import _kernels as K
from dem import _neighbours

__all__ = ["Contacts", "RelaxReport", "Workspace", "relax"]

# Neighbour-list skin [R_wet]: non-bonded pairs closer than R_i + R_j + skin are listed;
# the list is rebuilt when a bead has moved more than skin/2 since it was built.
_SKIN = 0.3
# A diverged relaxation (step too long for a stiffening contact) is retried from its
# start with the step divided by _STEP_CUT, at most _MAX_RETRIES times.
_STEP_CUT = 4.0
_MAX_RETRIES = 12


class Contacts:
    """CSR neighbour list: intact bonds plus nearby non-bonded pairs.

    Parameters
    ----------
    bonds : (B0, 2) int64
        Initial bond list.
    intact : (B0,) bool
        Which bonds are intact; the object keeps a reference and :meth:`break_bond`
        updates it.
    positions : (M, 2) float64
        Current centres [R_wet].
    radii : (M,) float64
        Current radii [R_wet] (only the largest matters for the cutoff; radii only
        shrink, so a list built earlier stays a superset).
    """

    def __init__(self, bonds, intact, positions, radii, *, skin=_SKIN):
        self.bonds = bonds
        self.intact = intact
        self.n = positions.shape[0]
        self.skin = float(skin)
        self.build(positions, radii)

    #: The arrays of a built list (all replaced by a rebuild).
    _LIST_ARRAYS = ("pairs", "pair_kind", "indptr", "nbr", "kind", "slot_ref", "pair_force",
                    "pair_reff", "bond_slots", "bond_pair")

    def build(self, positions, radii):
        """Rebuild the list around ``positions`` (cell list and counting sorts in numba,
        ``dem._neighbours``; the same arrays as :meth:`build_reference`)."""
        # Let the old list go first: at 10^6 beads it is ~0.3 kB per bead, which would
        # otherwise add to the rebuild's peak (nothing else holds on to these arrays).
        for name in self._LIST_ARRAYS:
            setattr(self, name, None)
        n = self.n
        live = np.flatnonzero(self.intact)
        bonded = np.ascontiguousarray(self.bonds[live], dtype=np.int64)
        pos = np.ascontiguousarray(positions, dtype=np.float64)
        if n > 1:
            near = _neighbours.near_pairs(pos, 2.0 * float(radii.max()) + self.skin, bonded)
        else:
            near = np.empty((0, 2), dtype=np.int64)
        pairs = np.concatenate([bonded, near])
        kind = np.concatenate([np.ones(len(bonded), np.int8), np.zeros(len(near), np.int8)])
        indptr, nbr, order = _neighbours.csr(n, pairs)
        self._store(live, pairs, kind, indptr, nbr, order, pos, radii)

    def build_reference(self, positions, radii):
        """The list by scipy's k-d tree and numpy sorts: the slow reference of
        :meth:`build`."""
        n = self.n
        live = np.flatnonzero(self.intact)
        bonded = self.bonds[live]
        if n > 1:
            cutoff = 2.0 * float(radii.max()) + self.skin
            near = cKDTree(positions).query_pairs(cutoff, output_type="ndarray").astype(np.int64)
            near.sort(axis=1)
            near_key = near[:, 0] * n + near[:, 1]
            bond_key = bonded[:, 0] * n + bonded[:, 1]
            near = near[~np.isin(near_key, bond_key)]
            near = near[np.argsort(near[:, 0] * n + near[:, 1], kind="stable")]
        else:
            near = np.empty((0, 2), dtype=np.int64)
        pairs = np.concatenate([bonded, near]).astype(np.int64)
        kind = np.concatenate([np.ones(len(bonded), np.int8), np.zeros(len(near), np.int8)])
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.argsort(src, kind="stable")
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
        self._store(live, pairs, kind, indptr, dst[order], order, positions, radii)

    def _store(self, live, pairs, kind, indptr, nbr, order, positions, radii):
        """Keep a built list and derive the slot maps the solver and the breaks use."""
        n_pairs = len(pairs)
        self.nbr = np.ascontiguousarray(nbr, dtype=np.int64)
        self.kind = np.ascontiguousarray(np.concatenate([kind, kind])[order])
        self.indptr = indptr
        slot_of = np.empty(2 * n_pairs, dtype=np.int64)
        slot_of[order] = np.arange(2 * n_pairs)
        self.bond_slots = np.full((len(self.bonds), 2), -1, dtype=np.int64)
        self.bond_slots[live, 0] = slot_of[: len(live)]
        self.bond_slots[live, 1] = slot_of[n_pairs: n_pairs + len(live)]
        self.pairs = np.ascontiguousarray(pairs, dtype=np.int64)
        self.pair_kind = kind
        # slot s of the CSR holds pair order[s] (from its first bead) or order[s] - P
        # (from its second): dense solver iterations evaluate each pair once and gather.
        self.slot_ref = np.ascontiguousarray(order, dtype=np.int64)
        self.pair_force = np.zeros((n_pairs, 2))
        self.pair_reff = np.zeros(n_pairs)  # solver scratch, filled per solve
        self.bond_pair = np.full(len(self.bonds), -1, dtype=np.int64)
        self.bond_pair[live] = np.arange(len(live))
        self.ref_pos = np.ascontiguousarray(positions, dtype=np.float64).copy()
        self.built_rmax = float(radii.max()) if self.n else 0.0

    def break_bond(self, b):
        """Mark bond ``b`` broken; its pair stays listed as a non-bonded (Hertz) contact."""
        self.intact[b] = False
        slots = self.bond_slots[b]
        self.kind[slots[slots >= 0]] = 0
        self.bond_slots[b] = -1
        if self.bond_pair[b] >= 0:
            self.pair_kind[self.bond_pair[b]] = 0
            self.bond_pair[b] = -1


@dataclass
class RelaxReport:
    """Outcome of one relaxation: iterations, whether it converged, final mapping norm."""

    iterations: int
    converged: bool
    residual: float
    step: np.ndarray  # (M,) per-bead steps of the last attempt [R_wet/force]
    work: int = 0  # bead updates (active-set sizes summed over iterations)


class Workspace:
    """Scratch arrays of ``_kernels.prox_solve`` for M beads, kept between relaxations.

    Allocating them once instead of per relaxation keeps the cost of a relaxation after
    one bond break proportional to the beads it touches (``dem._local``).
    """

    #: Dense iterations when more than 1/dense_div of the beads changed: a cost knob
    #: only, the results are the same bit for bit (``benchmarks/bench_dense_threshold.py``
    #: sets it on the class).
    dense_div = K.DENSE_DIV

    def __init__(self, n):
        self.n = n
        self.y = np.zeros((n, 2))
        self.xn = np.zeros((n, 2))
        self.gbuf = np.zeros(n)
        self.rbuf = np.zeros(n)
        self.flag = np.zeros(n, dtype=np.int8)
        self.stamp = np.full(n, -1, dtype=np.int64)
        self.tstamp = np.full(n, -1, dtype=np.int64)
        self.active = np.zeros(n, dtype=np.int64)
        self.changed = np.zeros(n, dtype=np.int64)
        self.touched = np.zeros(n, dtype=np.int64)
        self.epoch = np.zeros(2, dtype=np.int64)
        self.info = np.zeros(6)
        self.fire_state = np.zeros(3)  # dt, alpha, downhill count of a FIRE solve

    def solve(self, x, x0, radii, contacts, delta_eq, f_fr, step, tol, max_iter,
              accelerate, seeds, max_move, local, carry=0, dense_div=None):
        """One ``prox_solve`` call; returns ``info`` (iterations, status, residual, work,
        touched count, theta). ``local`` needs ``self.y == x`` on entry; ``carry`` as in
        ``prox_solve``."""
        K.prox_solve(x, x0, radii, contacts.indptr, contacts.nbr, contacts.kind,
                     contacts.pairs, contacts.pair_kind, contacts.slot_ref,
                     contacts.pair_force, contacts.pair_reff, delta_eq,
                     f_fr, step, tol, max_iter, accelerate, seeds, contacts.ref_pos,
                     0.5 * contacts.skin, max_move, self.info, self.y, self.xn, self.gbuf,
                     self.rbuf, self.flag, self.stamp, self.tstamp, self.active,
                     self.changed, self.touched, self.epoch, local, carry,
                     self.dense_div if dense_div is None else dense_div)
        return self.info

    def fire(self, x, x0, radii, contacts, delta_eq, f_fr, step, tol, max_iter, max_move,
             resume):
        """One ``_fire.fire_solve`` call (velocity in ``y``, scratch in ``xn``); returns
        ``info`` as :meth:`solve`. Leaves ``y == x`` unless it stops for a rebuild (the
        velocity is kept for ``resume``)."""
        _fire.fire_solve(x, x0, radii, contacts.indptr, contacts.pairs, contacts.pair_kind,
                         contacts.slot_ref, contacts.pair_force, contacts.pair_reff,
                         delta_eq, f_fr, step, 1.0 / step, tol, max_iter,
                         contacts.ref_pos, 0.5 * contacts.skin, max_move, self.y, self.rbuf,
                         self.xn, self.fire_state, self.info, resume)
        if int(self.info[1]) != K.REBUILD:
            self.y[:] = x
        return self.info

    def touched_beads(self):
        """Beads written by the last solve (a view; copy it to keep it)."""
        return self.touched[: int(self.info[4])]


def free_rows(radii, delta_eq):
    """Curvature used for beads without any contact [force/R_wet], ``(M,)`` or scalar.

    Such a bead feels no force, so any step is safe; it gets the bound of one bond to an
    equal bead at ``delta_eq``, ``2 sqrt(R_eff/delta_eq)``, which depends only on the
    bead (so the local relaxation can compute it per bead).
    """
    return 2.0 * np.sqrt(0.5 * radii / delta_eq)


def relax(x, x0, radii, contacts, delta_eq, f_fr, *, tol=1e-8, max_iter=200_000,
          accelerate=True, seeds=None, per_bead_steps=True, workspace=None,
          keep_momentum=False, inertial=False) -> RelaxReport:
    """Relax ``x`` in place to the friction-limited equilibrium anchored at ``x0``.

    Parameters
    ----------
    x : (M, 2) float64, C-contiguous
        Start; overwritten with the result [R_wet].
    x0 : (M, 2) float64
        Anchor of the increment [R_wet].
    radii : (M,) float64
        Current radii [R_wet].
    contacts : Contacts
        Neighbour list (rebuilt here when beads move far).
    delta_eq : float
        Current equilibrium compression [R_wet].
    f_fr : float
        Friction threshold [force].
    tol : float
        Gradient-mapping tolerance [force], certified over all beads.
    max_iter : int
        Iteration cap for this relaxation (all restarts together).
    accelerate : bool
        FISTA with adaptive restart (True) or plain proximal gradient (False).
    seeds : array of int, optional
        Beads whose force changed since the last equilibrium; default all.
    per_bead_steps : bool
        Step ``1/D_i`` per bead (diagonal majoriser, default) or ``1/max D_i`` for all.
    workspace : Workspace, optional
        Scratch arrays to reuse (allocated here if not given).
    keep_momentum : bool
        Carry the solver's momentum across a neighbour-list rebuild instead of starting
        again from rest (``Params.rebuild_momentum="keep"``). The equilibrium meets the
        same tolerance; the iterates, and so the path through this non-convex problem,
        differ.
    inertial : bool
        Relax with FIRE 2.0's inertial adaptation (``dem._fire``, ``Params.solver=
        "fire"``) instead of (accelerated) proximal gradient; every bead is updated in
        every iteration (``seeds`` and ``accelerate`` are not used), and its velocity
        is kept across a neighbour-list rebuild. The same certificate, ``tol`` on the
        gradient mapping over all beads.

    Returns
    -------
    RelaxReport
    """
    n = x.shape[0]
    if n and float(radii.max()) > contacts.built_rmax:
        contacts.build(x, radii)  # radii grew (bisection steps back up): list may miss pairs
    all_beads = np.arange(n, dtype=np.int64)
    seeds = all_beads if seeds is None else np.ascontiguousarray(seeds, dtype=np.int64)
    ws = workspace if workspace is not None else Workspace(n)
    start = x.copy()
    # A legitimate gradient step moves a bead by a fraction of an overlap; a quarter of
    # the smallest radius is far beyond that (see ``prox_solve``).
    max_move = 0.25 * float(radii.min()) if n else 1.0
    work = 0
    total = 0
    cut = 1.0
    retries = 0
    keep = K.CARRY_KEEP if keep_momentum else 0  # prox_solve's carry bits
    carry = keep
    while True:
        rows = np.empty(n)
        lip = K.stiffness_bound(x, radii, contacts.indptr, contacts.nbr, contacts.kind,
                                delta_eq, rows)
        if not per_bead_steps and lip > 0:
            rows[:] = lip
        free = rows <= 0
        if free.any():
            rows[free] = free_rows(radii[free], delta_eq)
        step = 1.0 / (rows * cut)
        if inertial:
            info = ws.fire(x, x0, radii, contacts, delta_eq, f_fr, step, tol,
                           max(max_iter - total, 1), max_move,
                           bool(carry & K.CARRY_RESUME))
        else:
            info = ws.solve(x, x0, radii, contacts, delta_eq, f_fr, step, tol,
                            max(max_iter - total, 1), accelerate, seeds, max_move, False,
                            carry)
        total += int(info[0])
        work += int(info[3])
        status = int(info[1])
        carry = keep
        if status == K.REBUILD and total < max_iter:
            contacts.build(x, radii)
            seeds = all_beads
            carry = keep | (K.CARRY_RESUME if keep or inertial else 0)  # resume from it
            continue
        if status == K.REBUILD and (keep or inertial):
            ws.y[:] = x  # capped mid-rebuild: restore the invariant y == x
        if status == K.DIVERGED and retries < _MAX_RETRIES:
            retries += 1
            cut *= _STEP_CUT
            x[:] = start
            contacts.build(x, radii)
            seeds = all_beads
            continue
        if status == K.DIVERGED:
            x[:] = start  # never hand back a NaN state
        return RelaxReport(iterations=total, converged=status == K.CONVERGED,
                           residual=float(info[2]), step=step, work=work)
