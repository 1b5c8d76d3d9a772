"""Friction-limited equilibrium: two-bead fixed points, stuck beads, FISTA, plain
proximal gradient and the inertial (FIRE) solver against each other."""

import numpy as np
import pytest

from dem import _reference as R
from dem import lattice_disk
from dem.relax import Contacts, relax

#: relax() keywords of the three solvers (Params.solver "fista", "proximal", "fire").
SOLVERS = {"fista": dict(accelerate=True), "proximal": dict(accelerate=False),
           "fire": dict(inertial=True)}


def _two_beads(rho, gap_overlap):
    radii = np.array([rho, rho])
    x = np.array([[0.0, 0.0], [2 * rho - gap_overlap, 0.0]])
    bonds = np.array([[0, 1]], dtype=np.int64)
    return x, radii, bonds


@pytest.mark.parametrize("solver", list(SOLVERS))
@pytest.mark.parametrize("rho", [1.0, 0.8, 0.5])
@pytest.mark.parametrize("start", [0.05, 0.5, 1.0, 1.7, 3.0])
def test_two_free_beads_converge_to_delta_eq(rho, start, solver):
    dh, m = 0.1, 2.25
    deq = dh * rho ** (3 * m)                       # model.md section 2
    x, radii, bonds = _two_beads(rho, start * deq)  # start overlap: multiples of delta_eq
    c = Contacts(bonds, np.ones(1, bool), x, radii)
    rep = relax(x, x.copy(), radii, c, deq, 0.0, tol=1e-13, max_iter=100_000,
                **SOLVERS[solver])
    assert rep.converged
    delta = 2 * rho - np.linalg.norm(x[1] - x[0])
    assert delta == pytest.approx(deq, rel=1e-10)
    assert np.allclose(x.mean(axis=0), [rho - start * deq / 2, 0.0], atol=1e-12)


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_bead_below_threshold_does_not_move_at_all(solver):
    # Bead 1 is pulled with |F| = sqrt(R_eff d)(1 - d/deq) < f_fr at d = deq/2.
    deq, f_fr = 0.1, 0.2
    x, radii, bonds = _two_beads(1.0, deq / 2)
    assert np.sqrt(0.5 * deq / 2) * 0.5 < f_fr
    start = x.copy()
    c = Contacts(bonds, np.ones(1, bool), x, radii)
    rep = relax(x, x.copy(), radii, c, deq, f_fr, **SOLVERS[solver])
    assert rep.converged
    np.testing.assert_array_equal(x, start)  # bit for bit


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_bead_above_threshold_moves_until_force_equals_friction(solver):
    deq, f_fr = 0.1, 0.02
    x, radii, bonds = _two_beads(1.0, deq / 2)
    x0 = x.copy()
    c = Contacts(bonds, np.ones(1, bool), x, radii)
    assert relax(x, x0, radii, c, deq, f_fr, tol=1e-12, **SOLVERS[solver]).converged
    delta = 2 - np.linalg.norm(x[1] - x[0])
    # Symmetric: each bead slides until the bond force equals f_fr exactly.
    f = np.sqrt(0.5 * delta) * (delta / deq - 1)
    assert f == pytest.approx(-f_fr, rel=1e-9)
    assert np.linalg.norm(x - x0, axis=1) == pytest.approx(np.full(2, (delta - deq / 2) / 2),
                                                           rel=1e-6)


def _sheared_packing():
    # A 19-bead hexagon, shrunk to rho=0.97 without moving (as after a drying increment),
    # plus a small deterministic perturbation so that the solution is not symmetric.
    p = lattice_disk(2, delta_hat=0.1)
    rho = 0.97
    radii = p.radii * rho
    x = p.positions + 1e-3 * np.sin(np.arange(p.positions.size)).reshape(-1, 2)
    return x, radii, p.bonds, 0.1 * rho ** 6.75


@pytest.mark.parametrize("fast", ["fista", "fire"])
@pytest.mark.parametrize("f_fr", [0.0, 0.003, 0.02])
def test_fista_and_fire_reach_the_same_state_as_plain_proximal(f_fr, fast):
    x, radii, bonds, deq = _sheared_packing()
    out = {}
    for name in (fast, "proximal"):
        xx = x.copy()
        c = Contacts(bonds, np.ones(len(bonds), bool), xx, radii)
        rep = relax(xx, x.copy(), radii, c, deq, f_fr, tol=1e-11, max_iter=2_000_000,
                    **SOLVERS[name])
        assert rep.converged
        out[name] = (xx, rep.iterations)
    a, b = out[fast][0], out["proximal"][0]
    if f_fr == 0.0:  # free packing: rigid motions are free, so compare all distances
        dist = lambda z: np.linalg.norm(z[:, None] - z[None], axis=2)  # noqa: E731
        np.testing.assert_allclose(dist(a), dist(b), atol=1e-8)
    else:
        np.testing.assert_allclose(a, b, atol=1e-8)
    i, j = bonds.T
    da = radii[i] + radii[j] - np.linalg.norm(a[i] - a[j], axis=1)
    db = radii[i] + radii[j] - np.linalg.norm(b[i] - b[j], axis=1)
    assert np.array_equal(da > 0, db > 0)
    assert out[fast][1] < out["proximal"][1]  # acceleration pays


