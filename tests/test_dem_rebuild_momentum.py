"""Params.rebuild_momentum="keep": the solver's momentum carried across neighbour-list
rebuilds. The same tolerance at every bead, fewer iterations where beads slide far, runs
as deterministic as the default's; the default itself is untouched."""

import numpy as np
import pytest

import dem
from dem.relax import Contacts, relax


def shrunk_lattice(disk_radius, rho=0.97, seed=0):
    """A bonded lattice disk shrunk at once by 3% and jostled: it contracts by about a
    bead radius at the rim, several rebuilds' worth of sliding (skin/2 = 0.15)."""
    pk = dem.lattice_disk(disk_radius, delta_hat=0.1)
    x = pk.positions + np.random.default_rng(seed).normal(0.0, 2e-3, pk.positions.shape)
    return x, pk.radii * rho, pk.bonds, 0.1 * rho ** 6.75


def relax_counting_builds(keep, friction, disk_radius=25):
    x0, radii, bonds, deq = shrunk_lattice(disk_radius)
    x = x0.copy()
    c = Contacts(bonds, np.ones(len(bonds), bool), x, radii)
    builds = [0]
    build = c.build

    def counted(*a):
        builds[0] += 1
        return build(*a)

    c.build = counted
    rep = relax(x, x0.copy(), radii, c, deq, friction, tol=1e-8, keep_momentum=keep)
    return x, rep, builds[0], (x0, radii, c, deq, friction)


def max_mapping(x, x0, radii, c, deq, friction):
    """Largest gradient-mapping norm at x (the solver's own certificate, recomputed)."""
    from dem import _kernels as K

    rows = np.empty(len(x))
    K.stiffness_bound(x, radii, c.indptr, c.nbr, c.kind, deq, rows)
    step = 1.0 / rows
    out = np.zeros(len(x))
    every = np.arange(len(x), dtype=np.int64)
    return K._mapping_over(every, len(x), x, x0, radii, c.indptr, c.nbr, c.kind, 1.0 / deq,
                           step, friction, out)


@pytest.mark.parametrize("friction", [0.0, 1e-4])
def test_keeping_momentum_meets_the_same_tolerance_in_fewer_iterations(friction):
    _, slow, builds_slow, _ = relax_counting_builds(False, friction)
    x, fast, builds_fast, problem = relax_counting_builds(True, friction)
    assert builds_slow >= 3 and builds_fast >= 3  # the case does exercise rebuilds
    assert slow.converged and fast.converged
    assert fast.residual < 1e-8
    assert max_mapping(x, *problem) < 1e-8  # certified over every bead, recomputed
    # Frictionless, every bead slides the whole way and each restart from rest costs
    # most; with friction the sliding stops earlier.
    assert fast.iterations < (0.8 if friction == 0 else 0.95) * slow.iterations


def test_keep_runs_are_deterministic_and_thread_independent():
    p = dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=10,
                   rebuild_momentum="keep")
    a = dem.simulate(p, threads=1)
    b = dem.simulate(p, threads=2)
    assert (a.positions == b.positions).all() and (a.intact == b.intact).all()
    assert a.events.equals(b.events)
    assert a.stats["unconverged"] == 0 and a.stats["max_residual"] < p.tol


def test_keep_changes_the_iterates_but_not_the_physics_on_a_small_packing():
    base = dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=14)
    restart = dem.simulate(dem.Params(**base))
    keep = dem.simulate(dem.Params(**base, rebuild_momentum="keep"))
    assert keep.stats["unconverged"] == 0
    assert keep.iterations < restart.iterations
    # A different path through a non-convex problem: some events move, the count of
    # broken bonds stays within a few percent (the ensembles are in dem_scale_notes.md).
    broken_restart = restart.bonds_initial - restart.bonds_intact
    broken_keep = keep.bonds_initial - keep.bonds_intact
    assert abs(broken_keep - broken_restart) <= 0.05 * broken_restart


def test_the_option_is_validated_and_defaults_to_restart():
    assert dem.Params(phi=2, delta_hat=0.1, friction=0, disk_radius=3).rebuild_momentum \
        == "restart"
    with pytest.raises(ValueError, match="rebuild_momentum"):
        dem.Params(phi=2, delta_hat=0.1, friction=0, disk_radius=3, rebuild_momentum="x")
