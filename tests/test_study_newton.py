"""The Newton lever study's pieces (``benchmarks/study_newton.py``): its Hessian and its
semismooth Newton steps, against finite differences and the engine's own solver."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import study_newton as SN  # noqa: E402
import dem._kernels as K  # noqa: E402
from dem import lattice_disk  # noqa: E402
from dem.relax import Contacts, relax  # noqa: E402

DEQ = 0.05


def _state(shrink=0.98, jiggle=2e-3):
    pk = lattice_disk(3, delta_hat=0.1)
    x = pk.positions + jiggle * np.sin(np.arange(pk.positions.size)).reshape(-1, 2)
    intact = np.ones(len(pk.bonds), bool)
    intact[::7] = False  # some broken bonds: Hertz-only pairs
    radii = pk.radii * shrink
    return x, radii, Contacts(pk.bonds, intact, x, radii)


def test_forces_equal_the_engine_kernel():
    x, radii, c = _state()
    ours, _ = SN.forces_and_hessian(x, radii, c, DEQ)
    ref = np.zeros_like(x)
    K.csr_forces(x, radii, c.indptr, c.nbr, c.kind, DEQ, ref)
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-14)


def test_hessian_is_the_derivative_of_minus_the_force():
    # Central differences of the engine's forces, column by column: H = -dF/dx.
    x, radii, c = _state()
    _, hess = SN.forces_and_hessian(x, radii, c, DEQ)
    hess = hess.toarray()
    h = 1e-7
    fd = np.zeros_like(hess)
    for col in range(x.size):
        plus, minus = x.copy(), x.copy()
        plus.flat[col] += h
        minus.flat[col] -= h
        fp, fm = np.zeros_like(x), np.zeros_like(x)
        K.csr_forces(plus, radii, c.indptr, c.nbr, c.kind, DEQ, fp)
        K.csr_forces(minus, radii, c.indptr, c.nbr, c.kind, DEQ, fm)
        fd[:, col] = -(fp - fm).ravel() / (2 * h)
    assert np.abs(hess).max() > 1.0  # a real, stiff matrix
    np.testing.assert_allclose(hess, fd, atol=1e-5 * np.abs(hess).max())
    np.testing.assert_allclose(hess, hess.T, atol=1e-12)


def test_clipped_hessian_is_positive_semidefinite_and_exact_one_is_not_always():
    # Bonds stretched towards their reach (delta < delta_eq / 3) have negative stiffness.
    x, radii, c = _state(shrink=1.0 - 0.9 * DEQ / 2)
    _, exact = SN.forces_and_hessian(x, radii, c, DEQ)
    _, clipped = SN.forces_and_hessian(x, radii, c, DEQ, clipped=True)
    assert np.linalg.eigvalsh(exact.toarray()).min() < -1e-6
    assert np.linalg.eigvalsh(clipped.toarray()).min() > -1e-10


def test_objective_is_energy_plus_friction_work():
    x, radii, c = _state()
    x0 = x + 0.01
    u = SN.objective(x, x, radii, c, DEQ, 0.3)
    assert SN.objective(x, x0, radii, c, DEQ, 0.3) == pytest.approx(
        u + 0.3 * len(x) * np.sqrt(2) * 0.01, rel=1e-12)


@pytest.mark.parametrize("clipped", [False, True])
def test_newton_reaches_the_engines_equilibrium(clipped):
    # A shrunk, jiggled disk with friction: FISTA to 1e-3, then Newton steps to 1e-8;
    # the same equilibrium as the engine's solver (to the tolerance's scale), with some
    # beads held and some sliding.
    x, radii, c = _state()
    prob = dict(x0=x.copy(), radii=radii, bonds=c.bonds, intact=c.intact.copy(), deq=DEQ,
                ffr=0.05)
    ref = x.copy()
    assert relax(ref, x.copy(), radii, Contacts(c.bonds, c.intact.copy(), ref, radii), DEQ,
                 0.05, tol=1e-10).converged
    moved = np.hypot(*(ref - x).T) > 0
    assert 0 < moved.sum() < len(x)
    out = SN.semismooth_newton(prob, switch=1e-3, clipped=clipped)
    assert out["residual"] < SN.TOL
    assert out["steps"] >= 1
    np.testing.assert_allclose(out["x"], ref, atol=1e-6)