def test_solver_matches_numpy_reference_descent():
    x, radii, bonds, deq = _sheared_packing()
    f_fr = 0.01
    xx = x.copy()
    c = Contacts(bonds, np.ones(len(bonds), bool), xx, radii)
    rep = relax(xx, x.copy(), radii, c, deq, f_fr, tol=1e-10, accelerate=False)
    x_ref, _, ok = R.proximal_descent(x, x.copy(), radii, bonds, np.ones(len(bonds), bool),
                                      deq, f_fr, rep.step, tol=1e-10)
    assert ok and rep.converged
    np.testing.assert_allclose(xx, x_ref, atol=1e-9)
    # The equilibrium conditions of model.md section 4, checked directly.
    force = R.net_forces(xx, radii, bonds, np.ones(len(bonds), bool), deq)
    disp = np.linalg.norm(xx - x, axis=1)
    fn = np.linalg.norm(force, axis=1)
    stuck = disp == 0
    assert np.all(fn[stuck] <= f_fr + 1e-9)
    np.testing.assert_allclose(fn[~stuck], f_fr, rtol=1e-6)
    assert stuck.any() and (~stuck).any()


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_relaxation_never_loops_forever_and_reports(solver):
    x, radii, bonds, deq = _sheared_packing()
    c = Contacts(bonds, np.ones(len(bonds), bool), x, radii)
    rep = relax(x, x.copy(), radii, c, deq, 1e-4, tol=1e-14, max_iter=50, **SOLVERS[solver])
    assert rep.iterations == 50 and not rep.converged
    assert np.all(np.isfinite(x))


def test_stuck_beads_cost_nothing():
    # 613-bead disk slightly shrunk (rho = 0.999): every bond pulls with
    # |F| = sqrt(R_eff d)(1 - d/deq) ~ 3e-3, no bead has a net force near f_fr = 0.05.
    # Nudging one interior bead by 1e-4 changes its bonds' forces by ~ k * 1e-4 ~ 2e-4
    # (k = sqrt(R_eff/deq) ~ 2.2): everything stays stuck, and only the nudged bead and
    # its six neighbours are ever looked at.
    p = lattice_disk(13, delta_hat=0.1)
    rho = 0.999
    radii = p.radii * rho
    deq = 0.1 * rho ** 6.75
    x = p.positions.copy()
    c = Contacts(p.bonds, np.ones(len(p.bonds), bool), x, radii)
    relax(x, x.copy(), radii, c, deq, 0.05)
    np.testing.assert_array_equal(x, p.positions)
    centre = int(np.argmin(np.linalg.norm(x, axis=1)))
    x[centre, 0] += 1e-4
    start = x.copy()
    rep = relax(x, x.copy(), radii, c, deq, 0.05, seeds=[centre])
    assert rep.converged and rep.iterations == 1
    assert rep.work == 7
    np.testing.assert_array_equal(x, start)


# Not "proximal": without momentum, a step between 2/L and the runaway check oscillates
# boundedly (a contact opens and its force vanishes) until max_iter, undetected.
@pytest.mark.parametrize("solver", ["fista", "fire"])
def test_a_too_long_step_is_detected_and_cut(monkeypatch, solver):
    # Pretend the contacts are 1e4 times softer than they are: the first attempts blow
    # up, are detected (never a NaN state handed back), and retried with shorter steps.
    import dem.relax as relax_module

    real = relax_module.K.stiffness_bound

    def too_soft(pos, radii, indptr, nbr, kind, delta_eq, out):
        lip = real(pos, radii, indptr, nbr, kind, delta_eq, out)
        out *= 1e-4
        return lip * 1e-4

    monkeypatch.setattr(relax_module.K, "stiffness_bound", too_soft)
    x, radii, bonds, deq = _sheared_packing()
    c = Contacts(bonds, np.ones(len(bonds), bool), x, radii)
    rep = relax(x, x.copy(), radii, c, deq, 0.01, tol=1e-8, **SOLVERS[solver])
    assert rep.converged and np.all(np.isfinite(x))
    i, j = bonds.T
    assert np.all(radii[i] + radii[j] - np.linalg.norm(x[i] - x[j], axis=1) < 0.2)
