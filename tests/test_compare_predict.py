"""compare.predict / crackscale predict: the fitted law at new inputs, its intervals,
and its inversion for one input."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from compare.cli import main
from compare.fit import collapse, theory_exponents
from compare.prediction import INPUTS, load_fit, parse_uncertain, predict
from compare.tables import experiment_row

C0 = 2.7
TH = theory_exponents(9 / 4)


def law(delta_hat, phi, h_eff, C=C0):
    return C * delta_hat ** TH["delta_hat"] * phi ** TH["Phi"] * h_eff ** TH["H_eff"]


def _meta(rng, n):
    return pd.DataFrame({"image": [f"img{i}.tif" for i in range(n)],
                         "Phi": rng.uniform(1.5, 9, n), "delta_wet_um": rng.uniform(1, 20, n),
                         "R_wet_um": rng.uniform(40, 90, n),
                         "H": rng.choice([4.0, 8.0, 16.0], n), "F_fr": 0.02})


def _table(meta, noise=None):
    """Experiment rows built by the run-table code itself, N from the law."""
    rows = []
    for i, m in meta.iterrows():
        n_true = law(m.delta_wet_um / m.R_wet_um, m.Phi, m.H / m.F_fr)
        n = n_true * (1 if noise is None else math.exp(noise[i]))
        rows.append(experiment_row({"N": n}, m))
    return pd.DataFrame(rows)


NEW = {"phi": 3.0, "delta_wet_um": 6.0, "r_wet_um": 55.0, "height": 8.0, "friction": 0.02}


def test_predict_inverts_collapse_exactly(tmp_path):
    meta = _meta(np.random.default_rng(4), 9)
    table = _table(meta)
    fit = collapse(table, n_boot=0)
    # at the fitted rows: the N that went in, via the experiment's own variables
    for (_, m), n in zip(meta.iterrows(), table["N"]):
        p = predict(fit, phi=m.Phi, delta_wet_um=m.delta_wet_um, r_wet_um=m.R_wet_um,
                    height=m.H, friction=m.F_fr)
        assert p.N == pytest.approx(n, rel=1e-12)
        assert p.N_ci[0] == pytest.approx(n, rel=1e-9) and p.N_ci[1] == pytest.approx(n, rel=1e-9)
    # at new inputs: the law itself, by hand; the same from a dict and a JSON file
    by_hand = C0 * (6 / 55) ** (2 / 3) * 3.0 ** -(1.5 + 2 / 9) * 400.0 ** (4 / 3)
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(fit.to_dict()))
    for f in (fit, fit.to_dict(), path, str(path)):
        assert predict(f, **NEW).N == pytest.approx(by_hand, rel=1e-12)
    # delta_hat, H_eff given directly (friction defaults to the experiments' 0.02)
    p = predict(fit, phi=3.0, delta_hat=6 / 55, H_eff=400)
    assert p.N == pytest.approx(by_hand, rel=1e-12)
    assert predict(fit, phi=3.0, delta_wet_um=6, r_wet_um=55, height=8).N == pytest.approx(
        by_hand, rel=1e-12)


def test_intervals_cover_the_truth_at_the_stated_level():
    """Over repeated noisy tables (fixed seed): the law's interval covers the true N, the
    one-packing interval covers a new noisy packing, and the interval with uncertain
    inputs covers the truth at the true inputs, each about 95% of the time."""
    rng = np.random.default_rng(20261215)
    reps, n, sigma = 250, 10, 0.15
    meta = _meta(rng, n)
    exact = _table(meta)
    true = law(6 / 55, 3.0, 400.0)
    s_phi, s_d = 0.3, 0.6  # standard uncertainties of two inputs
    hits = np.zeros(3)
    for _ in range(reps):
        noisy = exact.assign(N=exact["N"] * np.exp(rng.normal(0, sigma, n)))
        fit = collapse(noisy, n_boot=0)
        p = predict(fit, **NEW)
        hits[0] += p.N_ci[0] <= true <= p.N_ci[1]
        new_packing = true * math.exp(rng.normal(0, sigma))
        hits[1] += p.N_pi[0] <= new_packing <= p.N_pi[1]
        phi_obs = 3.0 + rng.normal(0, s_phi)
        d_obs = 6.0 + rng.normal(0, s_d)
        q = predict(fit, **dict(NEW, phi=(phi_obs, s_phi), delta_wet_um=f"{d_obs}±{s_d}"))
        hits[2] += q.N_ci[0] <= true <= q.N_ci[1]
    cover = hits / reps
    # binomial standard error at 95%: 1.4% for 250 draws; allow about 3 of them
    assert np.all(np.abs(cover - 0.95) < 0.04), cover
    assert p.level == 0.95


def test_solve_round_trips_every_input():
    meta = _meta(np.random.default_rng(7), 12)
    fit = collapse(_table(meta, np.random.default_rng(8).normal(0, 0.1, 12)), n_boot=0)
    p = predict(fit, **NEW)
    for name in ("phi", "delta_wet_um", "r_wet_um", "height", "friction"):
        others = {k: v for k, v in NEW.items() if k != name}
        s = predict(fit, solve=name, target_n=p.N, **others)
        assert s.value == pytest.approx(NEW[name], rel=1e-10), name
        lo, hi = s.value_ci
        assert lo < s.value < hi
    reduced = {"phi": 3.0, "delta_hat": 6 / 55, "H_eff": 400.0}
    for name in ("delta_hat", "H_eff"):
        s = predict(fit, solve=name, target_n=p.N,
                    **{k: v for k, v in reduced.items() if k != name})
        assert s.value == pytest.approx(reduced[name], rel=1e-10)
    # a larger target needs a taller packing (exponent +4/3)
    s2 = predict(fit, solve="height", target_n=2 * p.N,
                 **{k: v for k, v in NEW.items() if k != "height"})
    assert s2.value == pytest.approx(8.0 * 2 ** (3 / 4), rel=1e-10)
    assert set(INPUTS) >= {"phi", "delta_wet_um", "r_wet_um", "height", "friction"}


@pytest.mark.filterwarnings("ignore:.*outside the fitted range")
def test_fits_from_reproduce_json_and_from_the_users_own_table(tmp_path):
    meta = _meta(np.random.default_rng(9), 8)
    table = _table(meta, np.random.default_rng(10).normal(0, 0.05, 8))
    fit = collapse(table, n_boot=0)
    other = collapse(table.assign(N=table["N"] * 2), n_boot=0)
    multi = tmp_path / "collapse.json"  # as reproduce writes it: fits keyed by name
    multi.write_text(json.dumps({"simulations": other.to_dict(), "images": fit.to_dict(),
                                 "sweeps": {"H_eff": None}}))
    assert predict(multi, **NEW).N == pytest.approx(predict(fit, **NEW).N, rel=1e-12)
    assert predict(multi, fit_key="simulations", **NEW).N == pytest.approx(
        predict(other, **NEW).N, rel=1e-12)
    with pytest.raises(ValueError, match="no fit 'nope'.*simulations, images"):
        load_fit(multi, key="nope")
    # the user's table: metadata columns and N only, no run-table columns
    own = meta.drop(columns="image").assign(N=table["N"].to_numpy())
    own.to_csv(tmp_path / "mine.csv", index=False)
    assert predict(tmp_path / "mine.csv", **NEW).N == pytest.approx(
        predict(fit, **NEW).N, rel=1e-12)


def test_inputs_outside_the_fitted_range_warn():
    fit = collapse(_table(_meta(np.random.default_rng(11), 6)), n_boot=0)
    with pytest.warns(UserWarning, match="Phi = 50 is outside the fitted range"):
        p = predict(fit, **dict(NEW, phi=50))
    assert len(p.warnings) == 1
    d = fit.to_dict()
    del d["ranges"]
    with pytest.warns(UserWarning, match="does not record its range"):
        predict(d, **NEW)


def test_parse_uncertain():
    assert parse_uncertain("2±0.1") == parse_uncertain("2+-0.1") == parse_uncertain((2, 0.1))
    assert parse_uncertain(" 3 ").err == 0 and parse_uncertain(4).value == 4
    for bad in ("abc", "2±-1", "1±2±3", "nan"):
        with pytest.raises(ValueError):
            parse_uncertain(bad)


@pytest.fixture
def fit_json(tmp_path):
    fit = collapse(_table(_meta(np.random.default_rng(12), 8),
                          np.random.default_rng(13).normal(0, 0.1, 8)), n_boot=0)
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(fit.to_dict()))
    return path, fit


def test_cli_prints_n_and_solves(fit_json, capsys):
    path, fit = fit_json
    args = ["predict", "--fit", str(path), "--phi", "3+-0.1", "--delta-wet-um", "6",
            "--r-wet-um", "55", "--height", "8"]
    assert main([*args, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    p = predict(fit, **dict(NEW, phi="3±0.1"))
    assert d["N"] == pytest.approx(p.N, rel=1e-12) and d["N_ci"] == pytest.approx(list(p.N_ci))
    assert main(args) == 0
    assert capsys.readouterr().out.startswith(f"N = {p.N:.4g}  [")
    assert main(["predict", "--fit", str(path), "--phi", "3", "--delta-wet-um", "6",
                 "--r-wet-um", "55", "--solve", "height", "--target-n", str(p.N),
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["value"] == pytest.approx(8.0, rel=1e-10)


@pytest.mark.parametrize("extra", [
    ["--phi", "abc", "--delta-wet-um", "6", "--r-wet-um", "55", "--height", "8"],
    ["--delta-wet-um", "6", "--r-wet-um", "55", "--height", "8"],                # no phi
    ["--phi", "3", "--delta-wet-um", "-6", "--r-wet-um", "55", "--height", "8"],
    ["--phi", "3", "--delta-hat", "0.1", "--delta-wet-um", "6", "--r-wet-um", "5",
     "--height", "8"],                                                             # both forms
    ["--phi", "3", "--delta-wet-um", "6", "--r-wet-um", "55", "--solve", "height"],  # no target
    ["--phi", "3", "--delta-wet-um", "6", "--r-wet-um", "55", "--height", "8",
     "--solve", "height", "--target-n", "10"],                                     # given twice
    ["--phi", "3", "--delta-wet-um", "6", "--r-wet-um", "55", "--height", "8",
     "--solve", "volume", "--target-n", "10"],                                     # not an input
])
def test_cli_bad_inputs_exit_2_with_one_line(fit_json, capsys, extra):
    path, _ = fit_json
    with pytest.raises(SystemExit) if "volume" in extra else _nothing():
        rc = main(["predict", "--fit", str(path), *extra])
        assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err


def test_cli_bad_fit_files_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    inputs = ["--phi", "3", "--delta-hat", "0.1", "--h-eff", "400"]
    for f in (tmp_path / "missing.json", bad):
        assert main(["predict", "--fit", str(f), *inputs]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ")


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
