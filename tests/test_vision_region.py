"""Photographs with the apparatus in view: packing detection amid clutter, given
regions (circle, mask, roi), warnings, and the TIFF editor-default dpi rule."""

from pathlib import Path

import numpy as np
import pytest
import tifffile

import crackvision
from crackvision.synthetic import apparatus, voronoi_packing

SHAPE, RP, R = (480, 600), 150.0, 4.0


def _panel_cell(shape, r, rp, gap, seed, cracks, grown):
    """A state of benchmarks/bench_region.py's clutter panel: (truth, image)."""
    s = voronoi_packing(shape, n_cells=14, packing_radius=rp, bead_radius=r,
                        crack_width=(2, 5), cracks=cracks, seed=seed, grown=grown)
    return s, apparatus(s.image, center=s.center, radius=rp, cracks=cracks, gap=gap, seed=seed)


def _cell(cracks, grown, seed=5):
    s = voronoi_packing(SHAPE, n_cells=8, packing_radius=RP, bead_radius=R, crack_width=(2, 5),
                        cracks=cracks, seed=seed, grown=grown)
    return s, apparatus(s.image, center=s.center, radius=RP, cracks=cracks, seed=1)


@pytest.mark.parametrize("cracks", ["bright", "dark"])
def test_packing_found_amid_clutter_and_growth_is_monotone(cracks):
    # Frame bar, mount, clamps, marks and a gradient around the packing: the texture
    # and level tests alone take the background inside the frame for the packing.
    lengths = []
    for grown in (0.0, 0.5, 1.0):
        s, img = _cell(cracks, grown)
        res = crackvision.analyze(img, bead_radius_px=R)
        assert res.segmentation.region_source == "detected"
        assert res.segmentation.polarity == cracks
        assert res.packing_radius_px == pytest.approx(RP, rel=0.02)
        assert any("amid clutter" in w for w in res.warnings)
        if grown == 0:
            # uncracked: nearly no interior crack (under 5 % of the outline length)
            assert res.interior_crack_length_px < 0.05 * s.boundary_length_px
            assert res.n_clusters == 1
        else:
            assert res.interior_crack_length_px == pytest.approx(s.interior_length_px, rel=0.08)
        lengths.append(res.crack_length_px)
    assert lengths == sorted(lengths)  # cracks were only added


def test_given_circle_mask_and_roi_agree():
    s, img = _cell("bright", 1.0)
    cy, cx = s.center
    circ = crackvision.analyze(img, bead_radius_px=R, packing_circle=(cx, cy, RP + 6))
    assert circ.segmentation.region_source == "given"
    # the given circle overreaches by 6 px: the outline is moved onto the beads
    assert circ.packing_radius_px == pytest.approx(RP, rel=0.01)
    assert circ.interior_crack_length_px == pytest.approx(s.interior_length_px, rel=0.08)
    yy, xx = np.mgrid[:SHAPE[0], :SHAPE[1]]
    mask = (xx - cx) ** 2 + (yy - cy) ** 2 <= (RP + 6) ** 2
    by_mask = crackvision.analyze(img, bead_radius_px=R, mask=mask.astype(np.uint8) * 255)
    assert by_mask.crack_length_px == pytest.approx(circ.crack_length_px, rel=1e-9)
    # roi: the same as analysing the crop; a circle is given in full-image coordinates
    box = (40, 100, 440, 500)
    in_roi = crackvision.analyze(img, bead_radius_px=R, roi=box, packing_circle=(cx, cy, RP + 6))
    crop = crackvision.analyze(img[40:440, 100:500], bead_radius_px=R,
                               packing_circle=(cx - 100, cy - 40, RP + 6))
    assert in_roi.roi == box and in_roi.image.shape == (400, 400)
    assert in_roi.crack_length_px == pytest.approx(crop.crack_length_px, rel=1e-12)
    assert in_roi.summary()["roi"] == list(box)
    # the region is drawn (yellow) on the overlay
    rgb = circ.overlay(clusters=False)
    assert np.any(np.all(rgb == (255, 217, 0), axis=-1))


