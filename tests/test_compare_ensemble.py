"""compare.ensemble averages what it says: geometric means over seeds, the standard
error of mean ln N, grouping that ignores only the seed; image rows untouched."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from compare import ensemble
from compare.ensembles import spread_table


def sim(seed, N, *, friction=0.0125, N_crack=None, extra=None, label=None):
    p = {"phi": 2.0, "delta_hat": 0.1, "friction": friction, "disordered": True,
         "seed": seed, "disk_radius": 13, **(extra or {})}
    return {"source": "simulation", "label": label or f"s{seed}", "Phi": 2.0,
            "delta_hat": 0.1, "H_eff": 1 / friction, "m": 2.25, "N": N, "N_u": N,
            "N_err": np.nan, "N_crack": N if N_crack is None else N_crack,
            "M": 600 + seed, "disordered": True, "seed": seed, "n_seeds": 1,
            "bonds_intact": 100 * seed, "params_json": json.dumps(p, sort_keys=True)}


IMAGE = {"source": "experiment", "label": "img", "Phi": 2.0, "delta_hat": 0.03,
         "H_eff": 200.0, "m": 2.25, "N": 55.0, "N_err": 5.0, "M": 900.0}


def test_geometric_mean_and_log_standard_error_by_hand():
    t = pd.DataFrame([sim(1, 10.0, N_crack=5.0), sim(2, 20.0, N_crack=5.0),
                      sim(3, 40.0, N_crack=20.0), IMAGE])
    e = ensemble(t)
    assert len(e) == 2
    r = e.iloc[0]
    # ln 10, ln 20, ln 40 are evenly spaced by ln 2: mean ln 20, sd ln 2 (ddof 1)
    assert r["N"] == pytest.approx(20.0, rel=1e-12)
    assert r["N_sd_log"] == pytest.approx(math.log(2), rel=1e-12)
    assert r["N_err"] == pytest.approx(20.0 * math.log(2) / math.sqrt(3), rel=1e-12)
    assert r["N_arith"] == pytest.approx(70 / 3, rel=1e-12)
    assert r["N_u"] == pytest.approx(20.0, rel=1e-12)
    assert r["N_crack"] == pytest.approx(500 ** (1 / 3), rel=1e-12)  # (5*5*20)^(1/3)
    assert r["N_crack_err"] == pytest.approx(
        500 ** (1 / 3) * np.std(np.log([5, 5, 20]), ddof=1) / math.sqrt(3), rel=1e-12)
    assert r["M"] == pytest.approx(602.0) and r["bonds_intact"] == pytest.approx(200.0)
    assert r["n_seeds"] == 3 and r["seeds"] == "1+2+3" and r["seed"] == 1
    # the image row passes through unchanged, after the ensembles
    img = e.iloc[1]
    for k, v in IMAGE.items():
        assert img[k] == v


def test_grouping_ignores_only_the_seed():
    t = pd.DataFrame([sim(1, 10.0), sim(2, 40.0),
                      sim(1, 30.0, friction=0.025),                  # another friction
                      sim(2, 50.0, extra={"polydispersity": 0.05}),  # any other field
                      sim(3, 60.0, extra={"polydispersity": 0.05})])
    e = ensemble(t)
    assert list(e["n_seeds"]) == [2, 1, 2]
    assert e["N"].iloc[0] == pytest.approx(20.0)
    assert e["N"].iloc[1] == 30.0 and math.isnan(e["N_err"].iloc[1])
    assert e["N"].iloc[2] == pytest.approx(math.sqrt(50 * 60))
    # rows without params_json group by their parameter columns, seed left out
    cols = pd.DataFrame([sim(1, 10.0), sim(2, 40.0), sim(1, 30.0, friction=0.025)]) \
        .drop(columns="params_json")
    assert list(ensemble(cols)["n_seeds"]) == [2, 1]


def test_missing_value_spoils_the_group_and_ensemble_is_idempotent():
    t = pd.DataFrame([sim(1, 10.0), sim(2, 40.0, N_crack=np.nan)])
    e = ensemble(t)
    assert e["N"].iloc[0] == pytest.approx(20.0) and math.isnan(e["N_crack"].iloc[0])
    e2 = ensemble(e)
    pd.testing.assert_frame_equal(e2, e)


def test_spread_table_medians():
    rows = [sim(s, n, friction=f) for f, ns in ((0.01, (10, 20, 40)), (0.02, (10, 10, 10)),
                                                (0.03, (5, 5, 5)))
            for s, n in zip((1, 2, 3), ns)]
    e = ensemble(pd.DataFrame(rows))
    sp = spread_table(e)
    assert len(sp) == 1 and sp["ensembles"].iloc[0] == 3
    assert sp["sd_log"].iloc[0] == pytest.approx(0.0)  # median of (ln 2, 0, 0)
    by = pd.Series(["a", "b", "b"], index=e.index)
    sp = spread_table(e, by=by).set_index("geometry")
    assert sp.loc["a", "sd_log"] == pytest.approx(math.log(2))
    assert sp.loc["a", "se_log"] == pytest.approx(math.log(2) / math.sqrt(3))
