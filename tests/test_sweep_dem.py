"""Real DEM runs (91 beads) end to end through the sweep: determinism, table contents."""

import json

import numpy as np

import dem
from compare.cli import main
from compare.sweep import run_sweep
from compare.tables import read_table

CONFIG = {"sweep": {"friction": [0.05, 0.01], "disordered": [False, True], "seed": [0, 1]},
          "fixed": {"phi": 4.0, "delta_hat": 0.1, "beads": 91}}


def _summaries(out, keys):
    res = {}
    for k in keys:
        s = json.loads((out / k / "summary.json").read_text())
        s.pop("wall_s")
        res[k] = s
    return res


def test_same_config_gives_the_same_runs_whatever_the_worker_count(tmp_path):
    a = run_sweep(CONFIG, tmp_path / "a", workers=2, progress=False)
    b = run_sweep(CONFIG, tmp_path / "b", workers=1, progress=False)
    assert a.ok and b.ok and a.done == b.done == 8
    assert a.keys == b.keys
    assert _summaries(tmp_path / "a", a.keys) == _summaries(tmp_path / "b", b.keys)
    for k in a.keys:
        ra = dem.load_result(tmp_path / "a" / k / "state.npz")
        rb = dem.load_result(tmp_path / "b" / k / "state.npz")
        np.testing.assert_array_equal(ra.positions, rb.positions)
        np.testing.assert_array_equal(ra.intact, rb.intact)
    # The catalog agrees with the runs: one row each, N = N_u = 12 M^2/u^2.
    table = read_table(tmp_path / "a" / "runs.csv").set_index("run")
    for k, s in _summaries(tmp_path / "a", a.keys).items():
        row = table.loc[k]
        assert row["M"] == s["M"] == 91 and row["u"] == s["u"]
        assert row["N"] == np.float64(row["N_u"])
        assert np.isclose(row["N_u"], 12 * 91**2 / s["u"] ** 2)
        assert np.isclose(row["H_eff"], 1 / s["friction"]) and row["Phi"] == 4.0
    # A stored run reproduces a direct call.
    k = a.keys[0]
    direct = dem.simulate(dem.Params.from_dict(
        json.loads((tmp_path / "a" / k / "params.json").read_text()))).summary()
    direct.pop("wall_s")
    assert json.loads(json.dumps(direct)) == _summaries(tmp_path / "a", [k])[k]


def test_example_style_cli_sweep_end_to_end(tmp_path, capsys):
    cfg = tmp_path / "small.toml"
    cfg.write_text("[sweep]\nfriction = [0.1, 0.02]\ndisk_radius = [5]\n"
                   "[fixed]\nphi = 2.0\ndelta_hat = 0.1\n")
    out = tmp_path / "runs"
    assert main(["sweep", str(cfg), "--out", str(out), "--workers", "2"]) == 0
    assert "2 done, 0 skipped, 0 failed" in capsys.readouterr().out
    table = read_table(out / "runs.parquet")
    assert sorted(table["H_eff"]) == [10.0, 50.0]
