"""Beads, contacts and tracking (crackvision.beads, crackvision.tracking): hand-made
cases whose answer is known without the code, then rendered lattices."""

import numpy as np
import pytest

import dem
from crackvision.beads import (GAP_RISE, find_beads, gap_rise, image_noise, neighbour_pairs,
                               radius_from_contacts, read_contacts, refine_centres)
from crackvision.tracking import link, track


# --------------------------------------------------------------------------- tracking

def test_link_pairs_each_bead_with_its_nearest_and_leaves_far_ones():
    previous = np.array([[0.0, 0.0], [10.0, 0.0], [50.0, 50.0]])
    current = np.array([[10.5, 0.2], [0.4, -0.3], [90.0, 90.0]])
    assert link(previous, current, 2.0).tolist() == [1, 0, -1]


def test_link_gives_a_contested_bead_to_the_nearer_one():
    # Both earlier beads are within reach of the one found; the nearer keeps it.
    previous = np.array([[0.0, 0.0], [3.0, 0.0]])
    current = np.array([[2.0, 0.0]])
    assert link(previous, current, 5.0).tolist() == [-1, 0]


def test_link_breaks_an_exact_tie_by_index_and_skips_unknown_rows():
    previous = np.array([[np.nan, np.nan], [-1.0, 0.0], [1.0, 0.0]])
    current = np.array([[0.0, 0.0]])
    assert link(previous, current, 2.0).tolist() == [-1, 0, -1]
    with pytest.raises(ValueError, match="max_step"):
        link(previous, current, 0.0)


def test_track_follows_a_bead_through_a_missed_frame_within_its_memory():
    path = [np.array([[0.0, 0.0], [20.0, 0.0]]),
            np.array([[1.0, 0.0]]),                    # the second bead is missed here
            np.array([[2.0, 0.0], [21.0, 0.0]])]
    out = track(path, 1.5, memory=1)
    assert out[2].tolist() == [[2.0, 0.0], [21.0, 0.0]]
    assert np.isnan(out[1, 1]).all()
    lost = track(path, 1.5, memory=0)
    assert np.isnan(lost[2, 1]).all() and lost[2, 0].tolist() == [2.0, 0.0]


def test_track_does_not_follow_a_jump_larger_than_the_step():
    out = track([np.array([[0.0, 0.0]]), np.array([[5.0, 0.0]])], 2.0)
    assert np.isnan(out[1]).all()


# --------------------------------------------------------------------------- geometry

def test_neighbour_pairs_of_a_square_and_of_beads_in_a_line():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.1], [1.0, 1.1]])
    pairs = neighbour_pairs(square)
    # Four sides and one diagonal.
    assert len(pairs) == 5 and {(0, 1), (0, 2), (1, 3), (2, 3)} <= set(map(tuple, pairs))
    line = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    assert neighbour_pairs(line).tolist() == [[0, 1], [1, 2]]
    assert neighbour_pairs(line[:1]).shape == (0, 2)


def test_radius_from_contacts_is_half_the_median_contact_distance():
    centres = np.array([[0.0, 0.0], [10.0, 0.0], [30.0, 0.0]])
    pairs = np.array([[0, 1], [1, 2]])
    assert radius_from_contacts(centres, pairs, [True, False]) == 5.0
    assert np.isnan(radius_from_contacts(centres, pairs, [False, False]))


# --------------------------------------------------------------------------- rendered

def _lattice_image(px=10.0, *, spacing=1.9, shift_right=0.0, seed=0):
    """A lattice disk drawn by the time-lapse camera: its image, exact centres [px] and
    radii [px]; the beads right of x = 0 moved ``shift_right`` bead radii to the right."""
    p = dem.lattice_disk(6, delta_hat=0.1)
    pos = p.positions * (spacing / 1.9)
    pos[pos[:, 0] > 0.1, 0] += shift_right
    lapse = dem.render_time_lapse([dict(positions=pos, radii=p.radii)], px_per_wet_radius=px,
                                  seed=seed)
    return lapse.images[0], lapse.centres_px[0], lapse.radii_px[0], pos


