"""Pair-force kernels: hand-derived values, NumPy references, Newton's third law."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dem import _kernels as K
from dem import _reference as R
from dem import lattice_disk
from dem.relax import Contacts


def _two(delta, r1=1.0, r2=1.0):
    pos = np.array([[0.0, 0.0], [r1 + r2 - delta, 0.0]])
    return pos, np.array([r1, r2]), np.array([[0, 1]], dtype=np.int64)


def _pair_force(delta, delta_eq, bonded=True, r1=1.0, r2=1.0):
    pos, radii, pairs = _two(delta, r1, r2)
    f, u = np.zeros(1), np.zeros(1)
    K.pair_forces(pos, radii, pairs, np.array([bonded]), delta_eq, f, u)
    return f[0], u[0]


def test_bonded_force_is_zero_at_delta_eq_and_hertz_only_when_unbonded():
    deq = 0.03
    assert abs(_pair_force(deq, deq)[0]) < 1e-15
    # Non-bonded: (3/4) K sqrt(R_eff) delta^1.5 in reduced units = sqrt(R_eff) delta^1.5/deq.
    f, _ = _pair_force(deq, deq, bonded=False)
    assert f == pytest.approx(np.sqrt(0.5) * deq ** 1.5 / deq, rel=1e-14)
    # Apart: nothing.
    assert _pair_force(-1e-3, deq) == (0.0, 0.0)


@pytest.mark.parametrize("r1, r2", [(1.0, 1.0), (0.8, 1.3)])
@pytest.mark.parametrize("deq", [0.1, 1e-3, 0.5 * 0.4 ** 6.75])
def test_force_extremum_at_a_third_of_delta_eq(deq, r1, r2):
    reff = r1 * r2 / (r1 + r2)
    f3, _ = _pair_force(deq / 3, deq, r1=r1, r2=r2)
    # model.md section 3: most attractive at delta_eq/3, |F| = (2/3) sqrt(R_eff delta_eq/3).
    assert f3 == pytest.approx(-(2 / 3) * np.sqrt(reff * deq / 3), rel=1e-12)
    for eps in (1e-3, 1e-2, 0.1):
        assert _pair_force(deq / 3 * (1 + eps), deq, r1=r1, r2=r2)[0] > f3
        assert _pair_force(deq / 3 * (1 - eps), deq, r1=r1, r2=r2)[0] > f3


def test_bond_strength_prefactor_0272():
    # Equal beads at radius rho: F_max = 0.272 sqrt(delta_hat) rho^((3m+1)/2) (model.md 3).
    dh, m, rho = 0.1, 2.25, 0.7
    deq = dh * rho ** (3 * m)
    f3, _ = _pair_force(deq / 3, deq, r1=rho, r2=rho)
    assert -f3 == pytest.approx(2 / (3 * np.sqrt(6)) * np.sqrt(dh) * rho ** ((3 * m + 1) / 2),
                                rel=1e-12)
    assert 2 / (3 * np.sqrt(6)) == pytest.approx(0.272, abs=5e-4)


def test_force_is_minus_energy_derivative():
    deq = 0.05
    for delta in (0.004, 0.02, 0.05, 0.09):
        for bonded in (True, False):
            h = 1e-7
            up = _pair_force(delta + h, deq, bonded)[1]
            dn = _pair_force(delta - h, deq, bonded)[1]
            # F = dU/d delta (positive repulsive; delta grows as beads approach).
            assert _pair_force(delta, deq, bonded)[0] == pytest.approx((up - dn) / (2 * h),
                                                                       rel=1e-6, abs=1e-9)


def _random_packing(seed, n_side=5, jitter=0.08):
    rng = np.random.default_rng(seed)
    p = lattice_disk(n_side, delta_hat=0.1)
    pos = p.positions + rng.normal(0.0, jitter, p.positions.shape)
    radii = rng.uniform(0.85, 1.1, len(pos))
    # Bonded pairs plus some extra non-bonded near pairs.
    near = np.array([(i, j) for i in range(len(pos)) for j in range(i + 1, len(pos))
                     if np.linalg.norm(pos[i] - pos[j]) < 2.3], dtype=np.int64)
    bonded = rng.random(len(near)) < 0.7
    return pos, radii, near, bonded


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernels_match_numpy_references(seed):
    pos, radii, pairs, bonded = _random_packing(seed)
    deq = 0.07
    f, u = np.zeros(len(pairs)), np.zeros(len(pairs))
    K.pair_forces(pos, radii, pairs, bonded, deq, f, u)
    f_ref, u_ref = R.pair_forces(pos, radii, pairs, bonded, deq)
    np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(u, u_ref, rtol=1e-12, atol=1e-15)
    out = np.zeros_like(pos)
    K.net_forces(pos, radii, pairs, bonded, deq, out)
    net_ref = R.net_forces(pos, radii, pairs, bonded, deq)
    np.testing.assert_allclose(out, net_ref, rtol=1e-11, atol=1e-13)
    ov = np.zeros(len(pairs))
    K.overlaps(pos, radii, pairs, ov)
    np.testing.assert_allclose(ov, R.overlaps(pos, radii, pairs), rtol=0, atol=1e-15)
    # CSR gather with the same pair list.
    intact = bonded.copy()
    c = Contacts(pairs, intact, pos, radii)
    c.build(pos, radii)
    csr = np.zeros_like(pos)
    K.csr_forces(pos, radii, c.indptr, c.nbr, c.kind, deq, csr)
    np.testing.assert_allclose(csr, net_ref, rtol=1e-11, atol=1e-13)
    rows = np.zeros(len(pos))
    rows_ref = R.stiffness_bound(pos, radii, pairs, bonded, deq)
    lip = K.stiffness_bound(pos, radii, c.indptr, c.nbr, c.kind, deq, rows)
    np.testing.assert_allclose(rows, rows_ref, rtol=1e-12)
    assert lip == pytest.approx(rows_ref.max(), rel=1e-12)
    x0 = pos + rng_shift(seed, pos.shape)
    g = np.zeros_like(pos)
    steps = 1.0 / rows
    gmax = K.gradient_mapping(pos, x0, radii, c.indptr, c.nbr, c.kind, deq, 0.03, steps, g)
    g_ref = R.gradient_mapping(pos, x0, radii, pairs, bonded, deq, 0.03, steps)
    np.testing.assert_allclose(g, g_ref, rtol=1e-9, atol=1e-11)
    assert gmax == pytest.approx(np.linalg.norm(g_ref, axis=1).max(), rel=1e-9)


def rng_shift(seed, shape):
    return np.random.default_rng(seed + 100).normal(0.0, 1e-3, shape)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), deq=st.floats(1e-4, 0.3))
def test_equal_and_opposite_and_zero_net_force(seed, deq):
    pos, radii, pairs, bonded = _random_packing(seed, n_side=3)
    f, u = np.zeros(len(pairs)), np.zeros(len(pairs))
    K.pair_forces(pos, radii, pairs, bonded, deq, f, u)
    out = np.zeros_like(pos)
    K.net_forces(pos, radii, pairs, bonded, deq, out)
    scale = np.abs(f).sum() + 1e-300
    # Internal forces of a free packing sum to zero (Newton's third law) ...
    assert np.abs(out.sum(axis=0)).max() <= 1e-12 * scale
    # ... and pair by pair: the force on i from j is minus the force on j from i.
    for (i, j), fp in zip(pairs[:5], f[:5]):
        one = np.zeros_like(pos)
        K.net_forces(pos, radii, np.array([[i, j]]), np.array([True]), deq, one)
        np.testing.assert_array_equal(one[i], -one[j])


def _hexagon(delta):
    """A bead and its six lattice neighbours, every pair at overlap ``delta``, bonded."""
    ang = np.arange(6) * np.pi / 3
    pos = np.vstack([[0.0, 0.0], (2.0 - delta) * np.c_[np.cos(ang), np.sin(ang)]])
    pairs = np.array([[0, k] for k in range(1, 7)], dtype=np.int64)
    return pos, np.ones(7), pairs, np.ones(6, bool)


@pytest.mark.parametrize("delta", [0.01, 0.05, 0.12])
def test_curvature_bound_of_a_hexagon_centre_by_hand(delta):
    # Six equal contacts: sum n n^T = 3 I and sum (I - n n^T) = 3 I, so the block sum is
    # 3 (k + |F|/d) I and D = 6 (k + |F|/d): half the isotropic 2 * 6 (k + |F|/d).
    deq = 0.05
    pos, radii, pairs, bonded = _hexagon(delta)
    c = Contacts(pairs, bonded.copy(), pos, radii)
    c.build(pos, radii)
    rows = np.zeros(7)
    K.stiffness_bound(pos, radii, c.indptr, c.nbr, c.kind, deq, rows)
    reff = 0.5
    k = np.sqrt(reff) * (1.5 * np.sqrt(delta) / deq - 0.5 / np.sqrt(delta))
    k = max(k, np.sqrt(reff / deq))
    f = np.sqrt(reff * delta) * (delta / deq - 1.0)
    assert rows[0] == pytest.approx(6.0 * (k + abs(f) / (2.0 - delta)), rel=1e-12)


def _hessian_fd(pos, radii, pairs, bonded, deq, h=1e-6):
    """``-dF/dx`` by central differences of the net force, ``(2M, 2M)``."""
    n = pos.size
    hess = np.zeros((n, n))
    for col in range(n):
        up, dn = pos.copy(), pos.copy()
        up.flat[col] += h
        dn.flat[col] -= h
        f_up, f_dn = np.zeros_like(pos), np.zeros_like(pos)
        K.net_forces(up, radii, pairs, bonded, deq, f_up)
        K.net_forces(dn, radii, pairs, bonded, deq, f_dn)
        hess[:, col] = -(f_up - f_dn).ravel() / (2 * h)
    return 0.5 * (hess + hess.T)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("deq", [0.07, 0.01])
def test_curvature_bound_majorises_the_hessian(seed, deq):
    # diag(D) - H >= 0: the per-bead steps 1/D_i are safe for the pair energy.
    pos, radii, pairs, bonded = _random_packing(seed, n_side=3)
    c = Contacts(pairs, bonded.copy(), pos, radii)
    c.build(pos, radii)
    rows = np.zeros(len(pos))
    K.stiffness_bound(pos, radii, c.indptr, c.nbr, c.kind, deq, rows)
    hess = _hessian_fd(pos, radii, pairs, bonded, deq)
    slack = np.linalg.eigvalsh(np.diag(np.repeat(rows, 2)) - hess)
    assert slack.min() > -1e-5 * rows.max()
    # ... and tight: the scaled Hessian's top eigenvalue is near 1 (0.87-0.96 on these;
    # the isotropic bound 2 sum_j (k + |F|/d) of session 19 left it near one half).
    scale = 1.0 / np.sqrt(np.repeat(rows, 2))
    assert np.linalg.eigvalsh(scale[:, None] * hess * scale[None, :]).max() > 0.8


def test_curvature_bound_of_coincident_beads_is_finite_and_isotropic():
    # No line of centres: the contact's block is bounded by its norm in every direction.
    pos = np.zeros((2, 2))
    radii = np.array([1.0, 0.8])
    pairs = np.array([[0, 1]], dtype=np.int64)
    for bonded in (True, False):
        c = Contacts(pairs, np.array([bonded]), pos, radii)
        c.build(pos, radii)
        rows = np.zeros(2)
        K.stiffness_bound(pos, radii, c.indptr, c.nbr, c.kind, 0.05, rows)
        ref = R.stiffness_bound(pos, radii, pairs, np.array([bonded]), 0.05)
        assert np.all(np.isfinite(rows)) and np.all(rows > 0)
        np.testing.assert_allclose(rows, ref, rtol=1e-12)
