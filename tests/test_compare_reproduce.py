"""``crackscale reproduce`` end to end: the promised files, and a report whose numbers
are those of the tables it wrote.

Runs the hidden ``--tiny`` plan (every stage, 127-bead packings, three images; about a
minute on two cores) once per session; a second run into the same folder must reuse
every DEM run. Reads the committed sample data, ``compare/data/`` (never skipped: a missing folder is
a failure); ``CRACKSCALE_SAMPLE_DATA`` points the test at another sample folder.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from compare import ensemble
from compare.reproduce import PLANS, default_data_dir
from compare.reproduce.report import _f
from compare.tables import read_table, with_dem_size

DATA = Path(os.environ.get("CRACKSCALE_SAMPLE_DATA", default_data_dir()))

PROMISED = ["report.md", "summary.json", "collapse.json", "experiments.csv", "matched.csv",
            "simulations.csv", "finite_size.csv", "collapse_table.csv",
            *(f"figures/{n}.{e}" for n in ("collapse", "sweeps", "gallery")
              for e in ("png", "pdf"))]


def _reproduce(out):
    return subprocess.run([sys.executable, "-m", "compare", "reproduce", "--tiny",
                           "--out", str(out), "--data", str(DATA), "--no-progress"],
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "tiny"
    proc = _reproduce(out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc


def test_tiny_leaves_the_promised_files(tiny):
    out, proc = tiny
    for name in PROMISED:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    for stage in ("images", "dem", "collapse", "figures"):
        assert f"[{stage}]" in proc.stderr  # one summary line per stage
    summary = json.loads((out / "summary.json").read_text())
    assert [s["name"] for s in summary["stages"]] == ["images", "dem", "collapse",
                                                       "figures"]


def test_report_numbers_match_the_tables(tiny):
    out, _ = tiny
    report = (out / "report.md").read_text()
    fits = json.loads((out / "collapse.json").read_text())
    ct = read_table(out / "collapse_table.csv")

    # The fitted rows are the seed ensembles of the simulation table (compare.ensemble,
    # which reproduce uses), less the points outside the fit window.
    # reproduce fits N_cells, the crack-length N the images measure (dem_size "auto")
    sims = with_dem_size(read_table(out / "simulations.csv"), "auto")
    assert fits["simulations"]["dem_size"] == "N_cells"
    mean = ensemble(sims)
    fitted = ct[ct["fit"] == "simulations"]
    assert sorted(np.round(fitted["N"], 6)) == sorted(
        np.round(mean["N"], 6)[np.isin(np.round(mean["N"], 6), np.round(fitted["N"], 6))])
    assert len(fitted) + (ct["fit"] == "excluded").sum() == len(mean)

    # The report's numbers against a plain least-squares fit of the table as written
    # (numpy, not compare.fit): with no stated errors the collapse is ordinary least
    # squares of ln N on the theory's ln X (C), and on ln delta_hat, ln Phi, ln H_eff
    # with an intercept (the free exponents).
    fs = fits["simulations"]
    assert fitted["N_err"].isna().all()
    y = np.log(fitted["N"].to_numpy(float))
    x = np.log(fitted[["delta_hat", "Phi", "H_eff"]].to_numpy(float))
    theory = np.array([2 / 3, -(2 * 2.25 / 3 + 2 / 9), 4 / 3])  # m = 9/4
    ln_c = np.mean(y - x @ theory)
    res = y - ln_c - x @ theory
    assert fs["C"] == pytest.approx(np.exp(ln_c), rel=1e-9)
    assert fs["r2"] == pytest.approx(1 - (res ** 2).sum() / ((y - y.mean()) ** 2).sum(),
                                     rel=1e-9, abs=1e-12)
    # An exponent whose variable does not vary over the fitted points is held at theory
    # (compare.fit, ``free`` False); the others are fitted with the intercept.
    names = ("delta_hat", "Phi", "H_eff")
    free = np.array([np.ptp(x[:, k]) > 0 for k in range(3)])
    assert [fs["exponents"][n]["free"] for n in names] == list(free)
    coef = np.linalg.lstsq(np.column_stack([np.ones(len(y)), x[:, free]]),
                           y - x[:, ~free] @ theory[~free], rcond=None)[0]
    beta = theory.copy()
    beta[free] = coef[1:]
    beta = np.r_[coef[0], beta]
    assert fs["C_free"] == pytest.approx(np.exp(beta[0]), rel=1e-9)
    assert f"C = **{_f(fs['C'])}**" in report
    assert f"r2 = **{_f(fs['r2'])}**" in report
    for k, name in enumerate(names):
        e = fs["exponents"][name]
        assert e["value"] == pytest.approx(beta[k + 1], rel=1e-9, abs=1e-12)
        assert e["theory"] == pytest.approx(theory[k], rel=1e-12)
        assert f"| {name} | {_f(e['value'])} |" in report
    for var, s in fits["sweeps"].items():
        if s is not None:
            assert f"| {var} | {_f(s['value'])} | " in report
    # one seed per point: no stated errors, so none of the misfit is sampling
    assert fs["noise_share"] == 0.0
    assert f"0.0% is the points' stated errors" in report
    assert f"r2 would be at most {_f(fs['r2'])}" in report
    # closed networks: runs with >= 10 clusters and n_clusters N_cells / M >= 0.5
    raw = read_table(out / "simulations.csv")
    judged = raw["n_clusters"] >= 10
    closed = judged & (raw["n_clusters"] * raw["N_cells"] / raw["M"] >= 0.5)
    assert f"{int(closed.sum())} of the {int(judged.sum())} sweep runs" in report

    matched = pd.read_csv(out / "matched.csv")
    exp = read_table(out / "experiments.csv")
    assert np.allclose(matched["N_image"], exp["N"])
    for (_, r), frame, packing in zip(matched.iterrows(), exp["N_frame"], exp["packing"]):
        # The matched runs' crack-length N in the image's frame comes first, from the
        # same runs as N_u: N_cells for the cell frame, N_crack for the solid one.
        dem_n = {"cells": r["N_dem_cells"], "solid": r["N_dem_crack"]}[frame]
        name = {"cells": "N_cells", "solid": "N_crack"}[frame]
        assert r["N_dem_frame"] == pytest.approx(dem_n, rel=1e-12)
        comb = np.hypot(r["N_image_err"], np.nan_to_num(r["N_dem_frame_err"]))
        agrees = bool(abs(r["N_image"] - dem_n) <= comb)
        assert bool(r["within_error_frame"]) == agrees
        assert bool(r["within_2_error_frame"]) == bool(abs(r["N_image"] - dem_n) <= 2 * comb)
        assert r["packing"] == packing
        # the image against its own rendered state, beside the comparison with the runs
        truth = pd.read_csv(DATA / "metadata.csv").set_index("image")["truth_N_cells"]
        assert r["N_truth_ratio"] == pytest.approx(r["N_image"] / truth[r["image"]], rel=1e-6)
        assert f"{_f(r['L_c_ratio'])} | {_f(r['N_truth_ratio'])} |" in report
        assert (f"| {packing} | {_f(r['H_eff'])} | {_f(r['N_image'])} | "
                f"{_f(r['N_image_err'])} | {_f(dem_n)} ({name}) | "
                f"{_f(r['N_dem_frame_err'])} | {_f(r['N_image'] / dem_n)} | "
                f"{'yes' if agrees else 'no'} | {_f(r['N_dem'])} |") in report
    # the collapse's observable first, then the bond count (column N DEM)
    assert (f"; {int(matched['within_error_frame'].sum())} of {len(matched)} agree within "
            f"the combined error bar ({int(matched['within_2_error_frame'].sum())} within "
            "twice it; exact standard uncertainties would give about "
            f"{0.68 * len(matched):.1f} and {0.95 * len(matched):.1f}). Against the bond "
            "count N_u") in report
    assert f"{int(matched['within_error'].sum())} of {len(matched)} agree." in report
    assert "N_crack" in sims and np.isfinite(pd.to_numeric(sims["N_crack"])).all()
    fsize = pd.read_csv(out / "finite_size.csv")
    for _, r in fsize.iterrows():
        assert f"| {int(r['M'])} | {bool(r['disordered'])} | {int(r['n_runs'])} | " \
               f"{_f(r['N'])} |" in report
    assert f"over {fs['n_points']} points" in report
    # the window is stated with its numbers, the all-points fit and the spread table shown
    assert "4 <= N <= M/10, not every bond broken" in report
    n_out = sum(fits["window"]["n_excluded"].values())
    assert n_out == (ct["fit"] == "excluded").sum()
    if "simulations_all_points" in fits:
        assert fits["simulations_all_points"]["n_points"] == fs["n_points"] + n_out
        assert f"C = {_f(fits['simulations_all_points']['C'])}, r2 = " in report
    assert "## Single-run chaos against ensemble spread" in report
    assert len(sims) >= 2 * len(PLANS["tiny"].phis)


def test_second_run_reuses_every_dem_run(tiny):
    out, _ = tiny
    from _cli_helpers import run_cli

    before = json.loads((out / "collapse.json").read_text())["simulations"]["C"]
    # In this process (the first run was a real one): only the reuse is under test.
    proc = run_cli("reproduce", "--tiny", "--out", out, "--data", DATA, "--no-progress")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "(0 new," in proc.stderr
    assert json.loads((out / "collapse.json").read_text())["simulations"]["C"] == before


def test_missing_data_folder_exits_2(tmp_path):
    # Its own missing folder: runs whatever sample data the checkout has.
    proc = subprocess.run([sys.executable, "-m", "compare", "reproduce", "--tiny", "--out",
                           str(tmp_path / "o"), "--data", str(tmp_path / "none")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "none" in lines[0], proc.stderr
    assert not (tmp_path / "o" / "report.md").exists()


def test_collapse_cli_refits_what_reproduce_fitted(tiny, capsys):
    # one window rule in one place: the CLI on reproduce's simulations table gives the
    # report's windowed fit, and its all-points fit sees every ensemble
    from compare.cli import main

    out, _ = tiny
    fs = json.loads((out / "collapse.json").read_text())
    assert main(["collapse", str(out / "simulations.csv"), "--json", "--bootstrap", "0"]) == 0
    d = json.loads(capsys.readouterr().out.strip())
    assert d["n_points"] == fs["simulations"]["n_points"]
    assert d["C"] == pytest.approx(fs["simulations"]["C"], rel=1e-12)
    assert d["window"]["n_excluded"] == fs["window"]["n_excluded"]
    assert d["all_points"]["n_points"] == len(ensemble(read_table(out / "simulations.csv")))