def test_bad_regions_are_one_line_value_errors():
    img = _cell("bright", 1.0)[1]
    for kw in ({"roi": (10, 10, 5, 50)}, {"roi": (0, 0, 900, 50)}, {"roi": "abc"},
               {"packing_circle": (1, 2)}, {"packing_circle": (10, 10, -3)},
               {"packing_circle": (-500, -500, 10)}, {"mask": np.ones((5, 5))},
               {"packing_circle": (300, 240, 100), "mask": np.ones(SHAPE)}):
        with pytest.raises(ValueError):
            crackvision.analyze(img, bead_radius_px=R, **kw)


def test_warnings_frame_edge_and_implausible_crack():
    # a packing cut by the frame edge, no clutter: said so
    s = voronoi_packing((300, 300), n_cells=6, packing_radius=170, bead_radius=R, seed=3)
    res = crackvision.analyze(s.image, bead_radius_px=R)
    assert any("touches the frame edge" in w for w in res.warnings)
    # far too low a threshold reads the bead texture of an uncracked packing as cracks
    s = voronoi_packing((300, 300), n_cells=6, bead_radius=R, seed=3, grown=0.0)
    res = crackvision.analyze(s.image, bead_radius_px=R, threshold=0.01)
    assert any("implausibly much" in w for w in res.warnings), res.warnings
    # and clean readings say nothing (also of a small packing with wide smooth cracks,
    # whose bead texture is not taken for a packing amid clutter)
    for shape, n, seed in (((300, 300), 6, 3), ((200, 200), 4, 2)):
        s = voronoi_packing(shape, n_cells=n, bead_radius=R, seed=seed)
        res = crackvision.analyze(s.image, bead_radius_px=R)
        assert res.segmentation.region_source == "auto" and res.warnings == []
    # without a bead radius the default scale is said to be assumed
    res = crackvision.analyze(s.image)
    assert [w for w in res.warnings if w.startswith("no bead radius given")]


@pytest.mark.parametrize("dpi, default", [(72.0, True), (96.0, True), (300.0, False)])
def test_editor_default_dpi_is_no_pixel_size(tmp_path, dpi, default):
    s = voronoi_packing((200, 200), n_cells=4, bead_radius=R, seed=2)
    p = tmp_path / "edited.tif"
    tifffile.imwrite(p, s.image, resolution=(dpi, dpi), resolutionunit="INCH")
    mg = crackvision.read_image(p)
    if default:
        assert mg.pixel_size_um is None and mg.pixel_size_source == "none"
        assert len(mg.warnings) == 1 and "dpi" in mg.warnings[0]
        res = crackvision.analyze(p, bead_radius_px=R)
        assert res.pixel_size_um is None and any("dpi" in w for w in res.warnings)
    else:
        assert mg.pixel_size_um == pytest.approx(25400 / dpi) and not mg.warnings
    trusted = crackvision.read_image(p, trust_resolution_tags=True)
    assert trusted.pixel_size_um == pytest.approx(25400 / dpi) and not trusted.warnings
    given = crackvision.analyze(p, bead_radius_px=R, spacing=1.5)
    assert given.pixel_size_um == 1.5 and not any("dpi" in w for w in given.warnings)
    # 72 pixels per centimetre is a scale someone set, not an editor's default
    q = tmp_path / "cm.tif"
    tifffile.imwrite(q, s.image, resolution=(dpi, dpi), resolutionunit="CENTIMETER")
    assert crackvision.read_image(q).pixel_size_um == pytest.approx(1e4 / dpi)


# ---- real photographs amid synthetic clutter ------------------------------------

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real-cracks"
PHOTO = DATA / "craquelure_ge230.jpg"


