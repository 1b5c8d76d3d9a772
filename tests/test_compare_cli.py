"""``crackscale collapse``: JSON keys, figure output, exit status 2 on bad tables."""

import json

import numpy as np
import pandas as pd
import pytest

from compare.cli import main
from compare.fit import theory_exponents
from compare.tables import write_table


def law_rows(n, source, seed):
    rng = np.random.default_rng(seed)
    th = theory_exponents()
    t = pd.DataFrame({"source": source, "label": [f"{source}{i}" for i in range(n)],
                      "Phi": rng.uniform(1.5, 9, n), "delta_hat": rng.uniform(0.01, 0.4, n),
                      "H_eff": rng.uniform(10, 500, n), "m": 9 / 4})
    t["N"] = 3.0 * np.exp(sum(th[v] * np.log(t[v]) for v in th) + rng.normal(0, 0.1, n))
    if source == "experiment":
        t["N_err"] = 0.2 * t["N"]
        t["bead_class"] = np.where(t["Phi"] < 5, "G-10M", "G-50F")
        t["Phi_err"] = 0.1 * t["Phi"]
    return t


@pytest.fixture()
def tables(tmp_path):
    a = write_table(law_rows(20, "simulation", 1), tmp_path / "sim.csv")
    b = write_table(law_rows(6, "experiment", 2), tmp_path / "exp.parquet")
    return a, b


def test_collapse_json_keys_and_figure(tables, tmp_path, capsys):
    fig = tmp_path / "out" / "collapse.png"
    assert main(["collapse", *map(str, tables), "--json", "-o", str(fig),
                 "--bootstrap", "200"]) == 0
    d = json.loads(capsys.readouterr().out.strip())
    for key in ("C", "r2", "n_points", "exponents", "theory"):
        assert key in d
    assert d["n_points"] == 26
    assert set(d["exponents"]) == {"delta_hat", "Phi", "H_eff"}
    assert all(len(e["ci"]) == 2 for e in d["exponents"].values())
    assert d["C"] == pytest.approx(3.0, rel=0.15)
    assert fig.is_file() and fig.with_suffix(".pdf").is_file()


def test_collapse_text_and_source_filter(tables, capsys):
    assert main(["collapse", str(tables[0]), str(tables[1]), "--source", "simulation",
                 "--bootstrap", "0"]) == 0
    out = capsys.readouterr().out
    assert "C = " in out and "n = 20" in out


def run_cli(*args):
    from _cli_helpers import run_cli as run

    return run("collapse", *args)


def test_bad_tables_exit_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    neg = tmp_path / "neg.csv"
    t = law_rows(8, "simulation", 3)
    t.loc[2, "N"] = -1
    t.to_csv(neg, index=False)
    for args in ([str(bad)], [str(tmp_path / "missing.csv")], [str(neg)]):
        proc = run_cli(*args)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr


def _seeded_table(path):
    """Three seeds at 12 points of the law (M = 4000, inside 4 <= N <= 400) and two
    near-onset ensembles (N = 500) and one fragmented ensemble (N = 1.5)."""
    rng = np.random.default_rng(4)
    th = theory_exponents()
    rows = []
    pts = [(phi, 0.15, h) for phi in (1.5, 2.0, 2.5) for h in (15.0, 30.0, 60.0, 120.0)]
    for k, (phi, dh, h) in enumerate(pts + [(1.2, 0.3, 2000.0), (1.3, 0.3, 3000.0),
                                            (9.0, 0.01, 10.0)]):
        law = 3.0 * dh ** th["delta_hat"] * phi ** th["Phi"] * h ** th["H_eff"]
        for seed in (1, 2, 3):
            n = 500.0 if k in (12, 13) else 1.5 if k == 14 else \
                law * np.exp(rng.normal(0, 0.1))
            assert k >= 12 or 4 <= n <= 400
            rows.append({"source": "simulation", "label": f"p{k}s{seed}", "Phi": phi,
                         "delta_hat": dh, "H_eff": h, "m": 2.25, "N": n, "M": 4000,
                         "friction": 1 / h, "disordered": True, "seed": seed,
                         "bonds_intact": 50})
    write_table(pd.DataFrame(rows), path)
    return path


def test_collapse_window_and_ensemble_flags_end_to_end(tmp_path, capsys):
    csv = _seeded_table(tmp_path / "seeded.csv")

    def fit(*flags):
        assert main(["collapse", str(csv), "--json", "--bootstrap", "0", *flags]) == 0
        return json.loads(capsys.readouterr().out.strip())

    d = fit()  # defaults: ensembles, window 4 <= N <= M/10
    assert d["n_points"] == 12 and d["all_points"]["n_points"] == 15
    assert d["window"]["n_excluded"] == {"all_bonds_broken": 0, "too_few_clusters": 2,
                                         "too_small": 1}
    assert d["window"]["min_n"] == 4 and d["window"]["min_clusters"] == 10
    assert abs(d["exponents"]["Phi"]["value"] - d["theory"]["Phi"]) < 0.3
    assert fit("--no-ensemble")["n_points"] == 36
    off = fit("--no-window")
    assert off["n_points"] == 15 and "window" not in off
    assert fit("--window-min-clusters", "7")["n_points"] == 14  # 500 <= 4000/7
    assert fit("--window-min-n", "1")["n_points"] == 13
    fig = tmp_path / "c.png"
    assert main(["collapse", str(csv), "-o", str(fig), "--bootstrap", "0"]) == 0
    out = capsys.readouterr().out
    assert "fit window: 4 <= N <= M/10" in out and "all points (n = 15)" in out
    assert fig.is_file()
