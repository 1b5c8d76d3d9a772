"""Local event relaxation against the global reference.

The local path (``dem._local``) certifies convergence over the beads an event touched;
``_kernels.prox_solve`` proves that every other bead keeps its residual below the
tolerance. These tests check that claim against the full certificate, and that both
paths end in the same bond state.
"""

import numpy as np
import pytest

import dem
from dem import _kernels as K
from dem.drying import _Run, build_packing
from dem.relax import free_rows, relax

PHYS = dict(phi=2.0, delta_hat=0.1, friction=0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_local_and_global_paths_break_the_same_bonds(seed):
    p = dem.Params(beads=150, disordered=True, seed=seed, **PHYS)
    a = dem.simulate(p, relaxation="local")
    b = dem.simulate(p, relaxation="global")
    assert len(a.events) > 20  # the case cracks
    np.testing.assert_array_equal(a.intact, b.intact)
    np.testing.assert_array_equal(a.events["bond"], b.events["bond"])
    # Positions agree to far below a bead radius (bit for bit unless a first local
    # certificate failed and the two paths resumed from different bead sets).
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)
    assert a.stats["unconverged"] == b.stats["unconverged"] == 0


def _full_mapping(run, x, anchor):
    """max_i |G_i| over every bead, with the global path's steps at ``anchor``."""
    c = run.contacts
    deq = run.p.delta_eq(run.rho)
    rows = np.empty(len(x))
    K.stiffness_bound(anchor, run.radii, c.indptr, c.nbr, c.kind, deq, rows)
    free = rows <= 0
    rows[free] = free_rows(run.radii[free], deq)
    g = np.empty_like(x)
    return K.gradient_mapping(x, anchor, run.radii, c.indptr, c.nbr, c.kind, deq,
                              run.p.friction_at(run.rho), 1.0 / rows, g)


def test_local_certificate_holds_for_every_bead():
    # Dry a disordered packing until it starts to crack, then run its events one by
    # one on the local path and check each local certificate against a full pass.
    p = dem.Params(beads=300, disordered=True, seed=4, **PHYS)
    run = _Run(p, build_packing(p), "local")
    run.relax(run.x)
    checked = 0
    for k, rho in enumerate(dem.drying.drying_schedule(p), start=1):
        run.step_index = k
        run.set_radius(float(rho))
        run.relax_increment(0.0)
        loc = run.local
        loc.sync(run.x, run.radii, run.contacts, p.delta_eq(run.rho), p.friction_at(run.rho),
                 run.intact, run._last_converged)
        while len(loc.due()) and checked < 25:
            b = int(loc.due()[0])
            run.contacts.break_bond(b)
            loc.broke(b)
            start = run.x.copy()
            rep = loc.relax(run.x, run.bonds[b], tol=p.tol, max_iter=p.max_iter,
                            accelerate=True)
            assert rep.converged
            # The full certificate, anchored where the event started, over all beads.
            assert _full_mapping(run, run.x, start) < p.tol
            # And the global path from the same start reaches the same state.
            xg = start.copy()
            rg = relax(xg, start.copy(), run.radii, run.contacts, p.delta_eq(run.rho),
                       p.friction_at(run.rho), tol=p.tol, seeds=run.bonds[b])
            assert rg.converged
            np.testing.assert_allclose(run.x, xg, atol=1e-7)
            checked += 1
        if checked >= 25:
            break
    assert checked == 25


def test_local_relaxation_work_is_proportional_to_the_event():
    # One break in a large stuck packing costs a few beads, not M.
    p = dem.Params(beads=1200, disordered=True, seed=0, phi=2.0, delta_hat=0.1,
                   friction=0.05)
    run = _Run(p, build_packing(p), "local")
    run.relax(run.x)
    run.break_until_stable()
    loc = run.local
    b = 17
    run.contacts.break_bond(b)
    loc.broke(b)
    rep = loc.relax(run.x, run.bonds[b], tol=p.tol, max_iter=p.max_iter, accelerate=True)
    assert rep.converged
    # Less than one pass over the packing in all, and a tenth of it touched.
    assert rep.work < len(run.x) and len(loc.dirty) < len(run.x) / 10