@pytest.mark.skipif(not PHOTO.is_file(), reason=f"real crack photographs not found in {DATA}")
def test_real_photograph_disk_found_amid_clutter():
    # A disk cut from a real craquelure photograph (dark cracks), set on a dark
    # background in a cell with a bright frame, clamps and marks: found within 3 %,
    # and its network reads as with the disk given.
    photo = crackvision.read_image(PHOTO).pixels[::2, ::2]
    if photo.shape[0] > photo.shape[1]:
        photo = photo.T  # landscape
    photo = photo / np.percentile(photo, 99) * 0.7
    h, w, rp = 560, 720, 200.0
    canvas = np.full((h, w), 0.06, np.float32)
    yy, xx = np.mgrid[:h, :w]
    disk = (yy - h / 2) ** 2 + (xx - w / 2) ** 2 <= rp ** 2
    r0, c0 = (photo.shape[0] - h) // 2, (photo.shape[1] - w) // 2
    canvas[disk] = photo[r0:r0 + h, c0:c0 + w][disk]
    img = np.clip(canvas / 1.2 * 65535, 0, 65535).astype(np.uint16)
    img = apparatus(img, center=(h / 2, w / 2), radius=rp, cracks="dark", seed=4)
    found = crackvision.analyze(img)
    assert found.segmentation.region_source == "detected"
    assert found.packing_radius_px == pytest.approx(rp, rel=0.03)
    given = crackvision.analyze(img, packing_circle=(w / 2, h / 2, rp))
    assert found.interior_crack_length_px == pytest.approx(given.interior_crack_length_px, rel=0.05)


@pytest.mark.parametrize("cracks", ["bright", "dark"])
def test_large_cell_with_clamps_near_the_rim(cracks):
    # A 900 x 1100 cell with 6-px beads (the detection works on a 3x coarser grid):
    # the coarse region took in clamp tips and the background between them and the
    # rim, which read as 400 px of crack on the uncracked frame and +13 % when grown.
    rp, r = 280.0, 6.0
    lengths = []
    for grown in (0.0, 1.0):
        s = voronoi_packing((900, 1100), n_cells=12, packing_radius=rp, bead_radius=r,
                            crack_width=(2, 5), cracks=cracks, seed=5, grown=grown)
        img = apparatus(s.image, center=s.center, radius=rp, cracks=cracks, seed=1)
        res = crackvision.analyze(img, bead_radius_px=r)
        assert res.segmentation.region_source == "detected"
        assert res.segmentation.polarity == cracks
        assert res.packing_radius_px == pytest.approx(rp, rel=0.01)
        if grown == 0:
            assert res.interior_crack_length_px < 0.02 * s.boundary_length_px
        else:
            assert res.interior_crack_length_px == pytest.approx(s.interior_length_px, rel=0.03)
        lengths.append(res.crack_length_px)
    assert lengths[1] > lengths[0]


def test_a_sliver_of_the_gap_by_a_clamp_is_not_closed_onto_the_rim():
    # 1000 x 800 cell, 5-px beads, clamps 15 px from the rim (bench_region): the gap
    # between rim and clamp holds slivers a little darker than the background (the
    # blur of the rim's edge); closed onto the rim they enclosed the gap as crack,
    # 11.5 % of the outline on the uncracked frame and +16 % half grown, no warning.
    rp, r = 300.0, 5.0
    for grown, bound in ((0.0, 0.05), (0.5, 0.08)):
        s, img = _panel_cell((1000, 800), r, rp, 15.0, 6, "bright", grown)
        res = crackvision.analyze(img, bead_radius_px=r)
        assert res.segmentation.region_source == "detected"
        assert res.packing_radius_px == pytest.approx(rp, rel=0.03)
        if grown == 0:
            assert res.interior_crack_length_px < bound * s.boundary_length_px
        else:
            assert res.interior_crack_length_px == pytest.approx(s.interior_length_px, rel=bound)


def test_crack_along_the_rim_of_a_detected_packing_is_warned_about():
    # 900 x 1100 cell, packing radius 250 (bench_region): slivers of the gap by two
    # clamps still read as crack along the rim of the uncracked frame (8.5 % of the
    # outline); a correct reading of a cracked cell gives no such warning.
    s, img = _panel_cell((900, 1100), 6.0, 250.0, 20.0, 8, "bright", 0.0)
    res = crackvision.analyze(img, bead_radius_px=6.0)
    assert res.segmentation.region_source == "detected"
    assert any("runs along the outline" in w for w in res.warnings)
    s, img = _cell("bright", 1.0)
    res = crackvision.analyze(img, bead_radius_px=R)
    assert res.segmentation.region_source == "detected"
    assert res.interior_crack_length_px == pytest.approx(s.interior_length_px, rel=0.08)
    assert not any("runs along the outline" in w for w in res.warnings)


