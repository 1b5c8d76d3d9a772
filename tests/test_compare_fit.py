"""compare.collapse: recovery of known laws, weights, degenerate input."""

import math

import numpy as np
import pandas as pd
import pytest

from compare import collapse
from compare.fit import collapse_variable, sweep_exponent, theory_exponents


def law_table(n=60, *, C=2.7, exps=None, scatter=0.0, m=9 / 4, seed=0, rel_err=None):
    """Rows drawn from N = C dh^a Phi^b H^c, log-normal scatter of width ``scatter``."""
    rng = np.random.default_rng(seed)
    exps = exps or theory_exponents(m)
    t = pd.DataFrame({
        "source": "simulation", "label": [f"row{i}" for i in range(n)],
        "Phi": np.exp(rng.uniform(0, np.log(12), n)),
        "delta_hat": np.exp(rng.uniform(np.log(3e-3), np.log(0.4), n)),
        "H_eff": np.exp(rng.uniform(np.log(5), np.log(2000), n)), "m": m,
    })
    lnN = (np.log(C) + sum(exps[v] * np.log(t[v]) for v in ("delta_hat", "Phi", "H_eff"))
           + rng.normal(0, scatter, n) if scatter else
           np.log(C) + sum(exps[v] * np.log(t[v]) for v in ("delta_hat", "Phi", "H_eff")))
    t["N"] = np.exp(lnN)
    if rel_err is not None:
        t["N_err"] = rel_err * t["N"]
    return t


def test_no_scatter_recovers_C_and_exponents_to_1e6():
    t = law_table(C=2.7)
    fit = collapse(t, n_boot=200)
    assert fit.C == pytest.approx(2.7, rel=1e-6)
    assert fit.r2 == pytest.approx(1.0, abs=1e-9)
    for name, e in fit.exponents.items():
        assert e.value == pytest.approx(e.theory, abs=1e-6), name
    assert fit.m_free.value == pytest.approx(9 / 4, abs=1e-6)
    assert np.abs(fit.residuals).max() < 1e-9


def test_no_scatter_recovers_other_exponents_and_m():
    exps = {"delta_hat": 0.5, "Phi": -1.1, "H_eff": 1.0}
    fit = collapse(law_table(exps=exps, C=0.4), n_boot=0)
    for name, e in fit.exponents.items():
        assert e.value == pytest.approx(exps[name], abs=1e-6)
    assert fit.C_free == pytest.approx(0.4, rel=1e-6)
    assert fit.m_free.value == pytest.approx(-1.5 * (-1.1 + 2 / 9), abs=1e-6)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_scatter_recovers_truth_within_ci(seed):
    t = law_table(n=50, C=3.39, scatter=0.15, seed=seed)
    fit = collapse(t, n_boot=1000, seed=seed)
    lo, hi = fit.C_ci
    assert lo < 3.39 < hi
    for name, e in fit.exponents.items():
        assert e.ci[0] < e.theory < e.ci[1], name
        assert e.ci_analytic[0] < e.theory < e.ci_analytic[1], name
    assert 0.9 < fit.r2 < 1.0
    assert fit.tau == pytest.approx(0.15, rel=0.3)


def test_ci_coverage_is_near_nominal():
    """Over many independent tables the 95% interval of C covers the truth ~95% of the time."""
    hits = 0
    trials = 200
    for s in range(trials):
        fit = collapse(law_table(n=15, C=2.0, scatter=0.3, seed=100 + s), n_boot=0)
        hits += fit.C_ci[0] < 2.0 < fit.C_ci[1]
    assert 0.90 <= hits / trials <= 0.99


