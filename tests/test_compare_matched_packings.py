"""The DEM runs matched to an image use the packing its metadata names, as a seed ensemble."""

import dataclasses

import pandas as pd
import pytest

from compare.packings import DEFAULT_PACKING, PACKINGS, packing_geometry
from compare.reproduce.plans import PHYSICAL_GEOMETRIES, PLANS
from compare.reproduce.stages import _matched_runs
from compare.rows import experiment_row

ROW = {"image": "a.tif", "Phi": 2.0, "delta_wet_um": 3.0, "R_wet_um": 30.0, "H": 5.0,
       "F_fr": 0.02}


def test_packing_names_map_to_params_fields():
    assert packing_geometry({"packing": "ordered"}) == {"disordered": False,
                                                        "lattice_polydispersity": 0.05}
    assert packing_geometry({"packing": " Disordered "}) == {"disordered": True}
    assert packing_geometry({"packing": "lattice"}) == {"disordered": False}
    # the sweeps' packings are the same two
    assert list(PHYSICAL_GEOMETRIES) == [PACKINGS["ordered"], PACKINGS["disordered"]]


@pytest.mark.parametrize("missing", [{}, {"packing": ""}, {"packing": float("nan")},
                                     {"packing": None}])
def test_a_row_without_a_packing_gets_the_disordered_one(missing):
    assert DEFAULT_PACKING == "disordered"
    assert packing_geometry(missing) == {"disordered": True}


def test_an_unknown_packing_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown packing 'hexagonal'.*ordered, disordered, "
                                         "lattice"):
        packing_geometry({"packing": "hexagonal"})


def test_the_returned_dict_is_a_copy():
    packing_geometry({"packing": "ordered"})["disordered"] = True
    assert PACKINGS["ordered"]["disordered"] is False


def _exp(*packings):
    return pd.DataFrame([{**ROW, "image": f"{k}.tif", "packing": p}
                         for k, p in enumerate(packings)])


def test_nominal_matched_runs_are_one_per_seed_on_the_named_packing():
    plan = dataclasses.replace(PLANS["quick"], seeds=(1, 2), matched_seeds=None, matched_draws=0)
    runs, owner = _matched_runs(_exp("ordered", "disordered", "lattice"), plan)
    assert owner == [0, 0, 1, 1, 2]  # the perfect lattice has no seed to vary
    assert [r["seed"] for r in runs] == [1, 2, 1, 2, 0]
    assert [r["disordered"] for r in runs] == [False, False, True, True, False]
    assert runs[0]["lattice_polydispersity"] == 0.05 and "lattice_polydispersity" not in runs[4]
    for r in runs:
        assert r["disk_radius"] == plan.matched_disk_radius
        assert r["phi"] == 2.0 and r["delta_hat"] == pytest.approx(0.1)
        assert r["friction"] == pytest.approx(0.02 / 5.0)
        assert "H_eff" not in r and "draw" not in r


def test_matched_seeds_replace_the_sweep_seeds():
    # quick mode: the sweeps at seeds 1 and 2, the images' matched runs at 1-4
    plan = PLANS["quick"]
    assert plan.seeds == (1, 2) and plan.matched_seeds == (1, 2, 3, 4)
    runs, owner = _matched_runs(_exp("disordered", "lattice"), plan)
    assert owner == [0, 0, 0, 0, 1]
    assert [r["seed"] for r in runs] == [1, 2, 3, 4, 0]


def test_drawn_matched_runs_pair_each_draw_with_a_seed():
    row = {**ROW, "Phi_err": 0.1, "H_err": 0.5, "packing": "disordered"}
    plan = dataclasses.replace(PLANS["full"], seeds=(1, 2, 3), matched_draws=4)
    runs, owner = _matched_runs(pd.DataFrame([row]), plan)
    assert owner == [0] * 4
    assert [r["seed"] for r in runs] == [1, 2, 3, 1]
    assert len({r["phi"] for r in runs}) == 4  # four different draws
    again, _ = _matched_runs(pd.DataFrame([row]), plan)
    assert again == runs  # seeded draws


def test_experiment_rows_carry_the_packing_and_use_its_area_fraction():
    summary = {"N": 20.0, "N_err": 1.0, "packing_radius_um": 1000.0, "bead_radius_um": 25.0}
    meta = pd.Series({**ROW, "packing": "ordered", "packing_fraction": 0.8})
    row = experiment_row(summary, meta)
    assert row["packing"] == "ordered"
    assert row["M"] == pytest.approx(0.8 * (1000.0 / 25.0) ** 2)
    bare = experiment_row(summary, pd.Series(ROW))
    assert bare["packing"] == ""
    assert bare["M"] == pytest.approx(0.9069 * 1600, rel=1e-4)


def test_images_are_read_with_the_metadata_packing_fraction(tmp_path, monkeypatch):
    import crackvision
    from compare.reproduce import images

    (tmp_path / "a.tif").write_bytes(b"")
    pd.DataFrame([{**ROW, "packing": "disordered", "packing_fraction": 0.84,
                   "packing_fraction_err": 0.03, "pixel_size_um": 2.0,
                   "bead_radius_um": 25.0}]).to_csv(tmp_path / "metadata.csv", index=False)
    seen = {}

    class Result:
        def summary(self):
            return {"N": 20.0, "N_err": 1.0, "packing_radius_um": 1000.0,
                    "bead_radius_um": 25.0, "N_radii": {"packing": "cells"}}

    def fake_analyze(path, **kwargs):
        seen.update(kwargs)
        return Result()

    monkeypatch.setattr(crackvision, "analyze", fake_analyze)
    exp = images.analyse_images(tmp_path, progress=False)
    assert seen == {"bead_radius": 25.0, "spacing": 2.0, "packing_fraction": 0.84,
                    "packing_fraction_err": 0.03}
    assert exp["packing"].tolist() == ["disordered"]


def test_a_metadata_table_with_an_unknown_packing_is_refused_when_read():
    from compare.rows import normalize_metadata

    table = pd.DataFrame([{**ROW, "packing": "ordered"}, {**ROW, "packing": "hcp"}])
    with pytest.raises(ValueError, match="unknown packing 'hcp'"):
        normalize_metadata(table)
    assert len(normalize_metadata(table.iloc[:1])) == 1


def test_reproduce_exits_2_on_an_unknown_packing(tmp_path):
    import shutil

    from _cli_helpers import run_cli
    from compare.data import sample_dir

    data = tmp_path / "data"
    shutil.copytree(sample_dir(), data)
    meta = pd.read_csv(data / "metadata.csv")
    meta.loc[0, "packing"] = "hexagonal"
    meta.to_csv(data / "metadata.csv", index=False)
    proc = run_cli("reproduce", "--tiny", "--out", tmp_path / "out", "--data", data,
                   "--no-progress")
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "unknown packing 'hexagonal'" in lines[0], proc.stderr