@pytest.mark.parametrize("px", [8.0, 12.0])
def test_every_bead_of_a_lattice_is_found_near_its_centre(px):
    image, centres, radii, _ = _lattice_image(px, spacing=2.0)
    found, rings = find_beads(image, px)
    # Each found centre lies within a fifth of a radius of a bead, no bead is found
    # twice, at most one in a hundred is missed (a bead whose texture weakens its rim),
    # and the found ones are placed to a few hundredths of a radius.
    d = np.linalg.norm(found[:, None] - centres[None], axis=2)
    assert d.min(axis=1).max() < 0.2 * px
    assert len(np.unique(d.argmin(axis=1))) == len(found)
    hit = d.min(axis=0) < 0.2 * px
    assert hit.mean() >= 0.99
    assert np.sqrt(np.mean(d.min(axis=0)[hit] ** 2)) < 0.06 * px
    assert np.median(rings) == pytest.approx(px, rel=0.05)


def test_touching_beads_read_as_contacts_and_a_three_pixel_crack_as_gaps():
    px = 10.0
    image, centres, radii, pos = _lattice_image(px, spacing=2.0, shift_right=0.3)
    pairs = neighbour_pairs(centres)
    contact = read_contacts(image, centres, radii, pairs)
    gap = np.linalg.norm(centres[pairs[:, 1]] - centres[pairs[:, 0]], axis=1) - 2 * px
    across = (pos[pairs[:, 0], 0] > 0.1) != (pos[pairs[:, 1], 0] > 0.1)
    touching = (gap < 0.05 * px) & ~across
    assert touching.sum() > 300
    assert contact[touching].mean() >= 0.99     # touching (a rim pair may misread)
    # Across the cut, the pairs along the rows open by 3 px; the diagonal ones by half
    # that, which no image resolves.
    assert across[gap > 2.5].sum() >= 10
    assert not contact[across & (gap > 2.5)].any()


def test_the_radius_read_from_contacts_is_the_beads_in_a_touching_lattice():
    px = 12.0
    image, centres, _, _ = _lattice_image(px, spacing=2.0)
    found, rings = find_beads(image, px)
    pairs = neighbour_pairs(found)
    contact = read_contacts(image, found, float(np.median(rings)), pairs)
    assert radius_from_contacts(found, pairs, contact) == pytest.approx(px, rel=0.01)


def test_dark_polarity_finds_the_beads_of_an_inverted_image():
    image, centres, _, _ = _lattice_image(10.0, spacing=2.0)
    inverted = image.max() - image.astype(np.float32)
    found, _ = find_beads(inverted, 10.0, polarity="dark")
    d = np.linalg.norm(found[:, None] - centres[None], axis=2)
    assert (d.min(axis=0) < 2.0).mean() >= 0.99 and d.min(axis=1).max() < 2.0


def test_a_blank_image_has_no_beads_and_bad_input_is_refused():
    rng = np.random.default_rng(0)
    flat = 1000 + rng.normal(0, 30, (120, 120))
    assert len(find_beads(flat, 8.0)[0]) == 0
    with pytest.raises(ValueError, match="at least 2 px"):
        find_beads(flat, 1.0)
    with pytest.raises(ValueError, match="2D"):
        find_beads(np.zeros((4, 4, 4, 4)), 8.0)
    with pytest.raises(ValueError, match="polarity"):
        find_beads(flat, 8.0, polarity="grey")
    bad = flat.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        find_beads(bad, 8.0)


# ------------------------------------------------------- noise, hairline gaps, rim fit

def test_image_noise_reads_the_standard_deviation_of_white_noise_on_a_ramp():
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:200, 0:300]
    ramp = 1000 + 2.0 * x + 1.5 * y            # a plane: the mask cancels it exactly
    assert image_noise(ramp + rng.normal(0, 7.0, ramp.shape)) == pytest.approx(7.0, rel=0.05)
    assert image_noise(ramp) < 0.01
    with pytest.raises(ValueError, match="too small"):
        image_noise(np.zeros((2, 5)))


def _split_pairs(px, shift, **look):
    """A lattice split at x = 0 and opened by ``shift`` radii: its image, centres, pairs,
    which pairs touch (gap under 0.02 radii, same side) and which straddle the cut
    along the rows (gap at least 0.9 of the shift)."""
    p = dem.lattice_disk(6, delta_hat=0.1)
    pos = p.positions * (2.0 / 1.9)
    right = pos[:, 0] > 0.1
    pos[right, 0] += shift
    lapse = dem.render_time_lapse([dict(positions=pos, radii=p.radii)], px_per_wet_radius=px,
                                  seed=3, **look)
    centres, radii = lapse.centres_px[0], lapse.radii_px[0]
    pairs = neighbour_pairs(centres)
    gap = np.linalg.norm(centres[pairs[:, 1]] - centres[pairs[:, 0]], axis=1) - 2 * px
    across = right[pairs[:, 0]] != right[pairs[:, 1]]
    return lapse.images[0], centres, radii, pairs, (gap < 0.02 * px) & ~across, \
        across & (gap >= 0.9 * shift * px)


