"""``compare.collapse``: every output against an independent numpy computation.

The references here are written from the documented method (module docstring of
``compare/fit.py``), not from its code: ordinary least squares by the normal equations,
Student-t intervals, the row-resampling bootstrap of the weighted fit, and the argument
rules of ``collapse``'s ``Raises`` section. Mutation testing (benchmarks/mutation.py)
found these outputs unpinned.
"""

import io
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from compare import collapse
from compare.fit import MIN_BOOTSTRAP_ROWS
from compare.law import theory_exponents

VARS = ("delta_hat", "Phi", "H_eff")
TH = theory_exponents(2.25)


def law_table(n, *, seed=0, noise=0.1, c=2.0, exps=None, n_err=None, index=None):
    """``n`` rows with all three variables varying, ``N = c * x**exps * exp(noise)``."""
    rng = np.random.default_rng(seed)
    e = exps or TH
    t = pd.DataFrame({"delta_hat": rng.uniform(0.05, 0.4, n), "Phi": rng.uniform(1.5, 6.0, n),
                      "H_eff": rng.uniform(20.0, 200.0, n)}, index=index)
    t["N"] = c * np.prod([t[v] ** e[v] for v in VARS], axis=0) * np.exp(rng.normal(0, noise, n))
    if n_err is not None:
        t["N_err"] = n_err * t["N"]
    t["label"] = [f"r{i}" for i in range(n)]
    return t


def ols(X, y):
    """beta, covariance, residual dof, r2 of an ordinary least-squares fit."""
    xtx = X.T @ X
    beta = np.linalg.solve(xtx, X.T @ y)
    r = y - X @ beta
    dof = len(y) - X.shape[1]
    cov = (r @ r / dof) * np.linalg.inv(xtx)
    r2 = 1 - (r @ r) / np.sum((y - y.mean()) ** 2)
    return beta, cov, dof, r2


def design(t, free=VARS):
    return np.column_stack([np.ones(len(t))] + [np.log(t[v].to_numpy()) for v in free])


def reference_bootstrap(X, y, w, n_boot, seed):
    """Rows drawn with replacement (numpy default_rng(seed).integers(0, n, n)), each
    resample a weighted least-squares solve; rank-deficient resamples skipped."""
    rng = np.random.default_rng(seed)
    n, p = X.shape
    sw = np.sqrt(w)
    out = []
    for _ in range(n_boot):
        i = rng.integers(0, n, n)
        A = X[i] * sw[i, None]
        if np.linalg.matrix_rank(A) < p:
            continue
        out.append(np.linalg.lstsq(A, y[i] * sw[i], rcond=None)[0])
    return np.array(out)


# ---- fixed-exponent fit ---------------------------------------------------------

def test_c_and_its_interval_are_the_mean_log_offset_with_student_t():
    t = law_table(15, seed=1)
    fit = collapse(t, n_boot=0)
    x = np.prod([t[v].to_numpy() ** TH[v] for v in VARS], axis=0)
    d = np.log(t["N"].to_numpy() / x)
    se = d.std(ddof=1) / math.sqrt(len(d))
    tq = stats.t.ppf(0.975, len(d) - 1)
    assert fit.C == pytest.approx(math.exp(d.mean()), rel=1e-12)
    assert fit.C_ci == pytest.approx((math.exp(d.mean() - tq * se), math.exp(d.mean() + tq * se)),
                                     rel=1e-10)
    # r2 about the collapse line: 1 - SS_res / SS_tot of ln N
    y = np.log(t["N"].to_numpy())
    res = y - (d.mean() + np.log(x))
    assert fit.r2 == pytest.approx(1 - res @ res / np.sum((y - y.mean()) ** 2), rel=1e-12)
    # the table gains x and the residuals; residuals keep the input's index
    np.testing.assert_allclose(fit.table["x"], x, rtol=1e-12)
    np.testing.assert_allclose(fit.table["residual"], res, rtol=1e-10, atol=1e-14)
    assert fit.m == 2.25 and fit.level == 0.95 and fit.n_points == 15
    assert fit.theory == TH and fit.dem_size == "N_u"
    np.testing.assert_allclose(fit.predict(t), fit.C * x, rtol=1e-12)


def test_residuals_series_is_named_and_indexed_like_the_input():
    t = law_table(12, seed=2, index=pd.Index([10 * i + 3 for i in range(12)]))
    fit = collapse(t, n_boot=0)
    assert fit.residuals.name == "residual"
    assert list(fit.residuals.index) == list(t.index)
    np.testing.assert_array_equal(fit.residuals.to_numpy(), fit.table["residual"].to_numpy())


