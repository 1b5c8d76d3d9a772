"""Relaxation after a bond break with work proportional to what the break touches.

After a drying increment the whole packing is relaxed and certified (``dem.relax``).
Each bond break at that radius then changes the force on its two ends only; this
module relaxes from there and keeps everything else out of the per-event cost:

- the solver's scratch arrays, the anchor and the per-bead steps persist between
  events; a step is recomputed only for beads whose position or neighbours' positions
  changed since it was computed (the same formula on the same inputs, so the same bits
  as recomputing all of them);
- convergence is certified over the touched beads and their neighbours: every other
  bead keeps a residual below the tolerance, a proof given in ``_kernels.prox_solve``;
- bond overlaps, and the list of bonds due to break, are updated for the bonds of the
  beads that moved.

A relaxation that reaches the same first certificate as the global path (``relax``
over all beads) gives the same positions bit for bit; they can differ only when the
first certificate fails and the two paths resume from different sets of beads (by
less than the tolerance allows).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dem import _kernels as K
from dem.relax import RelaxReport, Workspace, free_rows

__all__ = ["EventRelaxer"]

_STEP_CUT = 4.0
_MAX_RETRIES = 12
CONTACT_LOSS = 0
MAX_TENSION = 1


@njit(cache=True)
def _refresh_steps(pos, radii, indptr, nbr, kind, delta_eq, beads, n, stamp, epoch,
                   rows, step, free_row):
    """Recompute ``rows`` and ``step = 1/rows`` for ``beads[:n]`` and their neighbours.

    ``free_row (M,)``: the row of a bead without contacts (``relax.free_rows``).
    """
    ep = epoch[0] + 1
    epoch[0] = ep
    for k in range(n):
        c = beads[k]
        for s in range(indptr[c] - 1, indptr[c + 1]):
            i = c if s < indptr[c] else nbr[s]
            if stamp[i] == ep:
                continue
            stamp[i] = ep
            row = K._stiffness_row(i, pos, radii, indptr, nbr, kind, delta_eq)
            if row <= 0.0:
                row = free_row[i]
            rows[i] = row
            step[i] = 1.0 / row


@njit(cache=True, inline="always")
def _is_due(delta, deq, criterion):
    if criterion == CONTACT_LOSS:
        return delta <= 0.0
    return delta < deq / 3.0


@njit(cache=True)
def _update_bonds(pos, radii, bonds, inc_ptr, inc_bond, beads, n, intact, delta, deq,
                  criterion, hit_pos, hit_list, n_hit):
    """Overlaps of the bonds of ``beads[:n]``; keep ``hit_list[:n_hit[0]]`` (due bonds).

    The overlap is the expression of ``_kernels.overlaps`` (same bits).
    """
    for k in range(n):
        c = beads[k]
        for s in range(inc_ptr[c], inc_ptr[c + 1]):
            b = inc_bond[s]
            i = bonds[b, 0]
            j = bonds[b, 1]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            d = radii[i] + radii[j] - np.sqrt(dx * dx + dy * dy)
            delta[b] = d
            due = intact[b] and _is_due(d, deq, criterion)
            if due and hit_pos[b] < 0:
                hit_pos[b] = n_hit[0]
                hit_list[n_hit[0]] = b
                n_hit[0] += 1
            elif not due and hit_pos[b] >= 0:
                _drop(b, hit_pos, hit_list, n_hit)


@njit(cache=True)
def _drop(b, hit_pos, hit_list, n_hit):
    """Remove bond ``b`` from the due list (swap with the last)."""
    p = hit_pos[b]
    if p < 0:
        return
    last = hit_list[n_hit[0] - 1]
    hit_list[p] = last
    hit_pos[last] = p
    hit_pos[b] = -1
    n_hit[0] -= 1


class EventRelaxer:
    """State of the event relaxations at one radius (see the module docstring).

    Parameters
    ----------
    bonds : (B0, 2) int64
        Bond list of the run.
    n : int
        Bead count M.
    criterion : {"contact_loss", "max_tension"}
        Break criterion (``Params.criterion``).
    workspace : dem.relax.Workspace, optional
        Solver scratch to share with the run's global relaxations (which leave
        ``workspace.y`` equal to the positions, as the local solve needs).
    """

    def __init__(self, bonds, n, criterion, workspace=None):
        self.n = n
        self.bonds = bonds
        self.criterion = CONTACT_LOSS if criterion == "contact_loss" else MAX_TENSION
        ends = bonds.ravel()
        order = np.argsort(ends, kind="stable")
        self.inc_bond = np.ascontiguousarray(order // 2, dtype=np.int64)
        self.inc_ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(ends, minlength=n), out=self.inc_ptr[1:])
        self.ws = workspace if workspace is not None else Workspace(n)
        self.anchor = np.zeros((n, 2))
        self.rows = np.zeros(n)
        self.step = np.zeros(n)
        self.free_row = np.zeros(n)
        self.delta = np.zeros(len(bonds))
        self.hit_pos = np.full(len(bonds), -1, dtype=np.int64)
        self.hit_list = np.zeros(len(bonds), dtype=np.int64)
        self.n_hit = np.zeros(1, dtype=np.int64)
        self.marks = np.full(n, -1, dtype=np.int64)
        self.mark_epoch = np.zeros(1, dtype=np.int64)
        self.all_beads = np.arange(n, dtype=np.int64)
        self.dirty = np.zeros(0, dtype=np.int64)
        self.certified = False

    # -- after a global relaxation ----------------------------------------------------
    def sync(self, x, radii, contacts, delta_eq, f_fr, intact, certified):
        """Take over the state ``x`` (a certified equilibrium if ``certified``): O(M)."""
        self.radii = radii
        self.contacts = contacts
        self.delta_eq = float(delta_eq)
        self.f_fr = float(f_fr)
        self.intact = intact
        self.max_move = 0.25 * float(radii.min()) if self.n else 1.0
        self.anchor[:] = x
        self.ws.y[:] = x
        self.free_row[:] = free_rows(radii, self.delta_eq)
        self._refresh(x, self.all_beads)
        self.n_hit[0] = 0
        self.hit_pos[:] = -1
        _update_bonds(x, radii, self.bonds, self.inc_ptr, self.inc_bond, self.all_beads,
                      self.n, intact, self.delta, self.delta_eq, self.criterion,
                      self.hit_pos, self.hit_list, self.n_hit)
        self.dirty = np.zeros(0, dtype=np.int64)
        self.certified = bool(certified)

    def _refresh(self, x, beads):
        c = self.contacts
        _refresh_steps(x, self.radii, c.indptr, c.nbr, c.kind, self.delta_eq, beads,
                       len(beads), self.marks, self.mark_epoch, self.rows, self.step,
                       self.free_row)

    # -- events -----------------------------------------------------------------------
    def due(self):
        """Intact bonds meeting the break criterion, sorted (as ``np.flatnonzero``)."""
        return np.sort(self.hit_list[: self.n_hit[0]])

    def broke(self, b):
        """Bond ``b`` was broken (``Contacts.break_bond``): drop it from the due list."""
        _drop(int(b), self.hit_pos, self.hit_list, self.n_hit)

    def relax(self, x, seeds, *, tol, max_iter, accelerate, keep_momentum=False):
        """Relax ``x`` in place after the breaks at the ends ``seeds``; ``RelaxReport``
        (``keep_momentum`` as in :func:`dem.relax.relax`)."""
        c = self.contacts
        seeds = np.ascontiguousarray(seeds, dtype=np.int64)
        local = self.certified
        if not local:
            seeds = self.all_beads
        self._refresh(x, np.concatenate([self.dirty, seeds]))
        step = self.step
        total = work = retries = 0
        cut = 1.0
        touched = []
        keep = K.CARRY_KEEP if keep_momentum else 0  # prox_solve's carry bits
        carry = keep
        while True:
            info = self.ws.solve(x, self.anchor, self.radii, c, self.delta_eq, self.f_fr,
                                 step, tol, max(max_iter - total, 1), accelerate, seeds,
                                 self.max_move, local, carry)
            total += int(info[0])
            work += int(info[3])
            status = int(info[1])
            carry = keep
            touched.append(self.ws.touched_beads().copy())
            if status == K.REBUILD and total < max_iter:
                c.build(x, self.radii)
                self._refresh(x, self.all_beads)  # CSR order changed: every row anew
                step = self.step if cut == 1.0 else 1.0 / (self.rows * cut)
                seeds, local = self.all_beads, False
                carry = keep | (K.CARRY_RESUME if keep else 0)  # resume from it
                continue
            if status == K.REBUILD and keep:
                self.ws.y[:] = x  # capped mid-rebuild: restore the invariant y == x
            if status == K.DIVERGED and retries < _MAX_RETRIES:
                retries += 1
                cut *= _STEP_CUT
                x[:] = self.anchor  # the start of an event relaxation is its anchor
                self.ws.y[:] = x
                c.build(x, self.radii)
                self._refresh(x, self.all_beads)
                step = 1.0 / (self.rows * cut)
                seeds, local = self.all_beads, False
                continue
            break
        if status == K.DIVERGED:
            x[:] = self.anchor  # never hand back a NaN state
            self.ws.y[:] = x
        moved = np.concatenate(touched) if len(touched) > 1 else touched[0]
        if cut != 1.0:
            moved = self.all_beads  # steps were cut: every row anew next time
        # Re-anchor where beads moved (the next event starts from here), and update the
        # overlaps of their bonds.
        self.anchor[moved] = x[moved]
        _update_bonds(x, self.radii, self.bonds, self.inc_ptr, self.inc_bond, moved,
                      len(moved), self.intact, self.delta, self.delta_eq, self.criterion,
                      self.hit_pos, self.hit_list, self.n_hit)
        self.dirty = moved
        self.certified = status == K.CONVERGED
        return RelaxReport(iterations=total, converged=status == K.CONVERGED,
                           residual=float(info[2]), step=step, work=work)
