"""dem.render images: determinism, the kernel against its reference, the look, files and CLI."""

import json
import math

import numpy as np
import pytest
import tifffile

import dem
from compare.cli import main
from dem._render_kernels import (expose, expose_reference, nearest_bead_map,
                                 nearest_bead_map_reference, shade, shade_reference)
from dem.rendering import labels_path, render, truth_path


def split_state(radius=6, gap=0.4):
    p = dem.lattice_disk(radius, delta_hat=0.05)
    pos = p.positions * (1.2 / 1.95)
    up = pos[:, 0] > 0.3
    pos[up, 0] += gap
    i, j = p.bonds.T
    return dict(positions=pos, radii=np.full(len(pos), 0.6), bonds=p.bonds,
                intact=up[i] == up[j])


def test_same_seed_same_image_other_seed_other_noise():
    a = render(split_state(), px_per_radius=6, bead_radius_um=20, seed=3)
    b = render(split_state(), px_per_radius=6, bead_radius_um=20, seed=3)
    c = render(split_state(), px_per_radius=6, bead_radius_um=20, seed=4)
    assert a.image.dtype == np.uint16 and a.image.ndim == 2
    np.testing.assert_array_equal(a.image, b.image)
    assert a.truth == b.truth
    assert np.any(a.image != c.image)
    assert a.truth["crack_length_um"] == c.truth["crack_length_um"]  # truth is noise-free


def test_kernel_matches_numpy_reference():
    rng = np.random.default_rng(0)
    cx, cy = rng.uniform(-3, 40, 12), rng.uniform(-3, 30, 12)
    rad = rng.uniform(1.5, 6.0, 12)
    shape = (31, 41)
    s = np.full(shape, np.float32(10.0), np.float32)
    idx = np.full(shape, -1, np.int32)
    nearest_bead_map(cx, cy, rad, 1.0, s, idx)
    s_ref, idx_ref = nearest_bead_map_reference(cx, cy, rad, 1.0, shape)
    np.testing.assert_array_equal(idx, idx_ref)
    hit = idx >= 0
    np.testing.assert_allclose(s[hit], s_ref[hit], rtol=1e-6)


def test_shade_and_expose_match_numpy_references():
    rng = np.random.default_rng(1)
    shape = (23, 37)
    cx, cy, rad = rng.uniform(0, 37, 9), rng.uniform(0, 23, 9), rng.uniform(2, 6, 9)
    s = np.full(shape, np.float32(10.0), np.float32)
    idx = np.full(shape, -1, np.int32)
    nearest_bead_map(cx, cy, rad, 1.0, s, idx)
    gain = rng.uniform(0.9, 1.1, 9).astype(np.float32)
    tex = rng.standard_normal(shape).astype(np.float32)
    args = (s, idx, rad.astype(np.float32), gain, tex, 0.1, 0.6, 0.15, 0.4, 0.13, 1.0)
    out = np.empty(shape, np.float32)
    shade(*args, out)
    np.testing.assert_allclose(out, shade_reference(*args), rtol=1e-5, atol=1e-6)
    noise = rng.standard_normal(shape).astype(np.float32)
    cam = (out, noise, 0.002, -0.001, 1e-4, 2000.0, 5.0, 20.0, 100.0)
    img = np.empty(shape, np.uint16)
    expose(*cam, img)
    assert np.abs(img.astype(int) - expose_reference(*cam).astype(int)).max() <= 1  # rounding


def test_beads_dark_background_bright_and_labels_cover_beads():
    r = render(split_state(), px_per_radius=8, bead_radius_um=20, labels=True, photons=1e5,
               gradient=0, vignetting=0)
    img = r.image.astype(float)
    lab = r.labels
    assert lab.shape == img.shape and lab.dtype == np.int32
    assert set(np.unique(lab)) == {0, 1, 2}
    outside = img[lab == 0]
    beads = img[lab > 0]
    assert np.median(outside) > 1.4 * np.median(beads)
    # Drawn bead area matches sum(pi r^2) within the slight overlaps of the dried beads.
    expected = np.sum(np.pi * (8.0 * np.ones(len(split_state()["radii"]))) ** 2)
    assert (lab > 0).sum() == pytest.approx(expected, rel=0.03)


def test_noise_falls_with_photons():
    lo = render(split_state(), px_per_radius=6, bead_radius_um=20, photons=300)
    hi = render(split_state(), px_per_radius=6, bead_radius_um=20, photons=30000)
    corner_lo = lo.image[:8, :8].astype(float)
    corner_hi = hi.image[:8, :8].astype(float)
    assert corner_lo.std() > 4 * corner_hi.std()


def test_fixed_shape_and_too_small_shape():
    r = render(split_state(), px_per_radius=4, bead_radius_um=20, shape=(300, 400))
    assert r.image.shape == (300, 400)
    with pytest.raises(ValueError, match="does not fit"):
        render(split_state(), px_per_radius=4, bead_radius_um=20, shape=(20, 20))


@pytest.mark.parametrize("kwargs, match", [
    (dict(px_per_radius=0, bead_radius_um=1), "px_per_radius"),
    (dict(px_per_radius=4), "exactly one"),
    (dict(px_per_radius=4, bead_radius_um=1, wet_radius_um=2), "exactly one"),
    (dict(px_per_radius=4, bead_radius_um=1, photons=-1), "photons"),
    (dict(px_per_radius=4, bead_radius_um=1, vignetting=1.5), "below 1"),
])
def test_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        render(split_state(), **kwargs)


