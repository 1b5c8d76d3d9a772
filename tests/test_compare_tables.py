"""Run tables: round trips, validation, builders, matching."""

import math

import numpy as np
import pandas as pd
import pytest

from compare import (aggregate_seeds, experiment_rows, match_experiment, read_table,
                     sample_matches, simulation_row, write_table)
from compare.tables import write_tables

SUMMARY = {"M": 613, "bonds_initial": 1746, "bonds_intact": 1600, "u": 239, "N_u":
           12 * 613**2 / 239**2, "n_clusters": 9, "mean_cluster_size": 68.1, "events": 146,
           "iterations": 1000, "wall_s": 0.3, "phi": 2.0, "delta_hat": 0.1,
           "friction": 0.05, "m": 2.25, "H_eff": 20.0}
PARAMS = {"phi": 2.0, "delta_hat": 0.1, "friction": 0.05, "m": 2.25, "disk_radius": 13,
          "disordered": True, "seed": 7}


def test_simulation_row_from_summary_and_params():
    row = simulation_row(SUMMARY, params=PARAMS)
    assert row["source"] == "simulation"
    assert row["N"] == pytest.approx(12 * 613**2 / 239**2)
    assert row["H_eff"] == 20.0 and row["Phi"] == 2.0 and row["M"] == 613
    assert row["disordered"] is True and row["seed"] == 7
    assert '"disk_radius": 13' in row["params_json"] and row["version"].startswith("crackscale")


def test_simulation_row_from_result_like_object():
    class R:
        params = PARAMS

        def summary(self):
            return SUMMARY

    assert simulation_row(R())["seed"] == 7


def table():
    rows = [simulation_row(SUMMARY, params={**PARAMS, "seed": s}) for s in range(3)]
    return pd.DataFrame(rows)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip(tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    t = table()
    path = write_table(t, tmp_path / f"runs{suffix}")
    back = read_table(path)
    assert list(back.columns[:7]) == ["source", "label", "Phi", "delta_hat", "H_eff", "m", "N"]
    np.testing.assert_allclose(back["N"], t["N"], rtol=1e-9)
    assert list(back["label"]) == list(t["label"])
    assert not list(tmp_path.glob(".*"))  # no temporary left behind


def test_write_tables_writes_both(tmp_path):
    pytest.importorskip("pyarrow")  # in the [test] extra: a failure under CI (conftest)
    t = table()
    paths = write_tables(t, tmp_path / "sim")
    assert paths == [tmp_path / "sim.csv", tmp_path / "sim.parquet"]
    for p in paths:
        back = read_table(p)
        assert list(back["label"]) == list(t["label"]), p
        np.testing.assert_allclose(back["N"], t["N"], rtol=1e-9)
    assert pd.read_parquet(paths[1])["seed"].tolist() == [0, 1, 2]  # really Parquet


def test_read_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_table(tmp_path / "nope.csv")
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="lacks the run-table column"):
        read_table(tmp_path / "bad.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValueError, match="not a readable"):
        read_table(tmp_path / "empty.csv")
    t = table()
    t.loc[0, "source"] = "guess"
    with pytest.raises(ValueError, match="unknown source"):
        write_table(t, tmp_path / "x.csv")


def test_aggregate_seeds_gives_mean_and_sem():
    t = table()
    t["N"] = [10.0, 12.0, 14.0]
    a = aggregate_seeds(t)
    assert len(a) == 1
    assert a["N"].iloc[0] == pytest.approx(12.0)
    assert a["N_err"].iloc[0] == pytest.approx(2.0 / math.sqrt(3))
    assert a["n_seeds"].iloc[0] == 3


META = pd.DataFrame({
    "image": ["g10_H4.tif", "g25_H4.tif"], "bead_class": ["G-10M", "G-25M"],
    "Phi": [2.0, 8.5], "Phi_err": [0.1, 1.1], "delta_wet_um": [1.0, 21.0],
    "delta_wet_um_err": [1.0, 6.0], "R_wet_um": [34.0, 59.0], "R_wet_um_err": [9.0, 14.0],
    "H": [4, 4], "pixel_size_um": [5.0, 5.0],
})


def test_experiment_rows_from_summaries_and_metadata():
    analyses = [{"image": "/some/where/g25_H4.tif", "N": 40.0, "N_err": 8.0,
                 "crack_length_um": 1.2e4, "pixel_size_um": 5.0, "n_clusters": 12}]
    t = experiment_rows(analyses, META)
    r = t.iloc[0]
    assert r["source"] == "experiment" and r["bead_class"] == "G-25M"
    assert r["delta_hat"] == pytest.approx(21 / 59)
    assert r["delta_hat_err"] == pytest.approx(21 / 59 * math.hypot(6 / 21, 14 / 59))
    assert r["H_eff"] == pytest.approx(4 / 0.02)
    assert r["N"] == 40.0 and r["N_err"] == 8.0 and r["L_c_um"] == 1.2e4
    with pytest.raises(ValueError, match="no row"):
        experiment_rows([{"image": "other.tif", "N": 1.0}], META)
    with pytest.raises(ValueError, match="lacks column"):
        experiment_rows(analyses, META.drop(columns="H"))


def test_match_experiment_agrees_on_H_eff():
    row = META.iloc[1]
    p = match_experiment(row)
    assert p["delta_hat"] == pytest.approx(21 / 59)
    assert p["friction"] == pytest.approx(0.02 / 4)
    assert p["H_eff"] == pytest.approx(experiment_rows([{"image": "g25_H4.tif", "N": 1.0}],
                                                       META)["H_eff"].iloc[0])
    with pytest.raises(ValueError):
        match_experiment({"Phi": 0.5, "delta_hat": 0.1, "H": 1})


def test_sample_matches_is_seeded_and_in_range():
    a = sample_matches(META.iloc[0], 50, rng=3)
    b = sample_matches(META.iloc[0], 50, rng=3)
    assert a == b
    dh = np.array([d["delta_hat"] for d in a])
    phi = np.array([d["phi"] for d in a])
    assert np.all((dh >= 1e-3) & (dh <= 0.5)) and np.all(phi >= 1)
    assert dh.std() > 0 and phi.std() > 0
    assert all(d["friction"] == pytest.approx(0.005) for d in a)  # H has no error


def test_experiment_row_counts_imaged_beads():
    meta = META.assign(bead_radius_um=[20.0, 25.0])
    t = experiment_rows([{"image": "g10_H4.tif", "N": 5.0, "packing_radius_um": 400.0}], meta)
    assert t["M"].iloc[0] == pytest.approx(math.pi / (2 * math.sqrt(3)) * (400 / 20) ** 2)


def test_fit_mask_drops_fully_cracked_and_finite_size_rows():
    from compare.reproduce import MAX_N_FRACTION, fit_mask

    t = pd.DataFrame({"source": ["simulation"] * 3 + ["experiment"] * 2,
                      "N": [10.0, 4 / 3, 200.0, 10.0, 300.0],
                      "M": [613, 613, 613, 900, 900], "bonds_intact": [900, 0, 1700, np.nan,
                                                                       np.nan]})
    assert MAX_N_FRACTION * 613 < 200
    assert list(fit_mask(t)) == [True, False, False, True, False]


def test_written_tables_follow_the_umask(tmp_path):
    import os

    mask = os.umask(0o022)
    try:
        path = write_table(table(), tmp_path / "t.csv")
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644
