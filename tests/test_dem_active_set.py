"""The solver's active set is a shortcut, not an approximation.

A sparse iteration (only the beads that changed and their neighbours) must give the
dense iteration's result bit for bit, so that the threshold between the two
(``_kernels.DENSE_DIV``) sets the cost and never the answer. Two things make that true:
the restart decision uses the exact sign of its sum (independent of the order of the
active list), and a bead leaves the active set only when its next update would be the
identity.
"""

import itertools
from fractions import Fraction

import numpy as np
import pytest

import dem
from dem import _kernels as K
from dem import relax as R


def _exact_sign(terms):
    total = sum((Fraction(float(t)) for t in terms), Fraction(0))
    return (total > 0) - (total < 0)


@pytest.mark.parametrize("terms, sign", [
    ([], 0),
    ([0.0, -0.0], 0),
    ([1.0], 1),
    ([-2.0**-1074], -1),               # the smallest subnormal
    ([1.0, 1e16, -1e16], 1),           # the float sum in this order is 0
    ([1e16, 1.0, -1e16, -1.0], 0),
    ([1e300, 1e300, -1e300, -1e300, -1e-300], -1),
    ([0.1, 0.2, -0.3], 1),             # 0.1 + 0.2 - 0.3 in binary is 2**-54 > 0
])
def test_exact_sum_sign_hand_cases(terms, sign):
    assert _exact_sign(terms) == sign  # the hand value is the exact one
    arr = np.array(terms, dtype=np.float64)
    assert K._exact_sum_sign(arr, len(arr)) == sign


def test_exact_sum_sign_does_not_depend_on_the_order():
    rng = np.random.default_rng(3)
    for _ in range(200):
        # Nearly cancelling sums: big terms and their negations plus a few small ones.
        big = rng.normal(0, 1, 5) * 10.0 ** rng.integers(-5, 15, 5)
        small = rng.normal(0, 1, 3) * 10.0 ** rng.integers(-20, 0, 3)
        terms = np.concatenate([big, -big, small])
        want = _exact_sign(terms)
        for _ in range(5):
            perm = rng.permutation(terms)
            assert K._exact_sum_sign(perm, len(perm)) == want


@pytest.mark.parametrize("order", list(itertools.permutations([1.0, 1e16, -1e16])))
def test_restart_test_is_the_exact_sign_in_every_order(order):
    terms = np.array(order)
    total = 0.0
    total_abs = 0.0
    for t in terms:  # the solver's own left-to-right loop
        total += t
        total_abs += abs(t)
    # The float sum is 0 or 1 depending on the order; the decision is not.
    assert K._sum_is_positive(terms, 3, total, total_abs)


def test_restart_test_agrees_with_the_float_sum_when_that_is_certain():
    rng = np.random.default_rng(0)
    for _ in range(500):
        terms = rng.normal(0.0, 1.0, 50)
        total = float(np.sum(terms))
        if abs(total) > 1e-6:
            assert K._sum_is_positive(terms, 50, total, float(np.abs(terms).sum())) \
                == (total > 0.0)


def _run_with_dense_div(monkeypatch, div, **params):
    orig = R.Workspace.solve
    calls = {"work": 0}

    def solve(self, *args, **kwargs):
        info = orig(self, *args, **kwargs)
        calls["work"] += int(info[3])
        return info

    monkeypatch.setattr(R.Workspace, "solve", solve)
    monkeypatch.setattr(R.Workspace, "dense_div", div)
    result = dem.simulate(dem.Params(**params))
    monkeypatch.undo()
    return result, calls["work"]


@pytest.mark.parametrize("params", [
    # A disordered packing where, before beads with a frozen extrapolation were kept
    # active, the dense and sparse paths parted by ~1e-12 R_wet (session 19).
    dict(phi=2.0, delta_hat=0.1, friction=0.01, beads=600, disordered=True, seed=2),
    dict(phi=8.5, delta_hat=0.3, friction=0.003, disk_radius=6),
])
def test_dense_threshold_sets_the_cost_not_the_result(monkeypatch, params):
    # div 1: never dense; 2: the default; 2**40: every iteration dense.
    runs = {div: _run_with_dense_div(monkeypatch, div, **params) for div in (1, 2, 2**40)}
    (ref, ref_work) = runs[2]
    works = {ref_work}
    for div, (res, work) in runs.items():
        np.testing.assert_array_equal(res.positions, ref.positions)
        np.testing.assert_array_equal(res.intact, ref.intact)
        assert res.events.equals(ref.events)
        assert res.iterations == ref.iterations
        works.add(work)
    assert len(works) == 3  # the three paths really did different work


def test_pair_radii_are_never_stale():
    # The dense pair pass reads each pair's R_eff from a scratch array that the solver
    # fills from the radii it is given: after a radius change, the same list must give
    # what a list that has never been solved with gives.
    pk = dem.lattice_disk(6, delta_hat=0.1)
    rng = np.random.default_rng(1)
    x = pk.positions + rng.normal(0.0, 0.01, pk.positions.shape)
    radii = pk.radii * 0.99
    used = R.Contacts(pk.bonds, np.ones(len(pk.bonds), bool), x, radii)
    fresh = R.Contacts(pk.bonds, np.ones(len(pk.bonds), bool), x, radii)
    R.relax(x.copy(), x.copy(), radii, used, 0.09, 0.001)  # fills used's scratch
    radii *= 0.97  # in place, as a drying increment does
    a, b = x.copy(), x.copy()
    rep_a = R.relax(a, x.copy(), radii, used, 0.08, 0.001)
    rep_b = R.relax(b, x.copy(), radii, fresh, 0.08, 0.001)
    assert rep_a.converged and rep_b.converged and rep_a.iterations > 1
    np.testing.assert_array_equal(a, b)
