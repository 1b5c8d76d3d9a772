"""The fidelity study's sweep series (``benchmarks/study_fidelity.py --sweep``): its slope
and its report on cache rows drawn from a known law."""

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import study_fidelity as SF  # noqa: E402


def test_slope_and_its_standard_error_by_hand():
    assert SF._slope([0, 1, 2], [1, 3, 5]) == (pytest.approx(2.0), pytest.approx(0.0))
    # xc = (-1.5, -0.5, 0.5, 1.5), y - 1.25 = (-1.25, -0.25, -0.25, 1.75): slope 4.5 / 5;
    # residuals (0.1, 0.2, -0.7, 0.4), so se = sqrt(0.70 / 2 / 5).
    b, e = SF._slope([0, 1, 2, 3], [0, 1, 1, 3])
    assert b == pytest.approx(0.9)
    assert e == pytest.approx(math.sqrt(0.07))
    assert math.isnan(SF._slope([0, 1], [0, 1])[1])


def _rows(beads, law, *, phis=None, closed=1.0):
    """Cache rows of the reference configuration's Phi sweep with ``N_outline = law(Phi)``
    at every seed (times exp(+-0.01), which the geometric mean cancels)."""
    out = {}
    for p in SF.runs("reference", beads, sweep="phi", values=phis):
        n = law(p["phi"]) * math.exp(0.01 * (p["seed"] - 2))
        row = {**p, "M": beads, "N_outline": n, "n_clusters": closed * beads / n}
        out[SF._key(p)] = row
    return out


def test_series_recovers_a_power_law_at_every_size():
    law = lambda phi: 50.0 * (phi / 2.0) ** -2.0  # noqa: E731
    rows = {**_rows(1000, law), **_rows(5000, law), **_rows(9000, law, phis=[3.0])}
    text = SF.series_report(rows, "reference", "phi")
    assert "M = 1000 (seeds)" in text and "M = 5000 (seeds)" in text
    assert "M = 9000" not in text  # two points only: no exponent with an error
    # Phi 1.5-6 give N 88.9-5.6: all inside 4 <= N <= M/10 at both sizes.
    assert text.count("-2.00 ± 0.00 (5 points)") == 2 * 3
    local = text.split("d ln N / d ln Phi:")[1].split("Clusters per cell")[0]
    assert local.count("-2.00") == 2 * 4
    assert text.split("Clusters per cell")[1].count("1.00") == 2 * 5


def test_series_marks_points_outside_the_window_and_fits_the_common_ones():
    # At M = 300 the window ends at N = 30: Phi 1.5 (88.9) and 2 (50) fall out there,
    # so the exponent over the points inside at every size uses Phi 3, 4 and 6 only.
    law = lambda phi: 50.0 * (phi / 2.0) ** -2.0  # noqa: E731
    rows = {**_rows(300, law, closed=0.0), **_rows(5000, law, closed=0.0)}
    text = SF.series_report(rows, "reference", "phi")
    assert "88.9 (3, sd_ln 0.010) *" in text
    assert "common window points (3)" in text
    assert "-2.00 ± 0.00 (3 points)" in text
    assert text.split("Clusters per cell")[1].count("0.00") == 2 * 5


def _sweep_rows(beads, sweep, centre, law, per_cell):
    """Cache rows of the reference configuration's ``sweep`` around ``centre`` with
    ``N_outline = law(x)`` and ``per_cell(x)`` clusters per network cell at every seed."""
    out = {}
    for p in SF.runs("reference", beads, sweep=sweep, centre=centre):
        n = law(p[sweep]) * math.exp(0.01 * (p["seed"] - 2))
        out[SF._key(p)] = {**p, "M": beads, "N_outline": n,
                           "n_clusters": per_cell(p[sweep]) * beads / n}
    return out


def test_closure_steps_classify_and_judge_each_step_by_hand():
    # delta_hat 0.05, 0.1, 0.2, 0.4 around Phi 3 with N = 5, 8, 20, 40 (local exponents
    # ln(8/5)/ln 2 = 0.678, ln(20/8)/ln 2 = 1.32, 1.00) and clusters per cell 0.9, 0.6,
    # 0.3, 0.1: closed (0.01 from 2/3: the stronger pass), between, open (0.33 > 0.3).
    N = {0.05: 5.0, 0.1: 8.0, 0.2: 20.0, 0.4: 40.0}
    cells = {0.05: 0.9, 0.1: 0.6, 0.2: 0.3, 0.4: 0.1}
    rows = _sweep_rows(1000, "delta_hat", {"phi": 3.0}, N.get, cells.get)
    steps = SF.closure_steps(rows, ["reference"], 1000)
    assert list(steps["centre Phi"]) == [3.0] * 3
    assert steps["local exponent"].tolist() == pytest.approx(
        [math.log(1.6) / math.log(2), math.log(2.5) / math.log(2), 1.0])
    assert list(steps["class"]) == ["closed", "between", "open"]
    assert list(steps["verdict"]) == ["pass (within 0.15)", "no prediction", "pass"]
    assert steps["clusters/cell from"].tolist() == pytest.approx([0.9, 0.6, 0.3])
    assert bool(steps["both in window"].all())  # 4 <= N <= 100


def test_closure_fails_where_the_prediction_does_not_hold():
    # H_eff 20, 40, 80, 160 around Phi 4 (the study's f_fr sweep): the law H_eff^2 (2/3
    # steeper than theory) on closed networks; around Phi 3 the theory's law on open
    # ones. All six steps fail. The two centres' own points (N = 6 at Phi 3 and 4) make
    # one step of the default centre's Phi sweep too: local exponent 0, open, a pass.
    rows = _sweep_rows(2000, "friction", {"phi": 4.0},
                       lambda f: 6.0 * (0.0125 / f) ** 2.0, lambda f: 0.8)
    rows.update(_sweep_rows(2000, "friction", {"phi": 3.0},
                            lambda f: 6.0 * (0.0125 / f) ** (4 / 3), lambda f: 0.05))
    steps = SF.closure_steps(rows, ["reference"], 2000).sort_values(["centre Phi", "from"])
    got = list(zip(steps["centre Phi"], steps["variable"], steps["class"], steps["verdict"]))
    assert got == [(2.0, "Phi", "open", "pass")] + [(3.0, "H_eff", "open", "fail")] * 3 \
        + [(4.0, "H_eff", "closed", "fail")] * 3
    assert steps["deviation"].tolist() == pytest.approx(
        [-SF.THEORY["Phi"]] + [0] * 3 + [2 / 3] * 3, abs=0.02)
    text = SF.closure_report(steps, 2000)
    # N < 4 at H_eff 20 and 40 (4 <= N <= 200 is the window): two steps on each centre
    assert "| the test (new centres) | closed | 3 | 0.67-0.67 | 0 | 0 | 3 | 2 |" in text
    assert "| seen before (centre Phi 2) | open | 1 |" in text
