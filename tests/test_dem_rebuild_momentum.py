"""Params.rebuild_momentum="keep": the solver's momentum carried across neighbour-list
rebuilds. The same tolerance at every bead, fewer iterations where beads slide far, runs
as deterministic as the default's; the default itself is untouched."""

import numpy as np
import pytest

import dem
from _shrunk_lattice import max_mapping, relax_counting_builds


@pytest.mark.parametrize("friction", [0.0, 1e-4])
def test_keeping_momentum_meets_the_same_tolerance_in_fewer_iterations(friction):
    _, slow, builds_slow, _ = relax_counting_builds(friction, keep_momentum=False)
    x, fast, builds_fast, problem = relax_counting_builds(friction, keep_momentum=True)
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
