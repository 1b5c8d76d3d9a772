"""Convergence of the crack statistics in the drying resolution (model.md section 8).

Static friction makes the quasi-static path depend on every numerical choice, so single
events move when the resolution changes; what must converge are the statistics. The
tests double the drying resolution (``n_steps`` x2, ``max_overlap_step`` /2) and compare
the mean ``u`` over a few disordered packings, and each run's ``u`` to a looser bound.
"""

import numpy as np
import pytest

from dem import Params, simulate


def _u(base, seeds, k):
    return np.array([simulate(Params(**base, seed=s, n_steps=100 * k,
                                     max_overlap_step=0.1 / k)).u for s in seeds], float)


CASES = [
    # Phi, delta_hat, friction: parameters where bonds do break, but not all of them.
    pytest.param(dict(phi=2.0, delta_hat=0.1, friction=0.03), id="phi2"),
    pytest.param(dict(phi=8.5, delta_hat=0.3, friction=0.004), id="phi8.5"),
]
# The large-shrinkage case takes 20 s (about 2000 increments a run): a long validation,
# so opt-in here; the default run keeps Phi 8.5 in test_dem_drying.py and the loop sets.
DEFAULT_CASES = [CASES[0], pytest.param(*CASES[1].values, id="phi8.5", marks=pytest.mark.slow)]


@pytest.mark.parametrize("physics", DEFAULT_CASES)
def test_u_converges_when_the_drying_resolution_doubles(physics):
    base = dict(physics, beads=100, disordered=True)
    u1, u2 = _u(base, range(4), 1), _u(base, range(4), 2)
    u0 = 3 * 100 - np.array([len(simulate(Params(**{**base, "phi": 1.0}, seed=s)).bonds)
                             for s in range(4)])
    assert np.all(u1 > u0) and np.all(u1 < 300)  # partial cracking: a real test
    assert abs(u2.mean() / u1.mean() - 1) < 0.02
    assert np.all(np.abs(u2 / u1 - 1) < 0.05)
    n_u = lambda u: 12 * 100 ** 2 / u ** 2  # noqa: E731
    assert abs(n_u(u2.mean()) / n_u(u1.mean()) - 1) < 0.04


@pytest.mark.slow
@pytest.mark.parametrize("physics", CASES)
def test_u_converges_at_paper_size(physics):
    base = dict(physics, beads=613, disordered=True)
    u1, u2 = (_u(base, range(4), k) for k in (1, 2))
    assert abs(u2.mean() / u1.mean() - 1) < 0.02
    assert np.all(np.abs(u2 / u1 - 1) < 0.03)