def test_stated_errors_weight_the_fit():
    t = law_table(n=30, C=2.0, scatter=0.0)
    t.loc[0, "N"] *= 20.0           # one wild point ...
    t["N_err"] = 0.01 * t["N"]
    t.loc[0, "N_err"] = 100.0 * t.loc[0, "N"]  # ... with a huge stated error
    fit = collapse(t, n_boot=0)
    assert fit.C == pytest.approx(2.0, rel=1e-3)
    unweighted = collapse(t.drop(columns="N_err"), n_boot=0)
    assert abs(unweighted.C - 2.0) > 0.1


def test_consistent_errors_give_no_extra_scatter():
    t = law_table(n=40, C=2.0, scatter=0.0)
    rng = np.random.default_rng(5)
    t["N"] *= np.exp(rng.normal(0, 0.05, len(t)) * 0.5)  # scatter below stated errors
    t["N_err"] = 0.05 * t["N"]
    fit = collapse(t, n_boot=0)
    assert fit.tau == 0.0


def test_mixed_missing_errors_are_accepted():
    t = law_table(n=30, scatter=0.1, rel_err=0.1, seed=4)
    t.loc[::2, "N_err"] = np.nan
    fit = collapse(t, n_boot=100)
    # A missing error is a zero stated error (only tau weights that row): the same fit
    # as the table with zeros written in, and unlike the one with the errors dropped.
    zero = collapse(t.fillna({"N_err": 0.0}), n_boot=100)
    assert (fit.C, fit.tau, fit.C_ci) == (zero.C, zero.tau, zero.C_ci)
    assert fit.C != collapse(t.drop(columns="N_err"), n_boot=100).C
    lo, hi = fit.C_ci
    assert lo < 2.7 < hi and hi / lo < 2.0  # the truth, inside an interval that says something


def test_constant_variable_is_held_at_theory():
    t = law_table(n=20, C=1.5)
    t["Phi"] = 4.0
    t["N"] = 1.5 * collapse_variable(t)
    fit = collapse(t, n_boot=100)
    assert not fit.exponents["Phi"].free
    assert fit.exponents["Phi"].value == pytest.approx(theory_exponents()["Phi"])
    assert fit.exponents["H_eff"].value == pytest.approx(4 / 3, abs=1e-6)
    d = fit.to_dict()
    assert d["exponents"]["Phi"]["free"] is False


def test_to_dict_has_architecture_keys():
    d = collapse(law_table(n=12, scatter=0.1), n_boot=50).to_dict()
    for key in ("C", "r2", "n_points", "exponents", "theory"):
        assert key in d
    assert set(d["exponents"]) == {"delta_hat", "Phi", "H_eff"}
    for e in d["exponents"].values():
        assert len(e["ci"]) == 2 and e["ci"][0] <= e["value"] <= e["ci"][1]
    assert d["theory"]["Phi"] == pytest.approx(-(2 * 2.25 / 3 + 2 / 9))
    assert d["n_points"] == 12 and len(d["residuals"]) == 12


def test_bootstrap_is_seeded():
    t = law_table(n=20, scatter=0.2, seed=9)
    a = collapse(t, n_boot=300, seed=3).exponents["Phi"].ci
    b = collapse(t, n_boot=300, seed=3).exponents["Phi"].ci
    c = collapse(t, n_boot=300, seed=4).exponents["Phi"].ci
    assert a == b and a != c


def test_other_m_changes_theory():
    t = law_table(n=20, m=2.0)
    fit = collapse(t, m=2.0, n_boot=0)
    assert fit.theory["Phi"] == pytest.approx(-(4 / 3 + 2 / 9))
    assert fit.C == pytest.approx(2.7, rel=1e-6)


@pytest.mark.parametrize("col", ["N", "Phi", "delta_hat", "H_eff"])
@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf])
def test_nonpositive_or_nan_values_raise(col, bad):
    t = law_table(n=10)
    t.loc[3, col] = bad
    with pytest.raises(ValueError, match=col):
        collapse(t)


@pytest.mark.parametrize("col", ["N", "Phi", "delta_hat", "H_eff"])
def test_missing_column_raises(col):
    with pytest.raises(ValueError, match=f"'{col}'"):
        collapse(law_table(n=10).drop(columns=col))


