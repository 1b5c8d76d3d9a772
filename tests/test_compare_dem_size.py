"""The DEM observable used as the simulations' N: new run-table columns, ``--dem-size``.

Hand-built tables only (no DEM run): simulation rows carry ``N = N_u`` and an
``N_crack`` that follows the law with another prefactor, so which column a fit used
shows in its ``C``.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest

from compare import aggregate_seeds, collapse, read_table, simulation_row, write_table
from compare.cli import main
from compare.fit import C_DEFINITION, theory_exponents
from compare.tables import DEM_SIZES, OPTIONAL_COLUMNS, with_dem_size

NEW = ("u_open", "N_open", "u_crack", "N_crack", "N_cells", "area_fraction")

SUMMARY = {"M": 613, "bonds_initial": 1746, "bonds_intact": 1600, "u": 239,
           "N_u": 12 * 613**2 / 239**2, "u_open": 200.0, "N_open": 12 * 613**2 / 200**2,
           "u_crack": 250.5, "N_crack": 52.25, "N_cells": 61.5, "area_fraction": 0.85, "n_clusters": 9,
           "mean_cluster_size": 68.1, "phi": 2.0, "delta_hat": 0.1, "friction": 0.05,
           "m": 2.25, "H_eff": 20.0}
OLD_SUMMARY = {k: v for k, v in SUMMARY.items() if k not in NEW}
PARAMS = {"phi": 2.0, "delta_hat": 0.1, "friction": 0.05, "m": 2.25, "disk_radius": 13,
          "disordered": True, "seed": 7}

C_U, C_CRACK, C_OPEN = 5.0, 2.0, 3.0


def law_table(n=16, *, seed=0, experiments=0):
    """Simulation rows with N = N_u = C_U x, N_crack = C_CRACK x, N_open = C_OPEN x."""
    rng = np.random.default_rng(seed)
    th = theory_exponents()
    t = pd.DataFrame({"source": "simulation", "label": [f"s{i}" for i in range(n)],
                      "Phi": rng.uniform(1.5, 9, n), "delta_hat": rng.uniform(0.01, 0.4, n),
                      "H_eff": rng.uniform(10, 500, n), "m": 9 / 4})
    x = np.exp(sum(th[v] * np.log(t[v]) for v in th))
    noise = np.exp(rng.normal(0, 0.05, n))
    t["N"] = t["N_u"] = C_U * x * noise
    t["N_err"] = np.nan
    t["N_crack"] = C_CRACK * x * noise
    t["N_open"] = C_OPEN * x * noise
    if experiments:
        e = t.iloc[:experiments].copy()
        e["source"] = "experiment"
        e["label"] = [f"e{i}" for i in range(experiments)]
        e["N"] = C_CRACK * x[:experiments]
        e["N_err"] = 0.1 * e["N"]
        e[["N_u", "N_crack", "N_open"]] = np.nan
        t = pd.concat([t, e], ignore_index=True)
    return t


# ----------------------------------------------------------------------------- tables

def test_new_columns_follow_N_u_in_the_schema():
    i = OPTIONAL_COLUMNS.index("N_u")
    assert OPTIONAL_COLUMNS[i + 1:i + 1 + len(NEW)] == NEW


def test_simulation_row_copies_the_new_observables():
    row = simulation_row(SUMMARY, params=PARAMS)
    for key in NEW:
        assert row[key] == SUMMARY[key] and isinstance(row[key], float)
    assert row["N"] == row["N_u"] == pytest.approx(12 * 613**2 / 239**2)  # N stays N_u


def test_old_summaries_still_work_and_null_becomes_nan():
    row = simulation_row(OLD_SUMMARY, params=PARAMS)
    assert not set(NEW) & set(row)  # like the other optional keys: no column
    assert row["N"] == row["N_u"]
    # summary.json stores inf/NaN as null
    assert math.isnan(simulation_row({**SUMMARY, "N_open": None}, params=PARAMS)["N_open"])
    mixed = pd.DataFrame([simulation_row(SUMMARY, params=PARAMS),
                          simulation_row(OLD_SUMMARY, params=PARAMS)])
    assert mixed["N_crack"].iloc[0] == 52.25 and np.isnan(mixed["N_crack"].iloc[1])


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_new_columns_round_trip(tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    t = pd.DataFrame([simulation_row(SUMMARY, params={**PARAMS, "seed": s})
                      for s in range(2)])
    back = read_table(write_table(t, tmp_path / f"runs{suffix}"))
    cols = list(back.columns)
    assert cols[cols.index("N_u") + 1:cols.index("N_u") + 1 + len(NEW)] == list(NEW)
    for key in NEW:
        np.testing.assert_allclose(back[key], t[key], rtol=1e-9)


def test_aggregate_seeds_averages_the_new_observables():
    rows = [simulation_row({**SUMMARY, "N_crack": v}, params={**PARAMS, "seed": s})
            for s, v in enumerate((40.0, 50.0, 60.0))]
    agg = aggregate_seeds(pd.DataFrame(rows))
    assert len(agg) == 1 and agg["N_crack"].iloc[0] == pytest.approx(50.0)
    # a seed without the observable: the mean is unknown, not a mean of the others
    rows[1] = simulation_row(OLD_SUMMARY, params={**PARAMS, "seed": 1})
    assert np.isnan(aggregate_seeds(pd.DataFrame(rows))["N_crack"].iloc[0])


def test_sweep_table_carries_the_new_columns(tmp_path):
    # runs.csv is rebuilt from the catalog's summary.json files through simulation_row
    import dem
    from compare.sweep import rebuild_table, run_key

    for seed, summary in ((0, SUMMARY), (1, OLD_SUMMARY)):
        p = dem.Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=13,
                       seed=seed).to_dict()
        d = tmp_path / run_key(p)
        d.mkdir()
        (d / "params.json").write_text(json.dumps(p))
        (d / "summary.json").write_text(json.dumps(summary))
    rebuild_table(tmp_path)
    t = read_table(tmp_path / "runs.csv").sort_values("seed")
    assert set(NEW) <= set(t.columns)
    assert t["N_crack"].iloc[0] == 52.25 and np.isnan(t["N_crack"].iloc[1])
    assert (t["N"] == t["N_u"]).all()


# ----------------------------------------------------------------------------- selection

def test_with_dem_size_replaces_simulation_N_only():
    t = law_table(8, experiments=2)
    t.loc[0, "N_err"] = 1.0  # e.g. an N_u standard error over seeds
    assert with_dem_size(t) is t and with_dem_size(t, "N_u") is t
    out = with_dem_size(t, "N_crack")
    sim = (t["source"] == "simulation").to_numpy()
    np.testing.assert_array_equal(out["N"][sim], t["N_crack"][sim])
    assert out["N_err"][sim].isna().all()  # N_u's error does not belong to N_crack
    pd.testing.assert_frame_equal(out[~sim], t[~sim])
    pd.testing.assert_frame_equal(with_dem_size(out, "N_crack"), out)  # idempotent
    t["N_crack_err"] = 0.5
    assert (with_dem_size(t, "N_crack")["N_err"][sim] == 0.5).all()


def test_with_dem_size_errors():
    t = law_table(4)
    with pytest.raises(ValueError, match="'N_crack' column"):
        with_dem_size(t.drop(columns="N_crack"), "N_crack")
    t.loc[2, "N_crack"] = np.nan
    with pytest.raises(ValueError,
                       match=r"'N_crack'.*missing for 1 simulation row\(s\) \(s2\)"):
        with_dem_size(t, "N_crack")
    with pytest.raises(ValueError, match="dem_size must be one of"):
        with_dem_size(t, "N_area")
    exp_only = law_table(3).drop(columns=["N_crack"]).assign(source="experiment")
    pd.testing.assert_frame_equal(with_dem_size(exp_only, "N_crack"), exp_only)


# ----------------------------------------------------------------------------- fit

def test_collapse_fits_the_chosen_observable():
    t = law_table()
    default = collapse(t, n_boot=0)
    assert default.dem_size == "N_u" and default.C == pytest.approx(C_U, rel=0.05)
    for name, c in (("N_crack", C_CRACK), ("N_open", C_OPEN)):
        fit = collapse(t, n_boot=0, dem_size=name)
        assert fit.C == pytest.approx(c, rel=0.05)
        assert fit.C / default.C == pytest.approx(c / C_U, rel=1e-9)  # same rows, same x
        np.testing.assert_array_equal(fit.table["N"], t[name])
        d = fit.to_dict()
        assert d["dem_size"] == name and f"N = {name} (" in d["C_definition"]
    d = default.to_dict()
    assert d["dem_size"] == "N_u" and d["C_definition"] == C_DEFINITION


def test_collapse_names_the_observable_when_its_values_are_bad():
    t = law_table(6)
    t.loc[1, "N_open"] = np.inf  # u_open = 0: no open crack
    with pytest.raises(ValueError, match="column 'N_open' must be finite and positive"):
        collapse(t, n_boot=0, dem_size="N_open")
    assert collapse(t, n_boot=0).C > 0  # N_u is untouched


def test_plot_names_the_observable():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = law_table(8, experiments=2)
    fit = collapse(t[t["source"] == "simulation"], n_boot=0, dem_size="N_crack")
    ax = fit.plot()
    texts = [x.get_text() for x in ax.get_legend().get_texts()]
    assert any(r"$N_{\rm crack}$" in s for s in texts)
    assert "N_{\\rm crack}" in ax.get_ylabel()
    plt.close(ax.figure)
    from compare.figures import plot_collapse

    ax = plot_collapse(t, collapse(t, n_boot=0))  # default: as before
    assert ax.get_ylabel() == "cluster size $N$"
    assert any("($N_u$)" in x.get_text() for x in ax.get_legend().get_texts())
    plt.close(ax.figure)


# ----------------------------------------------------------------------------- CLI

@pytest.fixture()
def table_path(tmp_path):
    return write_table(law_table(experiments=3), tmp_path / "runs.csv")


def cli_json(capsys, *args):
    assert main(["collapse", *map(str, args), "--json", "--bootstrap", "0"]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_dem_size_uses_that_column(table_path, capsys):
    d = cli_json(capsys, table_path, "--dem-size", "N_crack")
    # simulations at C_CRACK, the three images at C_CRACK too
    assert d["dem_size"] == "N_crack" and d["C"] == pytest.approx(C_CRACK, rel=0.05)
    assert d["n_points"] == 19
    assert main(["collapse", str(table_path), "--dem-size", "N_open", "--bootstrap",
                 "0"]) == 0
    assert "DEM N = N_open" in capsys.readouterr().out


def test_cli_default_is_unchanged(table_path, capsys):
    plain = cli_json(capsys, table_path)
    assert cli_json(capsys, table_path, "--dem-size", "N_u") == plain
    direct = collapse(read_table(table_path), n_boot=0).to_dict()
    assert plain["C"] == direct["C"] and plain["r2"] == direct["r2"]  # bit for bit
    assert plain["dem_size"] == "N_u" and plain["C_definition"] == C_DEFINITION
    assert plain["C"] > 3.0  # the table's N (= N_u), pulled up from the images' 2


def test_cli_missing_column_exits_2_naming_it(tmp_path, table_path, capsys):
    old = write_table(law_table().drop(columns=["N_crack"]), tmp_path / "old.csv")
    assert main(["collapse", str(table_path), str(old), "--dem-size", "N_crack"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert "'N_crack'" in err[0] and "old.csv" in err[0]
    # experiment-only tables need no DEM column; the default needs none either
    exp = write_table(law_table(experiments=6).iloc[-6:].drop(columns=["N_crack"]),
                      tmp_path / "exp.csv")
    assert main(["collapse", str(exp), "--dem-size", "N_crack", "--bootstrap", "0"]) == 0
    assert main(["collapse", str(old), "--bootstrap", "0"]) == 0


def test_cell_frame_observable_is_a_choice_everywhere(tmp_path, capsys):
    # N_cells (dem.crack_size, the cell frame) is one of the DEM sizes: copied from a
    # summary into a row, averaged over seeds, taken as N by with_dem_size and by
    # `collapse --dem-size N_cells`, whose choices are DEM_SIZES.
    from compare.cli.collapse import add_arguments
    import argparse

    assert "N_cells" in DEM_SIZES and "N_cells" in OPTIONAL_COLUMNS
    row = simulation_row({**SUMMARY, "N_cells": 60.0}, params=PARAMS)
    assert row["N_cells"] == 60.0 and row["N"] == pytest.approx(SUMMARY["N_u"])
    rows = [simulation_row({**SUMMARY, "N_cells": v}, params={**PARAMS, "seed": s})
            for s, v in ((1, 50.0), (2, 70.0))]
    assert aggregate_seeds(pd.DataFrame(rows))["N_cells"].iloc[0] == pytest.approx(60.0)
    t = law_table(12)
    t["N_cells"] = 1.5 * t["N_crack"]  # C_CELLS = 3
    out = with_dem_size(t, "N_cells")
    np.testing.assert_array_equal(out["N"], t["N_cells"])
    path = write_table(t, tmp_path / "cells.csv")
    d = cli_json(capsys, path, "--dem-size", "N_cells")
    assert d["dem_size"] == "N_cells" and d["C"] == pytest.approx(1.5 * C_CRACK, rel=0.05)
    p = argparse.ArgumentParser()
    add_arguments(p)
    choices = next(a.choices for a in p._actions if a.dest == "dem_size")
    assert tuple(choices) == ("auto", *DEM_SIZES)


def test_frame_observables_name_dem_sizes():
    from compare.law import FRAME_DEM_SIZES
    from crackvision.measure import PACKING_AREAS

    assert FRAME_DEM_SIZES == {"cells": "N_cells", "solid": "N_crack"}
    assert set(FRAME_DEM_SIZES) <= set(PACKING_AREAS)
    assert set(FRAME_DEM_SIZES.values()) <= set(DEM_SIZES)


def test_auto_dem_size_is_the_cell_frame_where_every_simulation_row_has_it():
    from compare.law import DEFAULT_DEM_SIZE, resolve_dem_size

    sim = pd.DataFrame({"source": ["simulation", "simulation", "experiment"],
                        "N": [3.0, 4.0, 5.0], "N_cells": [6.0, 8.0, np.nan]})
    assert DEFAULT_DEM_SIZE == "N_cells"
    # the image row's missing N_cells does not matter: images have their own N
    assert resolve_dem_size(sim, "auto") == "N_cells"
    assert with_dem_size(sim, "auto")["N"].tolist() == [6.0, 8.0, 5.0]
    # one simulation row from an older summary: the whole table falls back to N_u
    old = sim.assign(N_cells=[6.0, np.nan, np.nan])
    assert resolve_dem_size(old, "auto") == "N_u"
    assert resolve_dem_size(sim.drop(columns="N_cells"), "auto") == "N_u"
    # a named observable is never replaced
    assert resolve_dem_size(old, "N_crack") == "N_crack"
