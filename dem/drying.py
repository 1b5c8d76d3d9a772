"""Quasi-static drying with bond breaking: ``simulate(params) -> Result``.

Beads shrink uniformly, ``R_i = rho * R_wet_i``, from ``rho = 1`` to
``rho_dry = Phi**(-1/3)`` (model.md section 2). After each increment the packing is
relaxed to its friction-limited equilibrium (``dem.relax``); overstretched bonds then
break, one at a time by default (model.md section 5).

Increments follow ``delta_eq(rho) = delta_hat * rho**(3m)`` (model.md section 8): the
schedule's own increment is capped so that the overlap of a bond held fixed by
friction shrinks by at most ``max_overlap_step * delta_eq`` per increment. Without the
cap, late increments at large ``Phi`` pull every bond past contact in one step.

Notes on the event modes. Under ``contact_loss`` a bond past contact already exerts no
force during the relaxation (the bridge force vanishes continuously at ``delta = 0``),
so breaking it changes no force: ``one`` and ``batch`` then give the same final state
(``one`` still logs the events in order of stretch). They differ under
``max_tension``, where a broken bond that is still compressed loses its capillary pull
and keeps only its Hertz repulsion, and the other bonds can recover after one break.
``bisection`` moves the load of each first break to within ``bisection_tolerance``
times ``delta_eq``; it changes the path, not the physics, at ~10x the cost.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from dem import _kernels as K
from dem import checkpoint as _checkpoint
from dem.packing import Packing
from dem.params import Params
from dem._local import EventRelaxer
from dem.relax import Contacts, Workspace, relax
from dem.result import EVENT_COLUMNS, Result, cluster_labels

__all__ = ["simulate", "build_packing", "drying_schedule"]

# A run whose schedule needs more increments than this is refused up front (clear
# error instead of an apparent hang); see ``drying_schedule``.
MAX_INCREMENTS = 5_000_000


def build_packing(params: Params) -> Packing:
    """The initial (wet) packing that ``params`` describe."""
    if params.disordered:
        from dem._disordered import disordered_disk

        return disordered_disk(params)
    from dem._lattice_disorder import ordered_disk

    return ordered_disk(params)


def drying_schedule(params: Params) -> np.ndarray:
    """Radius ratios ``rho_1 > rho_2 > ... = rho_dry`` of the drying increments.

    The schedule's increment (``rho**3`` or ``rho`` linear, ``n_steps`` increments) is
    capped at ``d_rho <= max_overlap_step * delta_eq(rho) / 2``: shrinking two touching
    beads by ``d_rho`` each reduces their overlap by ``2*d_rho``.

    Raises
    ------
    ValueError
        If more than ``MAX_INCREMENTS`` increments would be needed.
    """
    rho_dry = params.rho_dry
    if params.phi == 1.0:
        return np.empty(0)
    dv = (1.0 - 1.0 / params.phi) / params.n_steps
    dr = (1.0 - rho_dry) / params.n_steps
    c = 0.5 * params.max_overlap_step * params.delta_hat
    e = 3.0 * params.m
    out = []
    rho = 1.0
    while rho > rho_dry:
        if params.schedule == "volume":
            nxt = max(rho ** 3 - dv, 1.0 / params.phi) ** (1.0 / 3.0)
        else:
            nxt = rho - dr
        nxt = max(nxt, rho - c * rho ** e)
        if nxt <= rho_dry * (1.0 + 1e-13):
            nxt = rho_dry
        out.append(nxt)
        rho = nxt
        if len(out) > MAX_INCREMENTS:
            raise ValueError(
                f"drying needs more than {MAX_INCREMENTS} increments at delta_hat="
                f"{params.delta_hat:g}, phi={params.phi:g}; raise max_overlap_step")
    return np.array(out)


class _Run:
    """Mutable state of one run (kept apart from the frozen Params)."""

    def __init__(self, params: Params, packing: Packing, relaxation: str):
        self.p = params
        self.wet = np.ascontiguousarray(packing.radii, dtype=np.float64)
        self.x = np.ascontiguousarray(packing.positions, dtype=np.float64).copy()
        self.bonds = np.ascontiguousarray(packing.bonds, dtype=np.int64).reshape(-1, 2)
        self.intact = np.ones(len(self.bonds), dtype=bool)
        self.rho = 1.0
        self.radii = self.wet.copy()
        self.contacts = Contacts(self.bonds, self.intact, self.x, self.radii)
        self.events = []
        self.iterations = 0
        self.work = 0
        self.relaxations = 0
        self.unconverged = 0
        self.max_residual = 0.0
        self.step_index = 0
        # "fire" relaxes the drying increments inertially and the events with FISTA.
        self.accelerate = params.solver in ("fista", "fire")
        self.inertial = params.solver == "fire"
        self.keep_momentum = params.rebuild_momentum == "keep"
        self._delta = np.empty(len(self.bonds))
        self._last_disp = None
        self._last_drho = 1.0
        self._last_converged = False
        self.ws = Workspace(len(self.x))
        self.local = (EventRelaxer(self.bonds, len(self.x), params.criterion, self.ws)
                      if relaxation == "local" else None)

    # -- pieces -----------------------------------------------------------------------
    def set_radius(self, rho):
        self.rho = rho
        np.multiply(self.wet, rho, out=self.radii)

    def relax(self, x, seeds=None):
        """Relax ``x`` (in place) anchored at its own start, at the current radius."""
        p = self.p
        rep = relax(x, x.copy(), self.radii, self.contacts, p.delta_eq(self.rho),
                    p.friction_at(self.rho), tol=p.tol, max_iter=p.max_iter,
                    accelerate=self.accelerate, seeds=seeds, workspace=self.ws,
                    keep_momentum=self.keep_momentum,
                    inertial=self.inertial and seeds is None)
        self._count(rep)
        return rep

    def _count(self, rep):
        self.iterations += rep.iterations
        self.work += rep.work
        self.relaxations += 1
        if not rep.converged:
            self.unconverged += 1
        self._last_converged = rep.converged
        self.max_residual = max(self.max_residual, rep.residual)

    def overstretched(self, x):
        """Indices of intact bonds meeting the break criterion, and all bond stretches."""
        K.overlaps(x, self.radii, self.bonds, self._delta)
        deq = self.p.delta_eq(self.rho)
        stretch = 1.0 - self._delta / deq
        if self.p.criterion == "contact_loss":
            hit = self._delta <= 0.0
        else:
            hit = self._delta < deq / 3.0
        hit &= self.intact
        return np.flatnonzero(hit), stretch

    def choose(self, hit, s):
        """Bonds to break now: all of them (batch) or the most overstretched one.

        ``hit`` sorted bond indices, ``s`` their stretches. Ties: every bond within
        ``tie_tolerance`` of the largest stretch is tied, and the smallest bond index
        wins (symmetric lattices produce exact ties).
        """
        if self.p.events == "batch":
            return hit
        tied = hit[s >= s.max() - self.p.tie_tolerance]
        return tied[:1]  # ``hit`` is sorted, so this is the smallest index

    def break_until_stable(self):
        """Event loop at the current radius: break, re-relax, repeat until none is due.

        Called right after a global relaxation of ``self.x``. With the local path each
        event costs what it touches (``dem._local``); the global path re-checks every
        bond and re-certifies every bead after each event (the reference).
        """
        loc = self.local
        if loc is not None:
            p = self.p
            loc.sync(self.x, self.radii, self.contacts, p.delta_eq(self.rho),
                     p.friction_at(self.rho), self.intact, self._last_converged)
        deq = self.p.delta_eq(self.rho)
        while True:
            if loc is None:
                hit, stretch = self.overstretched(self.x)
                s = stretch[hit]
            else:
                hit = loc.due()
                s = 1.0 - loc.delta[hit] / deq
            if len(hit) == 0:
                return
            chosen = self.choose(hit, s)
            for b in chosen:
                self.contacts.break_bond(b)
                self.events.append((self.step_index, self.rho, int(b), int(self.bonds[b, 0]),
                                    int(self.bonds[b, 1]), float(s[np.searchsorted(hit, b)])))
            seeds = np.unique(self.bonds[chosen].ravel())
            if loc is None:
                self.relax(self.x, seeds=seeds)
            else:
                for b in chosen:
                    loc.broke(b)
                p = self.p
                self._count(loc.relax(self.x, seeds, tol=p.tol, max_iter=p.max_iter,
                                      accelerate=self.accelerate,
                                      keep_momentum=self.keep_momentum))

    def advance(self, rho_new):
        """One drying increment to ``rho_new``, with its events."""
        if self.p.events == "bisection":
            self._advance_bisection(rho_new)
        else:
            drho = self.rho - rho_new
            self.set_radius(rho_new)
            self.relax_increment(drho)
            self.break_until_stable()

    def relax_increment(self, drho):
        """Relax after a radius change, anchored at the current state.

        With ``predictor="secant"`` the solver starts from the anchor plus the previous
        increment's relaxation displacement scaled by the ratio of radius steps (beads
        that slid keep sliding); the anchor, and so the problem solved, is unchanged.
        """
        x0 = self.x.copy()
        if self.p.predictor == "secant" and self._last_disp is not None and drho > 0:
            self.x += self._last_disp * (drho / self._last_drho)
        p = self.p
        rep = relax(self.x, x0, self.radii, self.contacts, p.delta_eq(self.rho),
                    p.friction_at(self.rho), tol=p.tol, max_iter=p.max_iter,
                    accelerate=self.accelerate, seeds=None, workspace=self.ws,
                    keep_momentum=self.keep_momentum, inertial=self.inertial)
        self._count(rep)
        self._last_disp = self.x - x0
        self._last_drho = drho
        return rep

    def _advance_bisection(self, rho_target):
        # Bracket [rho_b, rho_a]: no break due at rho_a (state x_a), one due at rho_b.
        while self.rho > rho_target:
            rho_a, x_a = self.rho, self.x.copy()
            rho_b = rho_target
            self.set_radius(rho_b)
            trial = x_a.copy()
            self.relax(trial)
            if len(self.overstretched(trial)[0]) == 0:
                self.x = trial
                return
            width = self.p.bisection_tolerance * self.p.delta_eq(rho_b)
            while rho_a - rho_b > width:
                mid = 0.5 * (rho_a + rho_b)
                self.set_radius(mid)
                trial = x_a.copy()
                self.relax(trial)
                if len(self.overstretched(trial)[0]):
                    rho_b = mid
                else:
                    rho_a, x_a = mid, trial
            self.set_radius(rho_b)
            self.x = x_a.copy()
            self.relax(self.x)
            self.break_until_stable()

    def frame(self):
        return {
            "step": self.step_index, "rho": self.rho, "positions": self.x.copy(),
            "radii": self.radii.copy(), "bonds": self.bonds, "intact": self.intact.copy(),
            "u": 3 * len(self.x) - int(np.count_nonzero(self.intact)),
            "events_so_far": len(self.events),
        }


def simulate(params: Params, *, progress: bool = False, observer=None,
             relaxation: str = "local", threads: int | None = 1, checkpoint=None,
             checkpoint_every: int = 1) -> Result:
    """Dry the packing of ``params`` from wet to dry, breaking overstretched bonds.

    Parameters
    ----------
    params : Params
        Dimensionless groups and options (reduced units).
    progress : bool
        Show a tqdm progress bar (fraction of the drying schedule) on stderr.
    observer : callable, optional
        Called as ``observer(frame)`` after every drying increment (and once for the
        wet state, step 0) with a dict: ``step``, ``rho``, ``positions (M,2)``,
        ``radii (M,)``, ``bonds (B0,2)``, ``intact (B0,)``, ``u``, ``events_so_far``.
    relaxation : {"local", "global"}
        How the relaxation after a bond break is done: grown from the broken bond and
        certified over the beads it touched (default, cost proportional to the event,
        ``dem._local``), or over every bead with every bond re-checked (the slow
        reference). Both meet the same force tolerance at every bead.
    threads : int or None
        Numba threads for the per-bead loops of large active sets (default 1: runs are
        usually many at once on shared cores, where threads wait on each other; None:
        numba's current setting). The result does not depend on it, bit for bit.
        Loading the solver starts numba's thread pool, whichever the count; GNU
        OpenMP's pool does not survive ``fork``, so fork worker processes before the
        first run, or use the ``forkserver`` or ``spawn`` start method (as the sweeps
        do, ``compare/sweep/_pool_preload.py``).
    checkpoint : str or Path, optional
        Checkpoint file (``dem.checkpoint``). If it exists the run resumes from it
        (it must be for the same ``params``); the state is written to it, atomically,
        every ``checkpoint_every`` increments and at the end. The resumed run's final
        state is the uninterrupted run's, bit for bit.
    checkpoint_every : int
        Increments between checkpoints (default 1).

    Returns
    -------
    Result

    Examples
    --------
    >>> r = simulate(Params(phi=1.0, delta_hat=0.1, friction=0.05, disk_radius=2))
    >>> r.M, r.bonds_intact, r.u
    (19, 42, 15)
    """
    if not isinstance(params, Params):
        raise ValueError(f"params must be a dem.Params, got {type(params).__name__}")
    if relaxation not in ("local", "global"):
        raise ValueError(f"relaxation must be 'local' or 'global', got {relaxation!r}")
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int) \
            or checkpoint_every < 1:
        raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")
    args = (params, progress, observer, relaxation, checkpoint, checkpoint_every)
    if threads is None:
        return _simulate(*args)
    import numba

    if not isinstance(threads, int) or isinstance(threads, bool) \
            or not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
        raise ValueError(f"threads must be an integer in 1..{numba.config.NUMBA_NUM_THREADS}"
                         f", got {threads!r}")
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return _simulate(*args)
    finally:
        numba.set_num_threads(before)


def _simulate(params, progress, observer, relaxation, checkpoint=None,
              checkpoint_every=1):
    t0 = time.perf_counter()
    packing = build_packing(params)
    schedule = drying_schedule(params)
    run = _Run(params, packing, relaxation)
    run.initial = run.x.copy()
    done, elapsed = 0, 0.0
    if checkpoint is not None and Path(checkpoint).exists():
        done, elapsed = _checkpoint.load(checkpoint, run)
    else:
        run.relax(run.x)  # the wet packing is force balanced by construction; check it
        run.break_until_stable()
        if observer is not None:
            observer(run.frame())
    bar = None
    if progress:
        from tqdm.auto import tqdm

        # tqdm's ETA is the remaining increments at the mean rate so far.
        bar = tqdm(total=len(schedule), initial=done, unit="incr", desc="drying",
                   leave=False)
    try:
        for k in range(done + 1, len(schedule) + 1):
            run.step_index = k
            run.advance(float(schedule[k - 1]))
            if observer is not None:
                observer(run.frame())
            if checkpoint is not None and (k % checkpoint_every == 0 or k == len(schedule)):
                _checkpoint.save(checkpoint, run, k, elapsed + time.perf_counter() - t0)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(events=len(run.events),
                                u=3 * len(run.x) - int(run.intact.sum()), refresh=False)
    finally:
        if bar is not None:
            bar.close()
    if len(schedule):
        run.set_radius(float(schedule[-1]))
    events = pd.DataFrame(run.events, columns=list(EVENT_COLUMNS))
    events = events.astype({"step": np.int64, "rho": np.float64, "bond": np.int64,
                            "i": np.int64, "j": np.int64, "stretch": np.float64})
    wall = elapsed + time.perf_counter() - t0
    return Result(
        params=params, positions=run.x, radii=run.radii.copy(),
        initial_positions=run.initial,
        wet_radii=run.wet.copy(), bonds=run.bonds, intact=run.intact.copy(),
        labels=cluster_labels(len(run.x), run.bonds, run.intact), events=events,
        iterations=run.iterations, wall_s=wall,
        stats={"relaxations": run.relaxations, "unconverged": run.unconverged,
               "increments": int(len(schedule)), "max_residual": run.max_residual,
               "bead_updates": run.work},
    )