def test_a_one_pixel_gap_reads_open_by_the_light_between_the_rims():
    # 8 px radii, the cut opened by 0.15 radii (1.2 px): too little light passes through
    # the blur for the level test, but a bright line shows between the two rims.
    image, centres, radii, pairs, touching, opened = _split_pairs(8.0, 0.15)
    assert opened.sum() >= 10 and touching.sum() > 300
    rise = gap_rise(image, centres, radii, pairs)
    assert np.median(rise[opened]) > 2 * GAP_RISE
    assert np.percentile(rise[touching], 99) < GAP_RISE
    level_only = read_contacts(image, centres, radii, pairs, rise=None)
    both = read_contacts(image, centres, radii, pairs)
    assert level_only[opened].mean() > 0.5     # the level test alone takes most for contacts
    assert not both[opened].any()
    assert both[touching].mean() >= 0.99


def test_noise_alone_does_not_open_touching_pairs():
    # 200 photons: the gap-rise threshold follows the noise (twice it), so the touching
    # pairs still read as contacts, and a wide gap still reads open.
    image, centres, radii, pairs, touching, opened = _split_pairs(8.0, 0.4, photons=200.0)
    contact = read_contacts(image, centres, radii, pairs)
    level_only = read_contacts(image, centres, radii, pairs, rise=None)
    assert contact[touching].mean() >= 0.97
    assert contact[touching].mean() >= level_only[touching].mean() - 0.01
    assert not contact[opened].any()


def test_refined_centres_are_not_pulled_towards_the_contacts_on_a_crack_face():
    # The faces of a 3-px crack: the template's centres lean away from the crack (towards
    # the contacts), the rim fit's do not, and it places the typical bead closer.
    px = 8.0
    image, centres, radii, pairs, _, opened = _split_pairs(px, 0.4)
    found, rings = find_beads(image, px)
    refined, rim = refine_centres(image, found, rings)
    d = np.linalg.norm(found[:, None] - centres[None], axis=2)
    bead = d.min(axis=1) < 0.5 * px          # the found centres that are beads
    found, refined, rim = found[bead], refined[bead], rim[bead]
    nearest = d[bead].argmin(axis=1)
    truth = centres[nearest]
    face = np.isin(nearest, pairs[opened].ravel())
    # +x is away from the crack for the right face, -x for the left.
    away = np.where(truth[:, 0] > centres[:, 0].mean(), 1.0, -1.0)
    lean_found = ((found - truth)[:, 0] * away)[face]
    lean_refined = ((refined - truth)[:, 0] * away)[face]
    assert face.sum() >= 20
    assert np.median(lean_found) > 0.2 and abs(np.median(lean_refined)) < 0.1
    # Where the crack meets the outline a few beads are fitted worse (a ray into the
    # bright outside and one into the crack disagree): at most one face bead in six.
    assert np.mean(np.abs(lean_refined) > 1.0) <= 1 / 6
    err = lambda c: np.median(np.linalg.norm(c - truth, axis=1))  # noqa: E731
    assert err(refined) < 0.8 * err(found)           # the typical bead, not the few
    # The rim's darkest line: inside the edge, near where the renderer darkens it (0.93).
    assert 0.8 * px < np.median(rim) < 0.95 * px


def test_refine_centres_keeps_what_it_cannot_fit():
    image, centres, radii, _, _, _ = _split_pairs(8.0, 0.0)
    # No beads; and a bead hemmed in all round (six neighbours at 60 degrees block
    # 40 degrees each: 240 of 360 clear, so it is fitted) against one whose neighbours
    # were moved onto every side (nothing clear): kept where it was.
    empty, rim = refine_centres(image, np.zeros((0, 2)), 8.0)
    assert empty.shape == (0, 2) and rim.shape == (0,)
    ring = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 24,
                                                                  endpoint=False)])
    crowd = np.vstack([[100.0, 100.0], 100.0 + 16.0 * ring])
    out, _ = refine_centres(np.zeros((200, 200)), crowd, 8.0)
    assert out[0].tolist() == [100.0, 100.0]