def test_a_detected_region_without_bead_texture_is_warned_about():
    # 1100 x 900 cell whose packing (radius 380) nearly fills the frame's window
    # (bench_region, held out in session 11): the region found is half the packing and
    # the dark window beside it, the polarity reads bright and no crack is found. A
    # third of that region is smooth: said so. A correct reading is not.
    s, img = _panel_cell((1100, 900), 6.0, 380.0, 30.0, 14, "dark", 1.0)
    res = crackvision.analyze(img, bead_radius_px=6.0)
    assert res.segmentation.region_source == "detected"
    assert res.segmentation.region_texture < 0.8
    assert any("shows bead texture" in w for w in res.warnings)
    s, img = _cell("dark", 1.0)
    res = crackvision.analyze(img, bead_radius_px=R)
    assert res.segmentation.region_texture > 0.9
    assert not any("shows bead texture" in w for w in res.warnings)


def test_a_polarity_read_on_weak_evidence_is_warned_about():
    # A region of symmetric noise (no cracks, no rim inside the circle): its levels
    # give no side, and the user is told that the polarity is a guess.
    rng = np.random.default_rng(0)
    img = np.full((400, 400), 0.3)
    yy, xx = np.mgrid[:400, :400]
    disk = (yy - 200) ** 2 + (xx - 200) ** 2 < 150 ** 2
    img[disk] = 0.6 + 0.05 * rng.standard_normal(disk.sum())
    img = (img * 40000).astype(np.uint16)
    res = crackvision.analyze(img, bead_radius_px=4.0, packing_circle=(200, 200, 140))
    assert res.segmentation.polarity_evidence < 1.1
    assert any("on weak evidence" in w for w in res.warnings)
    # with the polarity given, no such warning (and no evidence to report)
    res = crackvision.analyze(img, bead_radius_px=4.0, packing_circle=(200, 200, 140),
                              cracks="dark")
    assert res.segmentation.polarity_evidence is None
    assert not any("on weak evidence" in w for w in res.warnings)
    # bench_region.py's 900 x 1100 cell, packing radius 250, whose dark cracks were
    # read as bright on weak evidence until the region was read with the clutter
    # opened away first (session 11): now dark, without the warning
    s = voronoi_packing((900, 1100), n_cells=14, packing_radius=250.0, bead_radius=6.0,
                        crack_width=(2, 5), cracks="dark", seed=8, grown=1.0)
    img = apparatus(s.image, center=s.center, radius=250.0, cracks="dark", seed=8)
    res = crackvision.analyze(img, bead_radius_px=6.0)
    assert res.segmentation.polarity == "dark"
    assert not any("on weak evidence" in w for w in res.warnings)
    # a clearly cracked packing found amid clutter reads one-sided levels
    s, img = _cell("bright", 1.0)
    res = crackvision.analyze(img, bead_radius_px=R)
    assert res.segmentation.polarity_evidence > 2.0
    assert not any("on weak evidence" in w for w in res.warnings)


# ---- CLI -------------------------------------------------------------------------

def _cli(*args):
    from _cli_helpers import run_cli

    return run_cli("analyze", *args)


def test_cli_region_flags(tmp_path):
    import json

    s = voronoi_packing((200, 200), n_cells=4, bead_radius=R, seed=2)
    p = tmp_path / "p.tif"
    tifffile.imwrite(p, s.image, resolution=(72.0, 72.0), resolutionunit="INCH")
    cy, cx = s.center
    proc = _cli(p, "--bead-radius-px", R, "--json", "--packing-circle",
                f"{cx},{cy},{s.packing_radius_px + 4}")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["region"] == "given" and d["pixel_size_um"] is None
    warn = [line for line in proc.stderr.splitlines() if line.startswith("warning:")]
    assert len(warn) == 1 and "72 dpi" in warn[0]
    proc = _cli(p, "--bead-radius-px", R, "--json", "--trust-resolution-tags", "--roi", "0,0,200,200")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["pixel_size_um"] == pytest.approx(352.777, rel=1e-4) and d["roi"] == [0, 0, 200, 200]
    assert "warning" not in proc.stderr


