"""benchmarks/_agreement.py: matched, image-only and truth-only shares, by hand."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from _agreement import agreement  # noqa: E402


def line(shape, row, c0, c1):
    m = np.zeros(shape, bool)
    m[row, c0:c1] = True
    return m


def test_identical_networks_agree_fully():
    t = line((40, 60), 20, 5, 55)
    g = agreement(t, t)
    assert (g["truth_px"], g["image_px"]) == (50, 50)
    assert g["matched"] == 1 and g["truth_only"] == 0 and g["image_only"] == 0
    assert g["ratio"] == 1


def test_a_line_within_the_tolerance_matches_and_one_beyond_does_not():
    t = line((40, 60), 20, 5, 55)
    assert agreement(line((40, 60), 23, 5, 55), t, tol_px=3)["matched"] == 1
    g = agreement(line((40, 60), 24, 5, 55), t, tol_px=3)
    assert g["matched"] == 0 and g["truth_only"] == 1 and g["image_only"] == 1


def test_half_a_crack_missed_and_a_spurious_branch():
    t = line((40, 80), 20, 0, 60)               # 60 px of truth
    sk = line((40, 80), 20, 0, 30)              # the image reads its left half ...
    sk[30:40, 70] = True                        # ... and a 10 px branch far from it
    rim = np.zeros((40, 80), bool)
    rim[:, 65:] = True
    g = agreement(sk, t, tol_px=2, rim=rim)
    # Truth pixels within 2 px of the image's line: columns 0..31.
    assert g["matched"] == pytest.approx(32 / 60)
    assert g["truth_only"] == pytest.approx(28 / 60)
    assert g["image_only"] == pytest.approx(10 / 60)
    assert g["image_only_rim"] == pytest.approx(10 / 60) and g["image_only_interior"] == 0
    assert g["truth_only_rim"] == 0
    assert g["ratio"] == pytest.approx(30 / 32)


def test_skeleton_on_a_bead_is_counted():
    t = line((40, 60), 20, 5, 55)
    beads = np.zeros((40, 60), bool)
    yy, xx = np.mgrid[:40, :60]
    beads |= (yy - 20) ** 2 + (xx - 30) ** 2 <= 8 ** 2   # a bead of radius 8 on the line
    g = agreement(t, t, beads=beads)
    # Along the diameter the nearest pixel off the bead is at |x - 30| = 9, so the depth
    # is 9 - |x - 30|, over 2 px for |x - 30| <= 6: 13 columns.
    assert g["in_bead"] == pytest.approx(13 / 50)


def test_no_truth_gives_nan_shares_and_shapes_must_match():
    g = agreement(line((10, 10), 5, 0, 5), np.zeros((10, 10), bool))
    assert g["truth_px"] == 0 and np.isnan(g["matched"]) and np.isnan(g["ratio"])
    with pytest.raises(ValueError, match="differ in shape"):
        agreement(np.zeros((5, 5), bool), np.zeros((5, 6), bool))


def test_isolated_short_cracks_are_pieces_that_miss_the_outline():
    from _agreement import isolated_share

    packing = np.zeros((60, 100), bool)
    packing[5:55, 5:95] = True
    t = np.zeros((60, 100), bool)
    t[30, 5:40] = True          # 35 px from the outline inwards: meets it
    t[20, 50:60] = True         # 10 px, isolated: counted
    t[40, 20:90] = True         # 70 px, isolated but long: not counted
    assert isolated_share(t, packing, max_px=32) == pytest.approx(10 / 115)
    # With a longer limit the 70 px piece counts too; the one meeting the outline never.
    assert isolated_share(t, packing, max_px=100) == pytest.approx(80 / 115)
    assert np.isnan(isolated_share(np.zeros_like(t), packing, max_px=32))