def _missed_and_extra(image, truth, px):
    """Beads of ``truth`` with no centre found within half a radius, and centres found
    with no bead of ``truth`` there."""
    found, _ = find_beads(image, px)
    d = np.linalg.norm(found[:, None] - truth[None], axis=2)
    return int((d.min(axis=0) > 0.5 * px).sum()), int((d.min(axis=1) > 0.5 * px).sum())


def test_small_beads_beside_pores_in_a_wet_random_packing_are_found(monkeypatch):
    # A wet random packing (the loop panel's fig1d-H8-dis, 584 beads at 10 px radii):
    # some small beads beside pores correlate with the ring under MIN_SCORE, because the
    # pore's light dilutes the correlation. Where a whole bead has room they are taken at
    # a lower score; without that rule the finder misses several.
    import crackvision.beads as cb
    from dem.drying import build_packing

    params = dem.Params(phi=2.0, delta_hat=1 / 34, friction=0.0025, disk_radius=13, seed=1,
                        disordered=True)
    p = build_packing(params)
    px = 8 * 2 ** (1 / 3)
    lapse = dem.render_time_lapse([dict(positions=p.positions, radii=p.radii)],
                                  px_per_wet_radius=px)
    truth = lapse.centres_px[0]

    missed, extra = _missed_and_extra(lapse.images[0], truth, px)
    assert missed <= 2 and extra <= 2
    monkeypatch.setattr(cb, "ROOM_SCORE_SHARE", 1.0)
    assert _missed_and_extra(lapse.images[0], truth, px)[0] >= missed + 5


def test_every_bead_of_a_wet_lattice_at_20_px_is_found():
    # 931 beads at 20 px radii (the loop set ord-e, wet, at 16 px per dried radius). A
    # weak ring at the outline once shifted the beads' level that the bead-like check
    # compares with, and 8 real beads were rejected.
    from dem.drying import build_packing

    p = build_packing(dem.Params(phi=2.0, delta_hat=1 / 34, friction=0.0025,
                                 disk_radius=16))
    px = 16 * 2 ** (1 / 3)
    lapse = dem.render_time_lapse([dict(positions=p.positions, radii=p.radii)],
                                  px_per_wet_radius=px)
    missed, extra = _missed_and_extra(lapse.images[0], lapse.centres_px[0], px)
    assert missed <= 1 and extra <= 1


def test_weak_beads_of_a_compressed_wet_packing_are_found_at_its_own_spacing(monkeypatch):
    # The paper's Fig. 1e class (delta_hat 21/59) prepared as a random packing: its wet
    # beads overlap to 1.5-1.6 radii apart, their rims are cut and some ring under
    # MIN_SCORE. ROOM (1.7 radii) leaves no room anywhere in such a packing; room measured
    # against the strong beads' own spacing finds them, and takes no false peak.
    import crackvision.beads as cb
    from dem.drying import build_packing

    px = 8 * 8.5 ** (1 / 3)
    counts, default = {}, cb.ROOM_OF_SPACING
    for share in (default, np.inf):   # np.inf: room is ROOM alone
        monkeypatch.setattr(cb, "ROOM_OF_SPACING", share)
        missed = extra = 0
        for seed in (2, 3):
            p = build_packing(dem.Params(phi=8.5, delta_hat=21 / 59, friction=0.0025,
                                         disk_radius=13, seed=seed, disordered=True))
            lapse = dem.render_time_lapse([dict(positions=p.positions, radii=p.radii)],
                                          px_per_wet_radius=px)
            m, e = _missed_and_extra(lapse.images[0], lapse.centres_px[0], px)
            missed, extra = missed + m, extra + e
        counts[share] = missed, extra
    (missed, extra), (missed_fixed, extra_fixed) = counts[default], counts[np.inf]
    assert missed <= 2 and missed_fixed >= missed + 5
    assert extra <= extra_fixed


@pytest.mark.parametrize("spacing", [1.9, 2.0])
def test_room_at_the_packings_spacing_changes_nothing_where_beads_sit_apart(monkeypatch,
                                                                              spacing):
    # Beads 1.9 radii apart or more: 0.9 of their spacing is at least ROOM, so the room
    # is ROOM and the finder finds exactly what it found before the spacing rule.
    import crackvision.beads as cb

    image, _, _, _ = _lattice_image(8.0, spacing=spacing)
    now = find_beads(image, 8.0)
    monkeypatch.setattr(cb, "ROOM_OF_SPACING", np.inf)
    before = find_beads(image, 8.0)
    np.testing.assert_array_equal(now[0], before[0])
    np.testing.assert_array_equal(now[1], before[1])
