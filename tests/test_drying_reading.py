"""Time lapses of drying packings: recorded (dem.FrameRecorder), drawn by one camera
(dem.render_time_lapse) and read back through the beads (compare.drying_reading), on
hand-made lattice states whose crack network is known without the code."""

import numpy as np
import pytest

import dem
from compare.drying_reading import read_drying
from dem.crack_size import crack_network, crack_size
from dem.result import cluster_labels


def _lattice(radius=6.0):
    p = dem.lattice_disk(radius, delta_hat=0.1)
    return p.positions.copy(), p.radii.copy(), np.asarray(p.bonds)


def _drying(split=0.0, frames=12, rho=0.8, radius=6.0):
    """A lattice disk drying to radius ``rho``: it contracts about its centre, and over
    the last third of the frames its right half (x > 0) slides ``split`` dried radii to
    the right. Returns the frames and the exact dried state."""
    pos0, radii0, bonds = _lattice(radius)
    right = pos0[:, 0] > 0.1
    out = []
    for k in range(frames):
        t = k / (frames - 1)
        r = 1.0 - (1.0 - rho) * t
        pos = pos0 * r
        slide = np.clip((t - 2 / 3) * 3, 0, 1) * split * rho
        pos[right, 0] += slide
        out.append(dict(step=k, positions=pos, radii=radii0 * r))
    across = right[bonds[:, 0]] != right[bonds[:, 1]]
    intact = ~across if split > 0 else np.ones(len(bonds), bool)
    return out, dict(positions=out[-1]["positions"], radii=out[-1]["radii"], bonds=bonds,
                     intact=intact)


def _truth(state):
    labels = cluster_labels(len(state["positions"]), state["bonds"], state["intact"])
    geo = crack_network(state["positions"], state["radii"], labels, state["bonds"],
                        state["intact"])
    return crack_size(geo, state["radii"])["N_cells"], int(labels.max() + 1)


# --------------------------------------------------------------------------- recording

def test_the_recorder_keeps_the_wet_frame_every_kth_and_the_last():
    rec = dem.FrameRecorder(every=4)
    result = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.02, disk_radius=3),
                          observer=rec)
    frames = rec.finish()
    steps = [f["step"] for f in frames]
    last = result.stats["increments"]
    assert steps[0] == 0 and steps[-1] == last
    assert all(s % 4 == 0 for s in steps[:-1]) and len(steps) == last // 4 + 1 + (last % 4 > 0)
    assert np.array_equal(frames[-1]["positions"], result.positions)
    assert np.array_equal(frames[0]["positions"], result.initial_positions)
    with pytest.raises(ValueError, match="every"):
        dem.FrameRecorder(every=0)


def test_one_camera_draws_every_frame_at_the_same_scale():
    frames, _ = _drying(frames=3)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0, wet_radius_um=30.0)
    assert lapse.images.shape[0] == 3 and lapse.pixel_um == 3.0
    # The packing contracts about its centre, which stays where it was drawn; the radii
    # in pixels are the state's times the wet frame's scale.
    assert np.allclose(lapse.centres_px[:, :, :].mean(axis=1), lapse.centres_px[0].mean(axis=0))
    assert np.allclose(lapse.radii_px[-1], 10.0 * frames[-1]["radii"])
    # Each frame has its own noise.
    still = dem.render_time_lapse([frames[0], frames[0]], px_per_wet_radius=10.0)
    assert not np.array_equal(still.images[0], still.images[1])
    assert np.array_equal(still.centres_px[0], still.centres_px[1])


def test_the_time_lapse_renderer_refuses_bad_frames():
    frames, _ = _drying(frames=2)
    with pytest.raises(ValueError, match="at least one"):
        dem.render_time_lapse([])
    with pytest.raises(ValueError, match="same beads"):
        dem.render_time_lapse([frames[0], dict(positions=frames[1]["positions"][:-1],
                                               radii=frames[1]["radii"][:-1])])
    with pytest.raises(TypeError, match="unknown"):
        dem.render_time_lapse(frames, exposure=3)
    with pytest.raises(ValueError, match="px_per_wet_radius"):
        dem.render_time_lapse(frames, px_per_wet_radius=-1)


# --------------------------------------------------------------------------- reading