def test_exact_law_gives_a_zero_width_interval_for_c():
    t = law_table(8, seed=3, noise=0.0, c=3.5)
    fit = collapse(t, n_boot=0)
    assert fit.C == pytest.approx(3.5, rel=1e-12)
    assert fit.C_ci == pytest.approx((3.5, 3.5), rel=1e-9)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)


def test_r2_of_a_table_without_spread():
    same = pd.DataFrame({"delta_hat": [0.1] * 3, "Phi": [2.0] * 3, "H_eff": [50.0] * 3,
                         "N": [7.0] * 3})
    assert collapse(same, n_boot=0).r2 == 1.0  # nothing to explain, nothing missed
    flat = same.assign(Phi=[2.0, 3.0, 4.0])  # equal N where the law says they differ
    assert collapse(flat, n_boot=0).r2 == -math.inf


@pytest.mark.parametrize("y, want", [
    # a spread of 1e-7 is real: r2 of the mean is 0
    (np.array([1.0, 1.0 + 1e-7, 1.0 + 2e-7]), 0.0),
    # a spread at 1e-12 of the values' magnitude is rounding: nothing to explain
    (1e6 + np.array([0.0, 5e-7, 1e-6]), 1.0),
    # below magnitude 1 the tolerance is 1e-12 absolute per row: 1.5e-12 steps count
    (np.array([0.0, 1.5e-12, 3e-12]), 0.0),
])
def test_r2_rounding_tolerance_is_1e_12_of_the_magnitude_per_row(y, want):
    from compare.fit import _r2

    assert _r2(y, np.full_like(y, y.mean())) == want


# ---- free fit ----------------------------------------------------------------------

def test_free_exponents_and_analytic_intervals_are_ordinary_least_squares():
    t = law_table(11, seed=4)  # 11 rows < 3 per parameter (12): analytic intervals
    fit = collapse(t, n_boot=500, level=0.9)
    X, y = design(t), np.log(t["N"].to_numpy())
    beta, cov, dof, r2 = ols(X, y)
    tq = stats.t.ppf(0.95, dof)
    assert fit.n_boot == 0  # the bootstrap did not run
    assert fit.C_free == pytest.approx(math.exp(beta[0]), rel=1e-10)
    assert fit.r2_free == pytest.approx(r2, rel=1e-12)
    for j, v in enumerate(VARS, start=1):
        e = fit.exponents[v]
        se = math.sqrt(cov[j, j])
        assert e.name == v and e.free and e.theory == pytest.approx(TH[v], rel=1e-15)
        assert e.value == pytest.approx(beta[j], rel=1e-10)
        assert e.ci_analytic == pytest.approx((beta[j] - tq * se, beta[j] + tq * se), rel=1e-9)
        assert e.ci == e.ci_analytic


def test_bootstrap_intervals_from_12_rows_on_are_percentiles_of_resampled_fits():
    p = 4
    n = max(MIN_BOOTSTRAP_ROWS, 3 * p)
    assert n == 12
    t = law_table(n, seed=5)
    fit = collapse(t, n_boot=300, seed=7, level=0.8)
    boot = reference_bootstrap(design(t), np.log(t["N"].to_numpy()), np.ones(n), 300, 7)
    assert fit.n_boot == 300
    for j, v in enumerate(VARS, start=1):
        q = np.quantile(boot[:, j], [0.1, 0.9])
        assert fit.exponents[v].ci == pytest.approx(tuple(q), rel=1e-10)
        assert fit.exponents[v].ci != fit.exponents[v].ci_analytic


def test_bootstrap_weights_are_the_inverse_stated_variances():
    # noise (2 %) well inside the stated errors (5-40 %): no common scatter, so each
    # row's weight is (N / N_err)**2 exactly.
    t = law_table(14, seed=6, noise=0.02)
    rel = np.random.default_rng(1).uniform(0.05, 0.4, 14)
    t["N_err"] = rel * t["N"]
    fit = collapse(t, n_boot=200, seed=3)
    assert fit.tau == 0.0
    boot = reference_bootstrap(design(t), np.log(t["N"].to_numpy()), 1 / rel**2, 200, 3)
    for j, v in enumerate(VARS, start=1):
        assert fit.exponents[v].ci == pytest.approx(tuple(np.quantile(boot[:, j], [0.025, 0.975])),
                                                    rel=1e-10)


