"""The peers' references of ``benchmarks/bench_relax_peers.py`` (FIRE 2.0, L-BFGS)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import _peers  # noqa: E402
from dem import lattice_disk  # noqa: E402
from dem.relax import Contacts, relax  # noqa: E402

SOLVERS = {"fire2": _peers.fire2, "lbfgs": _peers.lbfgs}


@pytest.mark.parametrize("name", sorted(SOLVERS))
@pytest.mark.parametrize("start", [0.3, 1.4])
def test_two_bonded_beads_settle_at_delta_eq(name, start):
    # Two free bonded beads: F = sqrt(R_eff d)(d/deq - 1) vanishes at d = deq only
    # (and apart, where nothing acts: above d = 5/3 deq the pair energy is positive, so a
    # long first L-BFGS step can legitimately land there; starts stay below that).
    deq = 0.05
    x = np.array([[0.0, 0.0], [2.0 - start * deq, 0.0]])
    radii = np.ones(2)
    c = Contacts(np.array([[0, 1]]), np.ones(1, bool), x, radii)
    SOLVERS[name](x, radii, c, deq, tol=1e-11)
    assert 2.0 - np.linalg.norm(x[1] - x[0]) == pytest.approx(deq, rel=1e-9)
    np.testing.assert_allclose(x.mean(axis=0), [1.0 - start * deq / 2, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", sorted(SOLVERS))
def test_small_lattice_reaches_our_minimum(name):
    # 37-bead disk shrunk by 2% and perturbed: all three reach max|F| < tol and the same
    # bond overlaps (rigid motions are free at zero friction, overlaps are not). A
    # lattice has a stress-free state, so at zero friction every bond ends at delta_eq.
    pk = lattice_disk(3, delta_hat=0.1)
    radii = pk.radii * 0.98
    deq = 0.1 * 0.98 ** 6.75
    start = pk.positions + 1e-3 * np.sin(np.arange(pk.positions.size)).reshape(-1, 2)
    ours = start.copy()
    c = Contacts(pk.bonds, np.ones(len(pk.bonds), bool), ours, radii)
    assert relax(ours, start.copy(), radii, c, deq, 0.0, tol=1e-10).converged
    x = start.copy()
    # 1e-8: L-BFGS stops at ~2e-9 here, where its energy no longer decreases in floats.
    SOLVERS[name](x, radii, c, deq, tol=1e-8)
    assert _peers.max_force(x, radii, c, deq) < 1e-8
    i, j = pk.bonds.T
    ov = lambda z: radii[i] + radii[j] - np.linalg.norm(z[i] - z[j], axis=1)  # noqa: E731
    np.testing.assert_allclose(ov(x), ov(ours), atol=1e-7)
    assert abs(ov(start) - deq).max() > 1e-3  # a real relaxation
    np.testing.assert_allclose(ov(x), deq, atol=1e-7)


def test_prox_fire_stuck_bead_stays_and_slider_stops_at_threshold():
    # Two bonded beads squeezed to 1.4 delta_eq: the pair pushes each bead with
    # |F| = sqrt(R_eff d)(d/deq - 1). Friction above |F| holds both exactly; below it,
    # each slides until |F| = f_fr (the residual's definition of equilibrium).
    deq = 0.05
    start = np.array([[0.0, 0.0], [2.0 - 1.4 * deq, 0.0]])
    radii = np.ones(2)
    d0 = 1.4 * deq
    f0 = np.sqrt(0.5 * d0) * (d0 / deq - 1.0)
    for f_fr in (1.5 * f0, 0.5 * f0):
        x = start.copy()
        c = Contacts(np.array([[0, 1]]), np.ones(1, bool), x, radii)
        its, _, res = _peers.prox_fire(x, start.copy(), radii, c, deq, f_fr, tol=1e-12)
        assert res < 1e-12
        d = 2.0 - np.linalg.norm(x[1] - x[0])
        if f_fr > f0:
            np.testing.assert_allclose(x, start, atol=1e-12)
        else:
            assert np.sqrt(0.5 * d) * (d / deq - 1.0) == pytest.approx(f_fr, rel=1e-9)
            np.testing.assert_allclose(x.mean(axis=0), start.mean(axis=0), atol=1e-12)


def test_prox_fire_matches_our_frictional_equilibrium_on_a_small_lattice():
    # 37-bead disk after one 2% radius step with friction: most beads slide, so the
    # answer is path dependent only through the friction's flat directions; both
    # solvers reach the engine's residual and the same bond overlaps within 1e-6.
    pk = lattice_disk(3, delta_hat=0.1)
    radii = pk.radii * 0.98
    deq = 0.1 * 0.98 ** 6.75
    x0 = pk.positions.copy()
    ours = x0.copy()
    c = Contacts(pk.bonds, np.ones(len(pk.bonds), bool), ours, radii)
    assert relax(ours, x0.copy(), radii, c, deq, 0.002, tol=1e-10).converged
    x = x0.copy()
    its, _, res = _peers.prox_fire(x, x0, radii, c, deq, 0.002, tol=1e-10)
    assert res < 1e-10 and its > 10
    i, j = pk.bonds.T
    ov = lambda z: radii[i] + radii[j] - np.linalg.norm(z[i] - z[j], axis=1)  # noqa: E731
    assert abs(ov(ours) - deq).max() > 1e-4  # friction leaves the bonds strained
    np.testing.assert_allclose(ov(x), ov(ours), atol=1e-6)
