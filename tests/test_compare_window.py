"""The fit window (compare.window): the rule on hand-made rows, and a collapse on
synthetic tables that the window rescues from near-onset and fragmentation points."""

import math

import numpy as np
import pandas as pd
import pytest

from compare import collapse, collapse_windowed, in_window
from compare.fit import theory_exponents
from compare.reproduce import fit_mask
from compare.window import K_MIN, N_MIN, exclusion_reasons


def test_defaults_are_the_stated_numbers():
    assert N_MIN == 4 and K_MIN == 10


def test_rule_on_hand_made_rows_boundaries_inclusive():
    t = pd.DataFrame({
        "source": ["simulation"] * 6 + ["experiment"] * 3,
        "N": [10.0, 10.001, 4.0, 3.999, 1.3, 50.0, 1000.0, 3.0, 20.0],
        "M": [100, 100, 100, 100, 100, 100, np.nan, np.nan, 150],
        "bonds_intact": [5, 5, 5, 5, 0, 5, np.nan, np.nan, 0],
    })
    reasons = exclusion_reasons(t)
    assert list(reasons) == ["", "too_few_clusters", "", "too_small", "all_bonds_broken",
                             "too_few_clusters", "", "too_small", "too_few_clusters"]
    # image rows never count as 'every bond broken' (the column is a simulation's)
    assert list(in_window(t)) == [r == "" for r in reasons]
    # each part can be switched off; other numbers move the bounds
    assert in_window(t, min_n=None)[3]
    assert in_window(t, min_clusters=None)[1] and in_window(t, min_clusters=None)[5]
    assert in_window(t, min_clusters=2)[5] and not in_window(t, min_clusters=2.1)[5]
    assert not in_window(t, min_n=None, min_clusters=None)[4]  # bonds rule stays
    # the old public wrapper is the same rule
    assert list(fit_mask(t)) == list(in_window(t))
    with pytest.raises(ValueError):
        in_window(t, min_clusters=0)


def _synthetic(seed=5, M=3000.0, C=3.0, noise=0.05):
    """Rows from the law inside the window, plus near-onset points (N flattened near
    M/4, far above M/10) and fragmentation points (N clamped near 1.3)."""
    rng = np.random.default_rng(seed)
    th = theory_exponents()
    kinds = {"inside": [], "onset": [], "fragment": []}
    want = {"inside": 40, "onset": 12, "fragment": 12}
    while any(len(kinds[k]) < want[k] for k in kinds):
        phi = math.exp(rng.uniform(math.log(1.2), math.log(10)))
        dh = math.exp(rng.uniform(math.log(0.01), math.log(0.5)))
        h = math.exp(rng.uniform(math.log(10), math.log(3000)))
        law = C * dh ** th["delta_hat"] * phi ** th["Phi"] * h ** th["H_eff"]
        if 8 <= law <= 250:
            kind, n = "inside", law * math.exp(rng.normal(0, noise))
        elif 600 <= law <= 3e4:
            kind, n = "onset", M / 4 * (law / 600) ** 0.1
        elif 0.05 <= law <= 1.0:
            kind, n = "fragment", 1.33 * law ** 0.05
        else:
            continue
        if len(kinds[kind]) < want[kind]:
            kinds[kind].append({"source": "simulation", "label": f"{kind}{len(kinds[kind])}",
                                "Phi": phi, "delta_hat": dh, "H_eff": h, "m": 2.25, "N": n,
                                "M": M, "bonds_intact": 10, "kind": kind})
    return pd.DataFrame([r for k in kinds.values() for r in k])


def test_window_recovers_the_law_and_all_points_do_not():
    t = _synthetic()
    wf = collapse_windowed(t, n_boot=0)
    th = theory_exponents()
    assert wf.fit.n_points == 40  # exactly the rows drawn inside the window
    assert wf.excluded == {"all_bonds_broken": 0, "too_few_clusters": 12, "too_small": 12}
    assert list(wf.reasons[t["kind"] == "inside"]) == [""] * 40
    # tolerance: 0.05 log noise over 40 rows gives exponent SEs of about 0.02
    for v in th:
        assert wf.exponents[v].value == pytest.approx(th[v], abs=0.08), v
    assert wf.C == pytest.approx(3.0, rel=0.1) and wf.r2 > 0.98
    # the all-points fit is pulled off: the window is what recovers the law
    a = wf.all_points
    assert a.n_points == 64
    assert max(abs(a.exponents[v].value - th[v]) for v in th) > 0.3
    assert a.r2 < 0.9
    # the headline dict keeps the old keys and adds the window and the all-points fit
    d = wf.to_dict()
    assert d["n_points"] == 40 and d["all_points"]["n_points"] == 64
    assert d["window"]["n_excluded"]["too_small"] == 12
    assert d["window"]["min_n"] == 4 and d["window"]["min_clusters"] == 10
    # the plain collapse keeps fitting every row (its default is unchanged)
    assert collapse(t, n_boot=0).n_points == 64


def test_window_off_is_the_all_points_fit_and_bad_values_still_raise():
    t = _synthetic()
    off = collapse_windowed(t, min_n=None, min_clusters=None, n_boot=0)
    assert off.fit.n_points == 64 and off.all_points is off.fit
    bad = t.copy()
    bad.loc[3, "N"] = -1.0  # an error, not a silent exclusion
    with pytest.raises(ValueError, match="finite and positive"):
        collapse_windowed(bad, n_boot=0)
    with pytest.raises(ValueError, match="fit window"):
        collapse_windowed(t, min_n=1e6, n_boot=0)


def test_windowed_plot_draws(tmp_path):
    import matplotlib.pyplot as plt

    ax = collapse_windowed(_synthetic(), n_boot=0).plot()
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert any("not fitted" in lab for lab in labels)
    plt.close(ax.figure)


def test_predict_takes_a_windowed_fit():
    from compare import predict

    wf = collapse_windowed(_synthetic(), n_boot=0)
    p = predict(wf, phi=2.0, delta_hat=0.1, H_eff=100.0)
    law = wf.C * 0.1 ** (2 / 3) * 2.0 ** (-(1.5 + 2 / 9)) * 100.0 ** (4 / 3)
    assert p.N == pytest.approx(law, rel=1e-9)