def test_too_few_points_raise():
    t = law_table(n=3)
    with pytest.raises(ValueError, match="cannot fit 4 parameters"):
        collapse(t)
    with pytest.raises(ValueError):
        collapse(t.iloc[:0])


def test_bad_arguments_raise():
    t = law_table(n=10)
    with pytest.raises(ValueError, match="m ="):
        collapse(t, m=2.0)  # table says 9/4
    with pytest.raises(ValueError, match="DataFrame"):
        collapse(t.to_dict())
    t2 = t.copy()
    t2["N_err"] = -1.0
    with pytest.raises(ValueError, match="negative"):
        collapse(t2)


def test_single_point_fixed_fit_is_possible_when_nothing_varies():
    t = law_table(n=1)
    fit = collapse(t, n_boot=0)
    assert fit.C == pytest.approx(2.7)
    assert fit.C_ci == (0.0, math.inf)


def test_sweep_exponent_pools_groups():
    rows = []
    for dis, c in ((False, 1.0), (True, 2.0)):
        for h in (10, 20, 50, 100):
            rows.append({"Phi": 2.0, "delta_hat": 0.1, "H_eff": h, "disordered": dis,
                         "N": c * h ** 1.3 * (1.02 if h == 20 else 1.0)})
    s = sweep_exponent(pd.DataFrame(rows), "H_eff")
    assert s["n_groups"] == 2
    assert s["ci"][0] < s["value"] < s["ci"][1]
    assert s["value"] == pytest.approx(1.3, abs=0.05)


def test_the_default_stiffening_exponent_is_the_simulations_default():
    import dataclasses

    import dem
    from compare.law import M_DEFAULT

    m = next(f for f in dataclasses.fields(dem.Params) if f.name == "m")
    assert m.default == M_DEFAULT == 9 / 4


def test_noise_share_and_the_r2_more_seeds_could_reach_by_hand():
    # Four rows on the law, then ln N moved by +0.1, -0.1, +0.1, -0.1 (their mean is 0,
    # so ln C stays): the residual sum of squares is 4 * 0.01. With N_err = 0.05 N the
    # stated errors account for 4 * 0.0025 of it: a quarter.
    t = law_table(n=4, C=2.0, rel_err=0.05)
    t["N"] = t["N"] * np.exp([0.1, -0.1, 0.1, -0.1])
    t["N_err"] = 0.05 * t["N"]
    fit = collapse(t, n_boot=0)
    assert fit.C == pytest.approx(2.0, rel=1e-9)
    assert fit.noise_share == pytest.approx(0.25, rel=1e-9)
    assert fit.r2_without_noise() == pytest.approx(1 - 0.75 * (1 - fit.r2), rel=1e-12)
    assert fit.to_dict()["noise_share"] == pytest.approx(0.25, rel=1e-9)
    # no stated errors: none of the misfit is sampling
    assert collapse(t.drop(columns="N_err"), n_boot=0).noise_share == 0.0
    # an exact law with stated errors: the errors exceed the (round-off) residual
    exact = collapse(law_table(n=5, rel_err=0.05), n_boot=0)
    assert math.isnan(exact.noise_share) or exact.noise_share > 1e6
    assert exact.r2_without_noise() == pytest.approx(1.0, abs=1e-12)


def test_collapse_text_says_when_the_law_fits_within_sampling():
    from compare.cli.collapse import format_fit

    exact = collapse(law_table(n=5, rel_err=0.05), n_boot=0)
    assert "the law fits within sampling" in format_fit(exact)
    t = law_table(n=4, C=2.0)
    t["N"] = t["N"] * np.exp([0.1, -0.1, 0.1, -0.1])
    t["N_err"] = 0.05 * t["N"]
    text = format_fit(collapse(t, n_boot=0))
    assert "25.0% of the misfit is the stated errors" in text