@pytest.mark.parametrize("flags", [["--roi", "1,2,3"], ["--roi", "0,0,a,5"], ["--roi", "50,50,10,10"],
                                   ["--packing-circle", "1,2"], ["--packing-circle", "5,5,-1"],
                                   ["--packing-circle", "nan,1,2"], ["--mask", "missing.png"],
                                   ["--mask", "small.png"]])
def test_cli_bad_region_values_exit_2_with_one_line(tmp_path, flags):
    from PIL import Image

    s = voronoi_packing((128, 128), n_cells=3, bead_radius=R, seed=2)
    p = tmp_path / "p.png"
    Image.fromarray((s.image // 256).astype(np.uint8)).save(p)
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(tmp_path / "small.png")
    flags = [str(tmp_path / f) if f.endswith(".png") else f for f in flags]
    proc = _cli(p, "--bead-radius-px", R, *flags)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in proc.stderr


# ---- the crack-area warning -----------------------------------------------------------

def _disk_masks(crack_share):
    yy, xx = np.mgrid[0:200, 0:200]
    packing = (yy - 100) ** 2 + (xx - 100) ** 2 <= 80 ** 2
    cracks = packing & ((xx % 100) < 100 * crack_share)  # vertical bands
    return packing, cracks


@pytest.mark.parametrize("share, warned", [(0.45, False), (0.55, False), (0.7, True)])
def test_crack_area_warning_only_where_beads_are_the_minority(share, warned):
    from crackvision.region import region_warnings

    packing, cracks = _disk_masks(share)
    out = region_warnings(packing, cracks, fills_frame=True, source="full")
    assert any("reads as crack" in w for w in out) is warned


def test_the_dried_sample_packings_raise_no_crack_area_warning():
    # They leave 34-47% of the packing bare at Phi 2 and 8.5 (compare/data): a dried
    # packing, not a misreading.
    from compare.data import sample_dir

    for path in sorted(sample_dir().glob("fig1d_H*.tif")):
        res = crackvision.analyze(path)
        assert not any("reads as crack" in w for w in res.warnings), path.name


@pytest.mark.parametrize("level, warned", [(0.1, True), (1.0, False)])
def test_a_large_faint_crack_area_is_warned_about(level, warned):
    # 30% of the packing as crack: a dried packing when its crack pixels are at the
    # background's level, bead texture when they are barely brighter than the beads.
    from crackvision.region import region_warnings

    packing, cracks = _disk_masks(0.3)
    contrast = np.where(cracks, level, 0.0)
    out = region_warnings(packing, cracks, fills_frame=True, source="full", contrast=contrast)
    assert any("barely brighter than the beads" in w for w in out) is warned
    # without the contrast the area alone does not tell
    assert not region_warnings(packing, cracks, fills_frame=True, source="full")


def test_compactness_forgives_crack_mouths_but_not_clutter():
    # A disk with crack mouths 3 bead radii wide cut into its rim, and the same disk
    # with a clamp-like bar joined to it (bead radius 6 px).
    from crackvision.region import region_warnings

    yy, xx = np.mgrid[0:600, 0:900]
    disk = (yy - 300) ** 2 + (xx - 300) ** 2 <= 200 ** 2
    ang = np.arctan2(yy - 300, xx - 300)
    rim = (yy - 300) ** 2 + (xx - 300) ** 2 > 120 ** 2
    mouths = np.zeros_like(disk)
    for a in np.linspace(-np.pi, np.pi, 12, endpoint=False):  # wedges 18 px wide at the rim
        mouths |= rim & (np.abs(np.angle(np.exp(1j * (ang - a)))) < 0.045)
    ragged = disk & ~mouths
    bar = (np.abs(yy - 300) < 40) & (xx > 300) & (xx < 880)
    no_cracks = np.zeros_like(disk)

    def compact_warning(mask, scale):
        out = region_warnings(mask, no_cracks, fills_frame=False, source="auto", scale_px=scale)
        return any("not compact" in w for w in out)

    assert not compact_warning(ragged, 6.0)
    assert compact_warning(disk | bar, 6.0)