def test_rank_deficient_resamples_are_skipped_not_the_end_of_the_bootstrap():
    # Twelve rows on few distinct levels: some resamples miss a level and cannot
    # identify every exponent; they are dropped and the rest go on.
    t = pd.DataFrame({"delta_hat": [0.1, 0.2] * 6, "Phi": [2.0, 2.0, 3.0, 3.0] * 3,
                      "H_eff": [50.0] * 6 + [100.0] * 6})
    t["N"] = 2 * np.prod([t[v] ** TH[v] for v in VARS], axis=0) * \
        np.exp(np.random.default_rng(0).normal(0, 0.1, 12))
    fit = collapse(t, n_boot=400, seed=2)
    boot = reference_bootstrap(design(t), np.log(t["N"].to_numpy()), np.ones(12), 400, 2)
    assert 40 <= len(boot) < 400  # some were dropped
    for j, v in enumerate(VARS, start=1):
        assert fit.exponents[v].ci == pytest.approx(
            tuple(np.quantile(boot[:, j], [0.025, 0.975])), rel=1e-10)


def test_twenty_resamples_are_enough_for_bootstrap_intervals():
    t = law_table(12, seed=8)
    fit = collapse(t, n_boot=20, seed=1)
    assert fit.n_boot == 20
    assert fit.exponents["Phi"].ci != fit.exponents["Phi"].ci_analytic


def test_bootstrap_needs_a_tenth_of_its_resamples_and_at_least_20():
    # A design of full rank only when a resample of its 7 rows holds each of rows 1-4
    # (about one in eight does): the bootstrap is used when at least
    # max(20, n_boot // 10) of the n_boot resamples identify every coefficient, and
    # dropped below that. The counts of good resamples are taken draw by draw with the
    # bootstrap's generator (seed 4: one whose running count crosses each threshold).
    from compare.fit import _bootstrap

    X = np.vstack([np.eye(5), np.eye(5)[[0, 0]]])
    y, sigma = np.arange(7.0), np.full(7, np.nan)
    rng = np.random.default_rng(4)
    good = np.cumsum([np.linalg.matrix_rank(X[rng.integers(0, 7, 7)]) == 5
                      for _ in range(900)])
    count = lambda n_boot: int(good[n_boot - 1])  # noqa: E731
    # just enough, with n_boot not a multiple of 10 (n_boot / 10 would ask for more)
    enough = [n for n in range(250, 900) if n % 10 and count(n) == n // 10]
    # between a tenth and an eleventh: too few
    short = [n for n in range(250, 900) if n // 11 <= count(n) < n // 10]
    # at most 200 resamples: 20 good ones are needed, 19 are too few
    small = {count(n): n for n in range(100, 201) if count(n) in (19, 20)}
    assert enough and short and set(small) == {19, 20}
    for n in enough[:3]:
        assert len(_bootstrap(X, y, sigma, n, 4)) == n // 10
    for n in short[:3]:
        assert _bootstrap(X, y, sigma, n, 4) is None
    assert len(_bootstrap(X, y, sigma, small[20], 4)) == 20
    assert _bootstrap(X, y, sigma, small[19], 4) is None


def test_defaults_are_2000_resamples_from_seed_0():
    t = law_table(12, seed=9)
    default = collapse(t)
    assert default.n_boot == 2000
    assert default.exponents["Phi"].ci == collapse(t, n_boot=2000, seed=0).exponents["Phi"].ci
    assert default.exponents["Phi"].ci != collapse(t, n_boot=2000, seed=1).exponents["Phi"].ci


def test_a_variable_that_does_not_vary_is_held_at_theory():
    t = law_table(12, seed=10).assign(H_eff=80.0)
    t["N"] = 2 * np.prod([t[v] ** TH[v] for v in VARS], axis=0) * \
        np.exp(np.random.default_rng(3).normal(0, 0.1, 12))
    fit = collapse(t, n_boot=0)
    h = fit.exponents["H_eff"]
    assert h.name == "H_eff" and not h.free and h.value == TH["H_eff"] and h.theory == TH["H_eff"]
    assert all(math.isnan(q) for q in (*h.ci, *h.ci_analytic))
    # the other two are fitted to ln N - c ln H_eff
    y = np.log(t["N"].to_numpy()) - TH["H_eff"] * np.log(80.0)
    beta, *_ = ols(design(t, ("delta_hat", "Phi")), y)
    assert fit.C_free == pytest.approx(math.exp(beta[0]), rel=1e-10)
    assert fit.exponents["Phi"].value == pytest.approx(beta[2], rel=1e-10)


def test_a_small_range_still_counts_as_varying():
    # Phi from 2 to 2.5 spans 0.22 in ln Phi: fitted, not held.
    t = law_table(12, seed=11)
    t["Phi"] = np.linspace(2.0, 2.5, 12)
    assert collapse(t, n_boot=0).exponents["Phi"].free


def test_m_implied_by_the_free_phi_exponent():
    t = law_table(12, seed=12)
    fit = collapse(t, n_boot=0, m=1.5)
    b = fit.exponents["Phi"]
    assert fit.m_free.name == "m" and fit.m_free.free and fit.m_free.theory == 1.5
    assert fit.m_free.value == pytest.approx(-1.5 * (b.value + 2 / 9), rel=1e-12)
    assert fit.m_free.ci_analytic == pytest.approx(
        tuple(sorted(-1.5 * (q + 2 / 9) for q in b.ci_analytic)), rel=1e-12)
    held = collapse(t.assign(Phi=3.0), n_boot=0)
    assert not held.m_free.free


def test_too_few_rows_for_the_free_fit_names_the_exponents():
    t = law_table(3, seed=13)
    with pytest.raises(ValueError, match=r"3 row\(s\) cannot fit 4 parameters \(C and the "
                                         r"exponents of delta_hat, Phi, H_eff\)"):
        collapse(t, n_boot=0)


# ---- arguments ------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, message", [
    (dict(level=0.0), r"level must lie in \(0, 1\), got 0.0"),
    (dict(level=1.0), r"level must lie in \(0, 1\), got 1.0"),
    (dict(level=1.5), r"level must lie in \(0, 1\), got 1.5"),
    (dict(m=0.0), "m must be finite and positive, got 0.0"),
    (dict(m=math.inf), "m must be finite and positive, got inf"),
])
def test_bad_arguments_raise_one_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        collapse(law_table(5), n_boot=0, **kwargs)