def test_an_uncracked_packing_reads_its_outline_only():
    frames, state = _drying(split=0.0)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    reading = read_drying(lapse.images, 10.0)
    n_true, clusters = _truth(state)
    assert clusters == 1 and reading.n_clusters == 1
    assert reading.beads == len(state["positions"]) and reading.beads_lost == 0
    assert reading.bonds >= 0.99 * len(state["bonds"])
    assert reading.bonds_intact >= 0.99 * reading.bonds
    assert reading.N == pytest.approx(n_true, rel=0.02)
    # The outline alone: N_cells = 2 sqrt(3) M A / (L/2)^2 of a disk-like outline.
    assert reading.interior_crack_length_px < 0.02 * reading.boundary_length_px


def test_a_packing_split_in_two_reads_the_crack_between_the_halves():
    # A slide of one radius opens the pairs along the rows by a radius (8 px) and the
    # diagonal ones by half that.
    frames, state = _drying(split=1.0)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    reading = read_drying(lapse.images, 10.0, pixel_um=2.0)
    n_true, clusters = _truth(state)
    assert clusters == 2 and reading.n_clusters == 2
    assert reading.N == pytest.approx(n_true, rel=0.03)
    # The tracker followed every bead, and the bonds across the cut read broken.
    assert reading.beads_lost == 0
    right = state["positions"][:, 0] > 0.1
    assert reading.bonds - reading.bonds_intact >= 0.95 * np.sum(
        right[state["bonds"][:, 0]] != right[state["bonds"][:, 1]])
    s = reading.summary()
    assert s["crack_length_um"] == pytest.approx(2.0 * reading.crack_length_px)
    assert s["frames"] == len(frames)


def test_bonds_opened_by_a_pixel_read_broken_and_no_others():
    # A slide of 0.25 dried radii opens the pairs along the rows by 0.15 radii (1.2 px at
    # 8 px radii): too little light passes through the blur for the level test alone,
    # which reads them as contacts; the bright line between the rims reads them open.
    # The diagonal pairs across the cut stay within 0.1 radii (closed to any image).
    frames, state = _drying(split=0.25)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    pos, radii, bonds = state["positions"], state["radii"], state["bonds"]
    gap = np.linalg.norm(pos[bonds[:, 1]] - pos[bonds[:, 0]], axis=1) - radii[bonds].sum(axis=1)
    opened = gap > 0.1 * radii.mean()
    new = read_drying(lapse.images, 10.0)
    old = read_drying(lapse.images, 10.0, contact_rise=None, refine=False)
    assert opened.sum() >= 8 and opened.sum() == (~state["intact"] & opened).sum()
    # Most of them (a pair at the outline, beside the bright outside, may read closed).
    assert new.bonds - new.bonds_intact >= 0.7 * opened.sum()
    assert new.bonds - new.bonds_intact <= (~state["intact"]).sum()
    assert old.bonds - old.bonds_intact <= 0.3 * opened.sum()
    with pytest.raises(ValueError, match="contact_rise"):
        read_drying(lapse.images, 10.0, contact_rise=-0.1)


def test_a_bead_lost_on_the_way_is_found_where_its_contacts_took_it():
    from compare.drying_reading import RECOVER_CLEAR, RECOVER_REACH, _recover

    # Three frames of four beads of radius 7.5 px in a row, all sliding +5 px a frame;
    # bead 1 jumps out of the tracker's reach after the wet frame. Its bonded neighbours
    # (0 and 2) moved +10 px since, so it is sought at 15 + 10 px: the dried frame's
    # free bead there.
    nan, radius = np.nan, 7.5
    positions = np.array([[[0.0, 0], [15, 0], [30, 0], [45, 0]],
                          [[5, 0], [nan, nan], [35, 0], [50, 0]],
                          [[10, 0], [nan, nan], [40, 0], [55, 0]]])
    dried = np.array([[10.0, 0], [25.6, 0.3], [40, 0], [55, 0], [90, 0]])
    bonds = np.array([[0, 1], [1, 2], [2, 3]])
    out = positions.copy()
    _recover(out, dried, bonds, radius)
    assert out[-1, 1].tolist() == [25.6, 0.3]
    assert np.array_equal(out[:-1], positions[:-1], equal_nan=True)
    # Nothing free near the prediction (or no bonded neighbour followed): still lost.
    far = positions.copy()
    _recover(far, np.delete(dried, 1, axis=0), bonds, radius)
    assert np.isnan(far[-1, 1]).all()
    alone = positions.copy()
    _recover(alone, dried, np.array([[2, 3]]), radius)
    assert np.isnan(alone[-1, 1]).all()
    # A free bead just inside the reach (beads lost at a crack's opening are predicted
    # up to a radius off) is taken; one just outside is not.
    for offset, taken in ((0.95 * RECOVER_REACH, True), (1.05 * RECOVER_REACH, False)):
        moved = positions.copy()
        _recover(moved, np.array([[10.0, 0], [25, offset * radius], [40, 0], [55, 0]]),
                 bonds, radius)
        assert np.isfinite(moved[-1, 1]).all() == taken
    # A free peak nearer a followed bead than RECOVER_CLEAR radii is the template's
    # false peak between two beads, never a bead, however near the prediction.
    peak = 40 - 0.9 * RECOVER_CLEAR * radius
    assert abs(peak - 25) < RECOVER_REACH * radius
    false = positions.copy()
    _recover(false, np.array([[10.0, 0], [peak, 0], [40, 0], [55, 0]]), bonds, radius)
    assert np.isnan(false[-1, 1]).all()


