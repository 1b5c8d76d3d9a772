"""Params.solver="fire": the drying increments relaxed with FIRE 2.0's inertial
adaptation over the engine's proximal displacement (``dem._fire``).

Hand-checked fixed points and the two-bead and friction cases are in
``test_dem_relax.py`` (parametrised over the solvers), thread independence in
``test_dem_threads.py``. Here: what is particular to the inertial path (its velocity
across neighbour-list rebuilds, its certificate, its bookkeeping) and a drying run.
"""

import numpy as np
import pytest

import dem
from _shrunk_lattice import max_mapping, relax_counting_builds, shrunk_lattice
from dem.relax import Contacts, relax


@pytest.mark.parametrize("friction", [0.0, 1e-4])
def test_across_rebuilds_it_meets_the_tolerance_everywhere_in_fewer_iterations(friction):
    _, fista, _, _ = relax_counting_builds(friction)
    x, fire, builds, problem = relax_counting_builds(friction, inertial=True)
    assert builds >= 3  # the velocity is carried across several rebuilds
    assert fista.converged and fire.converged
    assert max_mapping(x, *problem) < 1e-8
    assert fire.iterations < 0.8 * fista.iterations
    # every bead is updated in every iteration: the work is M per iteration
    assert fire.work == fire.iterations * len(x)


def test_it_lands_on_the_same_equilibrium_as_fista_on_a_convex_case():
    # Frictionless and fully bonded, the shrunk disk has one equilibrium up to rigid
    # motions: compare the bond overlaps.
    a, _, _, (x0, radii, c, deq, _) = relax_counting_builds(0.0, disk_radius=10)
    b, _, _, _ = relax_counting_builds(0.0, disk_radius=10, inertial=True)
    i, j = c.bonds.T
    ov = lambda z: radii[i] + radii[j] - np.linalg.norm(z[i] - z[j], axis=1)  # noqa: E731
    # residual 1e-8 over a bond stiffness of ~1.6: overlaps agree to ~1e-8
    np.testing.assert_allclose(ov(a), ov(b), atol=2e-7)


def test_the_workspace_keeps_its_invariant_for_the_event_relaxations():
    # The event relaxer needs ws.y == x after every solve; the inertial solver keeps
    # its velocity in ws.y while it runs.
    from dem.relax import Workspace

    x0, radii, bonds, deq = shrunk_lattice(10)
    x = x0.copy()
    c = Contacts(bonds, np.ones(len(bonds), bool), x, radii)
    ws = Workspace(len(x))
    rep = relax(x, x0.copy(), radii, c, deq, 1e-3, workspace=ws, inertial=True)
    assert rep.converged
    np.testing.assert_array_equal(ws.y, x)
    rep = relax(x, x0.copy(), radii, c, deq, 1e-3, workspace=ws, inertial=True, max_iter=3)
    np.testing.assert_array_equal(ws.y, x)


def test_fire_runs_are_deterministic_certified_and_break_bonds_like_fista():
    base = dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=10)
    a = dem.simulate(dem.Params(**base, solver="fire"))
    b = dem.simulate(dem.Params(**base, solver="fire"))
    assert (a.positions == b.positions).all() and a.events.equals(b.events)
    assert a.stats["unconverged"] == 0 and a.stats["max_residual"] < 1e-8
    fista = dem.simulate(dem.Params(**base))
    assert a.iterations < fista.iterations
    # Another path through a non-convex problem (a perfect lattice, whose crack count
    # the solver's dynamics sets): the count of broken bonds moves by a few percent;
    # the ensembles are in benchmarks/results/dem_scale_notes.md.
    broken = lambda r: r.bonds_initial - r.bonds_intact  # noqa: E731
    assert abs(broken(a) - broken(fista)) <= 0.1 * broken(fista)


def test_the_command_line_runs_it_as_the_library_does(capsys):
    import json

    from compare.cli import main

    argv = ["--phi", "2", "--delta-hat", "0.1", "--friction", "0.01", "--disk-radius", "4",
            "--json"]
    assert main(["simulate", *argv, "--solver", "fire"]) == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    r = dem.simulate(dem.Params(phi=2, delta_hat=0.1, friction=0.01, disk_radius=4,
                                solver="fire"))
    assert (s["u"], s["iterations"]) == (r.u, r.iterations)
    assert r.iterations != dem.simulate(r.params.replace(solver="fista")).iterations
