"""The time-lapse benchmark's own truths (benchmarks/bench_loop_timelapse.py), on a
hand-made lattice whose answer is known without the benchmark's code."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import dem  # noqa: E402
from dem.time_lapse import _last_frame_truth  # noqa: E402
from bench_loop_timelapse import _placed, visible_cells  # noqa: E402


def _split_lattice(shift=0.0, turn=0.0):
    """A lattice disk with every bond across x = 0 broken, and its right half moved
    ``shift`` mean radii to the right and turned ``turn`` radians clockwise about the
    bottom of the split (so that the crack opens towards the top)."""
    p = dem.lattice_disk(6.0, delta_hat=0.1)
    pos, radii, bonds = p.positions.copy(), p.radii.copy(), np.asarray(p.bonds)
    right = pos[:, 0] > 1e-9
    bottom = np.array([0.0, pos[:, 1].min()])
    c, s = np.cos(turn), np.sin(turn)
    q = pos[right] - bottom
    pos[right] = bottom + np.c_[c * q[:, 0] + s * q[:, 1], -s * q[:, 0] + c * q[:, 1]]
    pos[right, 0] += shift * radii.mean()
    across = right[bonds[:, 0]] != right[bonds[:, 1]]
    gaps = np.linalg.norm(pos[bonds[:, 0]] - pos[bonds[:, 1]], axis=1) - radii[bonds].sum(1)
    return dict(positions=pos, radii=radii, bonds=bonds, intact=~across), gaps[across]


def _n_cells(frame):
    return _last_frame_truth(frame, 1.0, 1.0)["N_cells"]


def _intact(frame):
    return dict(frame, intact=np.ones_like(frame["intact"]))


def test_a_crack_closed_along_part_of_its_length_counts_only_where_open():
    # Turned 0.02 rad the split is open to 0.3 radii at the top and closed (under the
    # rule's min_crack_gap, 0.1 radii) along most of its length. The bonds' truth runs
    # the crack along the whole split; N_visible only where it is open: fewer cracks,
    # so a larger N than the truth's, and still smaller than the intact packing's.
    frame, gaps = _split_lattice(turn=0.02)
    mean_r = frame["radii"].mean()
    assert (gaps < 0.1 * mean_r).sum() > len(gaps) // 2 and gaps.max() > 0.2 * mean_r
    assert _n_cells(frame) < visible_cells(frame) < _n_cells(_intact(frame))


def test_a_crack_closed_or_open_all_along_reads_as_the_truth():
    # Closed everywhere (a small shift, less than the wet overlap) or open everywhere (a
    # whole radius): nothing for N_visible to take back.
    for shift in (0.05, 1.0):
        frame, gaps = _split_lattice(shift=shift)
        assert (gaps < 0.1 * frame["radii"].mean()).all() == (shift < 0.1)
        assert visible_cells(frame) == pytest.approx(_n_cells(frame), rel=1e-12)


def test_placed_is_per_true_bead_whatever_wet_beads_a_reading_found():
    # Three true beads. One reading found all three in the wet frame (in another order)
    # and followed two, one of them a radius off; another found only the first and the
    # third. Each distance lands on its true bead, in dried radii.
    from types import SimpleNamespace

    wet = np.array([[10.0, 10.0], [30.0, 10.0], [50.0, 10.0]])
    dried = wet + [1.0, 0.0]
    lapse = SimpleNamespace(centres_px=[wet, dried])
    nan = np.nan
    first = SimpleNamespace(positions=np.array([[wet[2], wet[0], wet[1]],
                                                [dried[2] + [0, 4.0], dried[0], [nan, nan]]]),
                            radius_dried_px=4.0)
    second = SimpleNamespace(positions=np.array([[wet[0], wet[2]], [dried[0], [nan, nan]]]),
                             radius_dried_px=4.0)
    np.testing.assert_array_equal(_placed(first, lapse, 8.0), [0.0, nan, 1.0])
    np.testing.assert_array_equal(_placed(second, lapse, 8.0), [0.0, nan, nan])


def test_thinned_keeps_every_nth_frame_and_always_the_dried_one():
    from bench_loop_timelapse import thinned

    assert thinned(list(range(11)), 5) == [0, 5, 10]
    assert thinned(list(range(12)), 5) == [0, 5, 10, 11]
    assert thinned(list(range(3)), 1) == [0, 1, 2]