def test_a_lost_bead_no_finder_saw_is_sought_again_near_its_prediction():
    from compare.drying_reading import _recover

    nan, radius = np.nan, 7.5
    positions = np.array([[[0.0, 0], [15, 0], [30, 0]],
                          [[10, 0], [nan, nan], [40, 0]]])
    bonds = np.array([[0, 1], [1, 2]])
    asked = []

    def search(guesses):
        asked.append(np.array(guesses))
        return np.array([[25.0 + 0.4 * radius, 0], [80, 0]])

    out = positions.copy()
    _recover(out, np.array([[10.0, 0], [40, 0]]), bonds, radius, search)
    assert len(asked) == 1 and np.allclose(asked[0], [[25.0, 0]])
    assert out[-1, 1].tolist() == [25.0 + 0.4 * radius, 0]
    # What the search finds is taken within half a radius only.
    far = positions.copy()
    _recover(far, np.array([[10.0, 0], [40, 0]]), bonds, radius,
             lambda g: np.array([[25.0 + 0.6 * radius, 0]]))
    assert np.isnan(far[-1, 1]).all()
    # What the search finds must be clear of the beads placed just before it too: two
    # lost beads in a row, the first placed at 25.5 px; the search's ring at 37 px, 1.5
    # radii from it, is not a bead.
    pair = np.array([[[0.0, 0], [15, 0], [30, 0], [45, 0]],
                     [[10, 0], [nan, nan], [nan, nan], [55, 0]]])
    _recover(pair, np.array([[10.0, 0], [25.5, 0], [55, 0]]), np.array([[0, 1], [1, 2], [2, 3]]),
             radius, lambda g: np.array([[37.0, 0]]))
    assert pair[-1, 1].tolist() == [25.5, 0] and np.isnan(pair[-1, 2]).all()
    # Nothing lost: the search is never run.
    whole = positions.copy()
    whole[1, 1] = [25, 0]
    _recover(whole, np.array([[10.0, 0], [25, 0], [40, 0]]), bonds, radius,
             lambda g: pytest.fail("searched with nothing lost"))


def test_bonds_given_from_elsewhere_replace_the_wet_frames_contacts():
    frames, state = _drying(split=1.0)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    bonds, centres = state["bonds"], lapse.centres_px[0]
    read = read_drying(lapse.images, 10.0)
    given = read_drying(lapse.images, 10.0, wet_bonds=(centres, bonds))
    # Every bead found: the given bonds are the lattice's own, renumbered to the beads
    # found (the same pairs of positions), and the halves read as from the image.
    assert given.bonds == len(bonds) and given.n_clusters == 2
    found = given.positions[0]
    got = {tuple(sorted(map(tuple, np.round(found[p], 6).tolist()))) for p in given.bond_pairs}
    near = np.argmin(np.linalg.norm(centres[:, None] - found[None], axis=2), axis=1)
    want = {tuple(sorted(map(tuple, np.round(found[near[p]], 6).tolist()))) for p in bonds}
    assert got == want
    assert given.N == pytest.approx(read.N, rel=0.02)
    # The same beads listed in another order give the same bonds.
    order = np.random.default_rng(0).permutation(len(centres))
    where = np.argsort(order)
    shuffled = read_drying(lapse.images, 10.0, wet_bonds=(centres[order], where[bonds]))
    assert np.array_equal(shuffled.bond_pairs, given.bond_pairs)
    # A bond listed twice, once each way round, is one bond.
    twice = read_drying(lapse.images, 10.0,
                        wet_bonds=(centres, np.vstack([bonds, bonds[:5, ::-1]])))
    assert np.array_equal(twice.bond_pairs, given.bond_pairs)
    # Pairs across the cut that never held a bridge: they are no bonds, the halves are
    # still two clusters with the crack between them, and the intact bonds are the same.
    right = state["positions"][:, 0] > 0.1
    across = right[bonds[:, 0]] != right[bonds[:, 1]]
    never = read_drying(lapse.images, 10.0, wet_bonds=(centres, bonds[~across]))
    assert never.bonds == (~across).sum() and never.bonds_intact == given.bonds_intact
    assert never.n_clusters == 2 and never.N == pytest.approx(given.N, rel=1e-9)
    # A bead of the list that is nowhere in the image drops its bonds.
    away = np.vstack([centres, [[-500.0, -500.0]]])
    extra = np.vstack([bonds, [[0, len(centres)]]])
    assert read_drying(lapse.images, 10.0, wet_bonds=(away, extra)).bonds == len(bonds)
    with pytest.raises(ValueError, match="wet_bonds"):
        read_drying(lapse.images, 10.0, wet_bonds=(centres[:, :1], bonds))
    with pytest.raises(ValueError, match="wet_bonds"):
        read_drying(lapse.images, 10.0, wet_bonds=(centres, bonds + len(centres)))

