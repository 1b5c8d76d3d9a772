"""The geometry-only crack rules (benchmarks/_observable.py, used by
study_observable_truth.py and bench_loop.py) and the bead route's tools
(study_bead_route.py), on hand-made lattice states whose answer is known without the
code."""

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import dem  # noqa: E402
import _observable as ot  # noqa: E402


def _state(positions, radii, bonds, intact):
    labels = ot.components(len(positions), bonds[intact])
    return SimpleNamespace(positions=positions, radii=radii, bonds=bonds, intact=intact,
                           labels=labels)


def _lattice(radius=5.0):
    p = dem.lattice_disk(radius, delta_hat=0.1)
    return p.positions.copy(), p.radii.copy(), np.asarray(p.bonds)


def test_an_intact_lattice_reads_the_same_under_every_rule():
    pos, radii, bonds = _lattice()
    r = ot.observable_rules(_state(pos, radii, bonds, np.ones(len(bonds), bool)))
    assert r["closed_share"] == 0.0
    for key in ("closed", "G0", "G1"):
        assert r[key] == pytest.approx(r["truth"], rel=1e-12)


def test_two_halves_pulled_apart_read_the_same_under_every_rule():
    # Every bond across x = 0 broken and the right half moved half a radius away: the
    # crack lies between two clusters, which geometry sees as well as the bonds do.
    pos, radii, bonds = _lattice()
    right = pos[:, 0] > 1e-9
    pos[right, 0] += 0.5
    intact = right[bonds[:, 0]] == right[bonds[:, 1]]
    r = ot.observable_rules(_state(pos, radii, bonds, intact))
    assert len(np.unique(ot.components(len(pos), bonds[intact]))) == 2
    for key in ("closed", "G0", "G1"):
        assert r[key] == pytest.approx(r["truth"], rel=1e-9)
    assert r["truth"] < ot.observable_rules(
        _state(pos, radii, bonds, np.ones(len(bonds), bool)))["truth"]  # it is a crack


def test_a_broken_bond_whose_beads_still_touch_is_closed():
    pos, radii, bonds = _lattice()
    intact = np.ones(len(bonds), bool)
    intact[0] = False  # one bridge gone, its beads untouched (they overlap)
    r = ot.observable_rules(_state(pos, radii, bonds, intact))
    assert r["closed_share"] == 1.0
    # A lone broken bond is no crack: every rule reads the intact disk.
    assert r["truth"] == pytest.approx(r["G0"], rel=1e-12)


def test_a_vacancy_is_a_pore_for_the_bonds_and_a_crack_for_rule_g1():
    # Two neighbouring beads taken out of the middle: the eight round the hole stay
    # bonded to each other, so the pairs across it were never bonded: the truth and G0
    # apply the same hop rule to them. G1 calls every open pair a broken bond, and the
    # gaps across the hole (1.3-4 radii) exceed the truth's wide_crack_gap (1 radius):
    # a crack across the hole whatever the hops. The sites are moved by up to 2 % of a
    # radius: on the perfect lattice the beads round a hole are cocircular in fours,
    # and the power-diagram edges across it have no length.
    pos, radii, bonds = _lattice()
    pos += np.random.default_rng(0).uniform(-0.02, 0.02, pos.shape)
    order = np.argsort(np.hypot(*pos.T))
    keep = ~np.isin(np.arange(len(pos)), order[:2])
    index = np.cumsum(keep) - 1
    kept_bonds = index[bonds[keep[bonds].all(axis=1)]]
    state = _state(pos[keep], radii[keep], kept_bonds, np.ones(len(kept_bonds), bool))
    r = ot.observable_rules(state)
    assert r["G0"] == pytest.approx(r["truth"], rel=1e-12)
    assert r["G1"] < r["truth"]


# --------------------------------------------------------------------------- bead route