def test_bad_states():
    good = split_state()
    with pytest.raises(ValueError, match="lacks"):
        render({k: v for k, v in good.items() if k != "intact"}, px_per_radius=4, bead_radius_um=1)
    with pytest.raises(ValueError, match="radii"):
        render({**good, "radii": -good["radii"]}, px_per_radius=4, bead_radius_um=1)
    with pytest.raises(FileNotFoundError):
        render("/nonexistent/state.npz", px_per_radius=4, bead_radius_um=1)


def test_tiff_metadata_and_truth_round_trip(tmp_path):
    r = render(split_state(), px_per_radius=5, bead_radius_um=12.5, labels=True)
    path = r.save(tmp_path / "img.tif")
    with tifffile.TiffFile(path) as tif:
        page = tif.pages[0]
        np.testing.assert_array_equal(page.asarray(), r.image)
        num, den = page.tags["XResolution"].value
        assert page.tags["ResolutionUnit"].value == 3  # centimetre
        assert 1e4 * den / num == pytest.approx(2.5, rel=1e-6)
        assert 'PhysicalSizeX="2.5"' in tif.ome_metadata
    truth = json.loads(truth_path(path).read_text())
    assert truth_path(path).name == "img.truth.json"
    assert truth["pixel_size_um"] == pytest.approx(2.5)
    for key in ("bead_radius_um", "packing_radius_um", "crack_length_um",
                "interior_crack_length_um", "boundary_length_um", "n_clusters", "u", "N_u"):
        assert key in truth
    np.testing.assert_array_equal(tifffile.imread(labels_path(path)), r.labels)
    # Written twice, byte-identical (no random UUIDs or time stamps in the file).
    again = r.save(tmp_path / "img2.tif")
    assert path.read_bytes() == again.read_bytes()


def test_crackvision_reads_the_pixel_size(tmp_path):
    from crackvision import io

    r = render(split_state(), px_per_radius=5, bead_radius_um=12.5)
    mg = io.read_image(r.save(tmp_path / "img.tif"))
    assert mg.pixel_size_um == pytest.approx(2.5, rel=1e-9)


def test_state_npz_and_cli(tmp_path, capsys):
    st = split_state()
    npz = tmp_path / "state.npz"
    np.savez(npz, positions=st["positions"], radii=st["radii"], bonds=st["bonds"],
             intact=st["intact"], labels=np.zeros(len(st["radii"]), np.int64),
             summary_json=json.dumps({"u": 999}))
    out = tmp_path / "cli.tif"
    assert main(["render", str(npz), "--px-per-radius", "5", "--bead-radius-um", "10",
                 "--labels", "--json", "-o", str(out)]) == 0
    line = json.loads(capsys.readouterr().out)
    assert line["u"] == 999 and line["n_clusters"] == 1  # u and labels come from the file
    assert out.exists() and truth_path(out).exists() and labels_path(out).exists()
    assert main(["render", str(tmp_path / "missing.npz"), "-o", str(out)]) == 2
    assert main(["render", str(npz), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("error:") for e in err)


def test_large_image_renders():
    # Speed sanity, not timed: a 2048 x 2048 frame of a 2000-bead packing.
    p = dem.lattice_disk(dem.lattice_disk_radius_for_beads(2000), delta_hat=0.05)
    st = dict(positions=p.positions, radii=p.radii, bonds=p.bonds,
              intact=np.ones(len(p.bonds), bool))
    r = render(st, px_per_radius=20, bead_radius_um=20, shape=(2048, 2048))
    assert r.image.shape == (2048, 2048)
    assert r.truth["boundary_length_um"] == pytest.approx(
        2 * math.pi * r.truth["packing_radius_um"], rel=0.04)


def test_truth_cracks_are_written_beside_the_image_and_by_the_cli(tmp_path):
    from dem.rendering import truth_cracks_path

    r = render(split_state(), px_per_radius=5, bead_radius_um=12.5, truth_cracks=True)
    assert r.truth_cracks.any()
    path = r.save(tmp_path / "img.tif")
    assert truth_cracks_path(path).name == "img.truth_cracks.tif"
    np.testing.assert_array_equal(tifffile.imread(truth_cracks_path(path)), r.truth_cracks)
    plain = render(split_state(), px_per_radius=5, bead_radius_um=12.5)
    assert not truth_cracks_path(plain.save(tmp_path / "plain.tif")).exists()
    out = tmp_path / "cli.tif"
    assert main(["render", str(tmp_path / "x.npz"), "-o", str(out)]) == 2  # missing state
    st = split_state()
    npz = tmp_path / "state.npz"
    np.savez(npz, positions=st["positions"], radii=st["radii"], bonds=st["bonds"],
             intact=st["intact"])
    assert main(["render", str(npz), "--px-per-radius", "5", "--bead-radius-um", "12.5",
                 "--truth-cracks", "-o", str(out)]) == 0
    np.testing.assert_array_equal(tifffile.imread(truth_cracks_path(out)), r.truth_cracks)