def test_a_mirrored_time_lapse_reads_the_same():
    frames, _ = _drying(split=1.0)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    straight = read_drying(lapse.images, 10.0)
    mirrored = read_drying(lapse.images[:, :, ::-1], 10.0)
    assert mirrored.n_clusters == straight.n_clusters
    assert mirrored.N == pytest.approx(straight.N, rel=0.01)


def test_a_seven_bead_packing_reads_its_truth_and_two_beads_are_refused():
    p = dem.lattice_disk(1.0, delta_hat=0.1)
    frames = [dict(positions=p.positions * r, radii=p.radii * r, bonds=p.bonds,
                   intact=np.ones(len(p.bonds), bool)) for r in np.linspace(1.0, 0.8, 5)]
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    reading = read_drying(lapse.images, 10.0)
    assert reading.beads == 7 and reading.n_clusters == 1 and np.isfinite(reading.N_err)
    assert reading.N == pytest.approx(lapse.truth["N_cells"], rel=0.01)
    pair = [dict(positions=f["positions"][:2], radii=f["radii"][:2]) for f in frames]
    two = dem.render_time_lapse(pair, px_per_wet_radius=10.0)
    with pytest.raises(ValueError, match="found 2 beads"):
        read_drying(two.images, 10.0)


def test_too_few_frames_or_beads_are_refused():
    frames, _ = _drying(frames=2)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    with pytest.raises(ValueError, match="at least two frames"):
        read_drying(lapse.images[:1], 10.0)
    with pytest.raises(ValueError, match="differ in size"):
        read_drying([lapse.images[0], lapse.images[1][:-3]], 10.0)
    blank = np.full((2, 80, 80), 1000.0)
    with pytest.raises(ValueError, match="beads in the wet frame"):
        read_drying(blank, 10.0)
    with pytest.raises(ValueError, match="pixel size"):
        read_drying(lapse.images, 10.0, pixel_um=0)
    with pytest.raises(ValueError, match="contact_ratio"):
        read_drying(lapse.images, 10.0, contact_ratio=0.05)


# --------------------------------------------------------------------------- command line

def test_simulate_writes_a_time_lapse_that_beads_reads_back(tmp_path):
    import json

    from _cli_helpers import run_cli

    lapse = tmp_path / "lapse.tif"
    done = run_cli("simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.02",
                   "--disk-radius", "5", "--time-lapse", lapse, "--time-lapse-every", "10",
                   "--time-lapse-px", "8", "--json")
    assert done.returncode == 0, done.stderr
    truth = json.loads((tmp_path / "lapse.truth.json").read_text())
    wet_px = 8 * 2 ** (1 / 3)
    assert truth["pixel_size_um"] == pytest.approx(35 / wet_px)
    read = run_cli("beads", lapse, "--bead-radius", 35, "--json", "--out", tmp_path / "res")
    assert read.returncode == 0, read.stderr
    s = json.loads(read.stdout)
    assert s["frames"] == len(truth["steps"]) and s["beads"] >= truth["M"] - 1
    assert s["N"] == pytest.approx(truth["N_cells"], rel=0.1)
    # The reading's options reach read_drying: session 24's reading, from the command
    # line and from Python, on the same stack.
    import tifffile

    old = run_cli("beads", lapse, "--bead-radius", 35, "--json", "--no-gap-rise",
                  "--no-rim-fit")
    assert old.returncode == 0, old.stderr
    direct = read_drying(tifffile.imread(lapse), 35 / truth["pixel_size_um"],
                         contact_rise=None, refine=False)
    assert json.loads(old.stdout)["N"] == pytest.approx(direct.N, rel=1e-9)
    assert s["crack_length_um"] == pytest.approx(truth["crack_length_um"], rel=0.05)
    assert (tmp_path / "res" / "lapse_beads.png").stat().st_size > 0
    assert json.loads((tmp_path / "res" / "lapse_beads.json").read_text())["N"] == s["N"]