def _rendered(pos, radii, bonds, intact, px=8.0, **look):
    """study_bead_route's render of the state (its frame and the segmentation that its
    bead finder uses): the module, the gray image, the segmentation, the bead centres
    and radii in the image's pixels."""
    import study_bead_route as br

    state = dict(positions=pos, radii=radii, bonds=bonds, intact=intact)
    gray, centres, rad = br._frame_of(state, px, **look)
    return br, gray, br.segment(gray, scale_px=px), centres, rad


def test_the_bead_route_finds_every_bead_of_a_small_lattice():
    pos, radii, bonds = _lattice()
    br, gray, seg, centres, _ = _rendered(pos, radii, bonds, np.ones(len(bonds), bool))
    found = br.find_beads(gray, seg.packing, 8.0)
    assert len(found) == len(pos)
    from scipy.spatial import cKDTree
    dist, idx = cKDTree(found).query(centres)
    assert len(np.unique(idx)) == len(pos) and dist.max() < 1.5  # px, of 8 px radii


def test_the_bead_route_reads_touching_beads_as_contacts_and_a_crack_as_gaps():
    # The right half moved half a radius away: the pairs across x = 0 along the rows
    # gap by 0.4 radii (3.2 px), the diagonal ones by 0.19 radii (1.5 px, a hairline
    # that an 8-px image does not resolve; either reading is allowed for those). A
    # render without bead texture, so that only the geometry is tested.
    pos, radii, bonds = _lattice()
    right = pos[:, 0] > 1e-9
    pos[right, 0] += 0.5
    intact = right[bonds[:, 0]] == right[bonds[:, 1]]
    br, gray, _, centres, rad = _rendered(pos, radii, bonds, intact, texture=0.0,
                                          bead_contrast_spread=0.0)
    pairs = np.sort(bonds, axis=1)
    contact = br.read_contacts(gray, centres, rad, pairs)
    gap = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1) - 2 * radii[0]
    assert contact[intact].all()
    wide = ~intact & (gap > 0.3)
    assert wide.sum() >= 10 and not contact[wide].any()
    # G0 of the image's contacts, computed in pixels, is the same rule in the state's
    # units (N is a ratio of areas); reading hairlines as contacts can only remove
    # cracks, so it is at least the state's own G0 (contacts: gaps under 0.1 radii).
    in_px = ot.g0(centres, rad, pairs, contact)
    labels = ot.components(len(pos), pairs[contact])
    assert in_px == pytest.approx(ot.n_cells(pos, radii, labels, pairs[contact],
                                             np.ones(int(contact.sum()), bool)), rel=1e-9)
    g0_state = ot.observable_rules(_state(pos, radii, bonds, intact))["G0"]
    assert in_px >= g0_state * (1 - 1e-9)


def test_two_frames_read_the_truth_of_a_split_lattice():
    # Wet: the intact lattice. Dried: every bond across x = 0 broken and the right half
    # moved half a radius away. At 16 px per radius every gap shows (the diagonal
    # pairs' 0.19 radii are 3 px), so the bonds read from the wet image and the contacts
    # from the dried one are the state's own (the bead texture can hide one contact of
    # the 240; a lone missing bond inside the lattice is no crack), and N_cells is the
    # truth's.
    import study_bead_route as br

    wet_pos, radii, bonds = _lattice()
    pos = wet_pos.copy()
    right = pos[:, 0] > 1e-9
    pos[right, 0] += 0.5
    intact = right[bonds[:, 0]] == right[bonds[:, 1]]
    state = _state(pos, radii, bonds, intact)
    state.initial_positions, state.wet_radii = wet_pos, radii
    two = br.two_frames(state, 1.0, 16.0, find=True)
    assert two["missed"] <= 2 and two["added"] == 0 and two["bonds"] == len(bonds)
    assert two["exact"] == pytest.approx(0.0, abs=1e-9)
    # With the centres found in each image: every bead found, and N within 3 % (the
    # found centres are off by a few tenths of a pixel, and every bead gets the mean
    # radius: the outline and the power diagram move by about a percent).
    assert two["lost"] == 0 and abs(two["found"]) < 0.03
