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