def test_beads_refuses_a_missing_stack_and_a_radius_without_a_scale(tmp_path):
    import tifffile

    from _cli_helpers import run_cli

    missing = run_cli("beads", tmp_path / "none.tif", "--bead-radius-px", 8)
    assert missing.returncode == 2 and "no such stack file" in missing.stderr
    bare = tmp_path / "bare.tif"
    tifffile.imwrite(bare, np.zeros((2, 40, 40), np.uint16))
    no_scale = run_cli("beads", bare, "--bead-radius", 30)
    assert no_scale.returncode == 2 and "no pixel size" in no_scale.stderr
    assert len(no_scale.stderr.strip().splitlines()) == 1
    blank = run_cli("beads", bare, "--bead-radius-px", 8)
    assert blank.returncode == 2 and "beads in the wet frame" in blank.stderr
    for bad in (("--gap-rise", "-0.1"), ("--gap-rise", "0.1", "--no-gap-rise")):
        refused = run_cli("beads", bare, "--bead-radius-px", 8, *bad)
        assert refused.returncode == 2 and "gap-rise" in refused.stderr


def test_the_same_frames_and_seed_give_the_same_stack_and_reading_bit_for_bit():
    frames, _ = _drying(split=1.0, frames=6)
    a = dem.render_time_lapse(frames, px_per_wet_radius=10.0, seed=3)
    b = dem.render_time_lapse(frames, px_per_wet_radius=10.0, seed=3)
    assert np.array_equal(a.images, b.images)
    ra, rb = read_drying(a.images, 10.0), read_drying(b.images, 10.0)
    assert ra.summary() == rb.summary()
    assert np.array_equal(ra.positions, rb.positions, equal_nan=True)


def test_tracking_on_shrunk_frames_reads_what_full_size_frames_read():
    # At 20 px per wet radius the frames between the first and the last are searched
    # at half size; the dried frame is read again at full size.
    frames, state = _drying(split=1.0, frames=8)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=20.0)
    coarse = read_drying(lapse.images, 20.0)
    full = read_drying(lapse.images, 20.0, track_px=None)
    assert coarse.beads == full.beads == len(state["positions"])
    assert coarse.n_clusters == full.n_clusters == 2
    assert coarse.N == pytest.approx(full.N, rel=0.01)
    assert np.abs(coarse.positions[-1] - full.positions[-1]).max() < 0.5
    assert np.abs(coarse.positions[1] - full.positions[1]).max() < 2.0


def test_frames_too_far_apart_lose_beads_and_say_so():
    # Wet and dried frames alone: the rim beads move over two radii between them.
    frames, _ = _drying(split=0.0, frames=12)
    lapse = dem.render_time_lapse([frames[0], frames[-1]], px_per_wet_radius=10.0)
    jumped = read_drying(lapse.images, 10.0)
    assert jumped.beads_lost > 0.05 * (jumped.beads + jumped.beads_lost)
    assert len(jumped.warnings) == 1 and "take frames more often" in jumped.warnings[0]
    assert jumped.summary()["warnings"] == list(jumped.warnings)
    often = read_drying(dem.render_time_lapse(frames, px_per_wet_radius=10.0).images, 10.0)
    assert often.warnings == ()


def test_beads_sets_aside_an_image_editor_s_72_dpi_tags(tmp_path):
    import tifffile

    from _cli_helpers import run_cli

    frames, _ = _drying(frames=4)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=10.0)
    path = tmp_path / "edited.tif"
    tifffile.imwrite(path, lapse.images, resolution=(72, 72), resolutionunit="INCH",
                     photometric="minisblack", metadata={"axes": "TYX"})
    refused = run_cli("beads", path, "--bead-radius", 35)
    assert refused.returncode == 2 and "no pixel size" in refused.stderr
    assert "72 dpi" in refused.stderr
    trusted = run_cli("beads", path, "--bead-radius-px", 10, "--json",
                      "--trust-resolution-tags")
    assert trusted.returncode == 0, trusted.stderr
    import json

    assert json.loads(trusted.stdout)["pixel_size_um"] == pytest.approx(25400 / 72)