def test_levels_and_m_inside_their_ranges_are_accepted():
    t = law_table(6)
    assert collapse(t, n_boot=0, level=0.999).level == 0.999
    assert collapse(t, n_boot=0, m=0.5).theory["Phi"] == pytest.approx(-(1 / 3 + 2 / 9))


def test_not_a_dataframe_and_empty_tables():
    with pytest.raises(ValueError, match="collapse needs a pandas DataFrame, got list"):
        collapse([1, 2, 3])
    with pytest.raises(ValueError, match="^the table has no rows to fit$"):
        collapse(law_table(4).iloc[:0], n_boot=0)


def test_table_m_must_match_and_is_quoted_to_six_digits():
    t = law_table(5).assign(m=1.5)
    assert collapse(t, m=1.5, n_boot=0).m == 1.5
    with pytest.raises(ValueError, match=r"table rows have m = \[1\.5\], but the collapse "
                                         r"was asked for m = 2\.25"):
        collapse(t, n_boot=0)
    with pytest.raises(ValueError, match=r"m = \[1\.123457\]"):
        collapse(t.assign(m=1.1234567), n_boot=0)
    with pytest.raises(ValueError, match=r"m = \[1\.5, 2\.0\], but"):
        collapse(t.assign(m=[1.5, 2.0, 1.5, 1.5, 1.5]), m=1.5, n_boot=0)
    ok = t.assign(m=["1.5"] * 4 + ["n/a"])  # text that is not a number is ignored
    assert collapse(ok, m=1.5, n_boot=0).n_points == 5


