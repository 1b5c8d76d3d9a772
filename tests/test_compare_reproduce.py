"""``crackscale reproduce --quick`` end to end: the promised files, and a report whose
numbers are those of the tables it wrote.

Runs once per session (about a minute and a half on two cores); a second run into the
same folder must reuse every DEM run. Needs the embedded ``sample_data/`` (issue 4);
``CRACKSCALE_SAMPLE_DATA`` points the test at another sample folder.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import compare
from compare.reproduce.report import _f
from compare.reproduce import PLANS, aggregate_seeds, default_data_dir, find_metadata
from compare.tables import read_table

DATA = Path(os.environ.get("CRACKSCALE_SAMPLE_DATA", default_data_dir()))


def _have_data() -> bool:
    try:
        find_metadata(DATA)
        return True
    except OSError:
        return False


pytestmark = pytest.mark.skipif(not _have_data(), reason=f"no sample data in {DATA}")

PROMISED = ["report.md", "summary.json", "collapse.json", "experiments.csv", "matched.csv",
            "simulations.csv", "finite_size.csv", "collapse_table.csv",
            *(f"figures/{n}.{e}" for n in ("collapse", "sweeps", "gallery")
              for e in ("png", "pdf"))]


def _reproduce(out):
    return subprocess.run([sys.executable, "-m", "compare", "reproduce", "--quick",
                           "--out", str(out), "--data", str(DATA), "--no-progress"],
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "quick"
    proc = _reproduce(out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc


def test_quick_leaves_the_promised_files(quick):
    out, proc = quick
    for name in PROMISED:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    for stage in ("images", "dem", "collapse", "figures"):
        assert f"[{stage}]" in proc.stderr  # one summary line per stage
    summary = json.loads((out / "summary.json").read_text())
    assert [s["name"] for s in summary["stages"]] == ["images", "dem", "collapse",
                                                       "figures"]


def test_report_numbers_match_the_tables(quick):
    out, _ = quick
    report = (out / "report.md").read_text()
    fits = json.loads((out / "collapse.json").read_text())
    ct = read_table(out / "collapse_table.csv")

    # The fitted rows are the seed-averaged simulation table, less the excluded points.
    sims = read_table(out / "simulations.csv")
    mean = aggregate_seeds(sims)
    fitted = ct[ct["fit"] == "simulations"]
    assert sorted(np.round(fitted["N"], 6)) == sorted(
        np.round(mean["N"], 6)[np.isin(np.round(mean["N"], 6), np.round(fitted["N"], 6))])
    assert len(fitted) + (ct["fit"] == "excluded").sum() == len(mean)

    # Refitting the table as written gives the report's numbers.
    refit = compare.collapse(fitted, n_boot=0)
    fs = fits["simulations"]
    assert refit.C == pytest.approx(fs["C"], rel=1e-6)
    assert refit.r2 == pytest.approx(fs["r2"], rel=1e-6, abs=1e-9)
    assert f"C = **{_f(fs['C'])}**" in report
    assert f"r2 = **{_f(fs['r2'])}**" in report
    for name, e in fs["exponents"].items():
        assert refit.exponents[name].value == pytest.approx(e["value"], rel=1e-6, abs=1e-9)
        assert f"| {name} | {_f(e['value'])} |" in report
    for var, s in fits["sweeps"].items():
        if s is not None:
            assert f"| {var} | {_f(s['value'])} | " in report

    matched = pd.read_csv(out / "matched.csv")
    exp = read_table(out / "experiments.csv")
    assert np.allclose(matched["N_image"], exp["N"])
    for _, r in matched.iterrows():
        assert f"| {_f(r['N_image'])} | {_f(r['N_image_err'])} | {_f(r['N_dem'])} |" in report
        # The matched runs' crack-length N_crack sits beside N_u, from the same runs.
        assert f"| {_f(r['N_dem_crack'])} | {_f(r['N_image'] / r['N_dem_crack'])} |" in report
    assert "N_crack" in sims and np.isfinite(pd.to_numeric(sims["N_crack"])).all()
    fsize = pd.read_csv(out / "finite_size.csv")
    for _, r in fsize.iterrows():
        assert f"| {int(r['M'])} | {bool(r['disordered'])} | {int(r['n_runs'])} | " \
               f"{_f(r['N'])} |" in report
    assert f"over {fs['n_points']} points" in report
    assert len(sims) >= 2 * len(PLANS["quick"].phis)


def test_second_run_reuses_every_dem_run(quick):
    out, _ = quick
    before = json.loads((out / "collapse.json").read_text())["simulations"]["C"]
    proc = _reproduce(out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "(0 new," in proc.stderr
    assert json.loads((out / "collapse.json").read_text())["simulations"]["C"] == before


def test_missing_data_folder_exits_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "compare", "reproduce", "--tiny", "--out",
                           str(tmp_path / "o"), "--data", str(tmp_path / "none")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error:") and len(proc.stderr.strip().splitlines()) == 1