def test_dem_observable_is_checked_on_simulation_rows_only():
    t = law_table(6).assign(source=["simulation"] * 3 + ["experiment"] * 3)
    t["N_cells"] = [5.0, 6.0, 7.0, -1.0, np.nan, np.nan]  # unusable only on image rows
    fit = collapse(t, n_boot=0, dem_size="N_cells")
    np.testing.assert_array_equal(fit.table["N"].iloc[:3], [5.0, 6.0, 7.0])
    np.testing.assert_array_equal(fit.table["N"].iloc[3:], t["N"].iloc[3:])
    bad = t.assign(N_cells=[5.0, -2.0, 7.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="N_cells"):
        collapse(bad, n_boot=0, dem_size="N_cells")
    assert collapse(t, n_boot=0, dem_size="auto").dem_size == "N_cells"
    # without a source column every row is a simulation's
    with pytest.raises(ValueError, match="N_cells"):
        collapse(bad.drop(columns="source"), n_boot=0, dem_size="N_cells")
    assert collapse(t.drop(columns="N_cells"), n_boot=0, dem_size="auto").dem_size == "N_u"


# ---- outputs --------------------------------------------------------------------

def test_to_dict_holds_every_result_under_its_contract_key():
    t = law_table(12, seed=14)
    fit = collapse(t, n_boot=50, seed=0, level=0.9)
    d = json.loads(json.dumps(fit.to_dict()))  # JSON-clean
    assert d["C"] == fit.C and d["r2"] == fit.r2 and d["n_points"] == 12
    assert d["C_ci"] == list(fit.C_ci) and d["m"] == 2.25 and d["level"] == 0.9
    assert d["C_free"] == fit.C_free and d["r2_free"] == fit.r2_free
    assert d["tau"] == fit.tau and d["n_boot"] == 50 and d["dem_size"] == "N_u"
    assert d["theory"] == TH
    assert d["m_free"] == {"value": fit.m_free.value, "ci": list(fit.m_free.ci),
                           "ci_analytic": list(fit.m_free.ci_analytic), "theory": 2.25,
                           "free": True}
    for v in VARS:
        e = fit.exponents[v]
        assert d["exponents"][v] == {"value": e.value, "ci": list(e.ci),
                                     "ci_analytic": list(e.ci_analytic), "theory": e.theory,
                                     "free": True}
    assert d["paper"] == {"C": 3.39, "r2": 0.98}
    assert "N_u" in d["C_definition"]
    assert d["residuals"] == [{"label": f"r{i}", "residual": float(r)}
                              for i, r in enumerate(fit.residuals)]
    assert d["ranges"] == {v: [float(t[v].min()), float(t[v].max())] for v in VARS}
    assert list(d)[:5] == ["C", "r2", "n_points", "exponents", "theory"]  # contract first
    # without a label column the residuals are labelled by the table's index
    t2 = law_table(6, seed=16, index=pd.Index([5, 7, 9, 11, 13, 15])).drop(columns="label")
    assert [r["label"] for r in collapse(t2, n_boot=0).to_dict()["residuals"]] == \
        ["5", "7", "9", "11", "13", "15"]


def test_numbers_given_as_text_are_fitted_as_numbers():
    # a table read without type inference (every column text) fits like the numbers
    t = law_table(7, seed=17)
    as_text = t.astype({v: str for v in (*VARS, "N")})
    a, b = collapse(t, n_boot=0), collapse(as_text, n_boot=0)
    assert b.C == pytest.approx(a.C, rel=1e-12) and b.r2 == pytest.approx(a.r2, rel=1e-12)
    assert b.exponents["Phi"].value == pytest.approx(a.exponents["Phi"].value, rel=1e-9)


def test_predict_uses_the_fits_m():
    t = law_table(8, seed=18).assign(m=1.5)
    fit = collapse(t, m=1.5, n_boot=0)
    x = np.prod([t[v].to_numpy() ** theory_exponents(1.5)[v] for v in VARS], axis=0)
    np.testing.assert_allclose(fit.predict(t), fit.C * x, rtol=1e-12)


def test_plot_and_png_of_the_fit():
    import matplotlib.pyplot as plt
    from PIL import Image

    fit = collapse(law_table(8, seed=15), n_boot=0)
    fig, ax = plt.subplots()
    dashed = lambda a: [ln for ln in a.lines if ln.get_linestyle() == "--"]  # noqa: E731
    assert fit.plot(ax=ax, show_paper=False) is ax
    assert dashed(ax) == []  # no paper line: show_paper=False was passed on
    solid = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
    assert len(solid) == 1  # the fitted C x line: the fit itself was passed on
    np.testing.assert_allclose(solid[0].get_ydata() / solid[0].get_xdata(), fit.C, rtol=1e-12)
    assert len(dashed(fit.plot())) == 1
    plt.close("all")
    png = fit._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    w_in, h_in = fit.plot().figure.get_size_inches()
    plt.close("all")
    with Image.open(io.BytesIO(png)) as im:
        assert im.size == (round(w_in * 100), round(h_in * 100))  # 100 dpi
    assert plt.get_fignums() == []  # the PNG's figure was closed
