"""N from L_c and from the mean cluster area (model.md section 6), frames, uncertainty."""

import math

import numpy as np
import pytest

import crackvision
from crackvision.analysis import LENGTH_REL_ERR
from crackvision.measure import HEX_PACKING_FRACTION, n_from_area, n_from_length
from crackvision.synthetic import voronoi_packing


def test_hexagonal_tiling_gives_beads_per_cluster():
    # n hexagons of side a tile a region of area n*A_hex; each interior edge is shared,
    # so for large n the network length per cluster is 3a. With eta = 1 and R such
    # that pi R^2 = 1, N must be the hexagon area A_hex = (3 sqrt3 / 2) a^2.
    a, n = 7.0, 10000
    area_hex = 1.5 * math.sqrt(3) * a * a
    Rp = math.sqrt(n * area_hex / math.pi)
    N, _ = n_from_length(3 * a * n, packing_radius=Rp, bead_radius=1 / math.sqrt(math.pi),
                         packing_fraction=1.0)
    assert N == pytest.approx(area_hex, rel=1e-12)
    N_A, _ = n_from_area(area_hex, bead_radius=1 / math.sqrt(math.pi), packing_fraction=1.0)
    assert N_A == pytest.approx(area_hex, rel=1e-12)


def test_boundary_counts_half_for_a_bounded_hexagonal_tiling():
    # One hexagonal cluster of side a: no interior crack, outline 6a. Each cluster's
    # perimeter is (2 L_int + L_b) / n, so N must again be the hexagon's area.
    a = 7.0
    area_hex = 1.5 * math.sqrt(3) * a * a
    Rp = math.sqrt(area_hex / math.pi)
    N, _ = n_from_length(6 * a, boundary_length=6 * a, packing_radius=Rp,
                         bead_radius=1 / math.sqrt(math.pi), packing_fraction=1.0)
    assert N == pytest.approx(area_hex, rel=1e-12)
    # Seven hexagons in a flower, counted by hand: 12 interior
    # edges of length a, 18 outline edges.
    Rp7 = math.sqrt(7 * area_hex / math.pi)
    N7, _ = n_from_length(30 * a, boundary_length=18 * a, packing_radius=Rp7,
                          bead_radius=1 / math.sqrt(math.pi), packing_fraction=1.0)
    assert N7 == pytest.approx(area_hex, rel=1e-12)


def test_uncracked_disk_is_about_its_bead_count():
    # Uncracked close-packed disk of M beads: L_c = L_b = 2 pi Rp, M = eta Rp^2 / R^2.
    Rp, R = 11.0, 1.0
    M = HEX_PACKING_FRACTION * Rp ** 2 / R ** 2
    N, _ = n_from_length(2 * math.pi * Rp, boundary_length=2 * math.pi * Rp, packing_radius=Rp,
                         bead_radius=R)
    assert N / M == pytest.approx(2 * math.sqrt(3) / math.pi, rel=1e-12)
    with pytest.raises(ValueError, match="boundary"):
        n_from_length(1.0, boundary_length=2.0, packing_radius=Rp, bead_radius=R)


def test_first_order_uncertainty():
    N, sN = n_from_length(200.0, packing_radius=50.0, bead_radius=2.0, packing_fraction=0.8,
                          crack_length_err=4.0, packing_radius_err=0.5, bead_radius_err=0.1,
                          packing_fraction_err=0.04)
    rel = math.sqrt(0.05 ** 2 + (4 * 0.01) ** 2 + (2 * 0.02) ** 2 + (2 * 0.05) ** 2)
    assert sN / N == pytest.approx(rel, rel=1e-12)


def test_bad_values():
    with pytest.raises(ValueError):
        n_from_length(0.0, packing_radius=1, bead_radius=1)
    with pytest.raises(ValueError):
        n_from_area(1.0, bead_radius=-1)


# One uncertainty at a time: each enters with the power of its quantity in N.
LENGTH_TERMS = [  # (keyword, value, expected sN/N) at L_eff = 200 - 40/2, Rp 50, R 2, eta 0.8
    ("crack_length_err", 9.0, 2 * 9.0 / 180.0), ("packing_radius_err", 0.5, 4 * 0.01),
    ("bead_radius_err", 0.1, 2 * 0.05), ("packing_fraction_err", 0.04, 0.05)]


@pytest.mark.parametrize("key, err, rel", LENGTH_TERMS)
def test_each_length_uncertainty_term_alone(key, err, rel):
    kw = dict(packing_radius=50.0, bead_radius=2.0, packing_fraction=0.8, boundary_length=40.0)
    N, sN = n_from_length(200.0, **kw, **{key: err})
    assert N == pytest.approx(2 * math.sqrt(3) * math.pi * 0.8 * 50 ** 4 / (180 ** 2 * 4),
                              rel=1e-12)
    assert sN / N == pytest.approx(rel, rel=1e-12)


AREA_TERMS = [("mean_area_err", 30.0, 0.1), ("bead_radius_err", 0.1, 2 * 0.05),
              ("packing_fraction_err", 0.04, 0.05), ("area_scale_rel_err", 0.07, 0.07)]


@pytest.mark.parametrize("key, err, rel", AREA_TERMS)
def test_each_area_uncertainty_term_alone(key, err, rel):
    N, sN = n_from_area(300.0, bead_radius=2.0, packing_fraction=0.8, area_scale=1.5,
                        **{key: err})
    assert N == pytest.approx(0.8 * 300.0 * 1.5 / (math.pi * 4.0), rel=1e-12)
    assert sN / N == pytest.approx(rel, rel=1e-12)


def test_all_area_terms_add_in_quadrature_and_default_is_close_packing():
    N, sN = n_from_area(300.0, bead_radius=2.0, area_scale=1.5, mean_area_err=30.0,
                        bead_radius_err=0.1, packing_fraction_err=0.0906899682117109,
                        area_scale_rel_err=0.07)
    assert N == pytest.approx(HEX_PACKING_FRACTION * 300.0 * 1.5 / (math.pi * 4.0), rel=1e-12)
    assert HEX_PACKING_FRACTION == pytest.approx(math.pi / (2 * math.sqrt(3)), rel=1e-15)
    rel = math.sqrt(0.1 ** 2 + 0.1 ** 2 + (0.0906899682117109 / HEX_PACKING_FRACTION) ** 2
                    + 0.07 ** 2)
    assert sN / N == pytest.approx(rel, rel=1e-12)
    N0, s0 = n_from_length(100.0, packing_radius=50.0, bead_radius=1.0)
    assert N0 == pytest.approx(math.pi ** 2 * 50.0 ** 4 / 100.0 ** 2, rel=1e-12) and s0 == 0.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(crack_length=10.0, boundary_length=11.0),
     "boundary length must lie between 0 and the crack length, got 11.0"),
    (dict(crack_length=10.0, boundary_length=-1.0),
     "boundary length must lie between 0 and the crack length, got -1.0"),
    (dict(crack_length=10.0, boundary_length=float("nan")),
     "boundary length must lie between 0 and the crack length, got nan"),
    (dict(crack_length=0.0), "crack length must be positive to compute N, got 0.0"),
    (dict(crack_length=10.0, boundary_length=10.0) | dict(packing_radius=0.0),
     "packing radius must be positive to compute N, got 0.0"),
    (dict(crack_length=10.0, bead_radius=float("inf")),
     "bead radius must be positive to compute N, got inf"),
    (dict(crack_length=10.0, packing_fraction=-0.1),
     "packing fraction must be positive to compute N, got -0.1"),
])
def test_length_errors_name_the_quantity(kwargs, message):
    kw = dict(packing_radius=5.0, bead_radius=1.0) | kwargs
    with pytest.raises(ValueError) as exc:
        n_from_length(kw.pop("crack_length"), **kw)
    assert str(exc.value) == message


def test_boundary_equal_to_the_crack_length_is_allowed():
    # An uncracked packing: L_c = L_b, L_eff = L_b / 2.
    N, _ = n_from_length(10.0, boundary_length=10.0, packing_radius=5.0, bead_radius=1.0)
    assert N == pytest.approx(2 * math.sqrt(3) * math.pi * HEX_PACKING_FRACTION * 625 / 25)


@pytest.mark.parametrize("kwargs", [dict(mean_area=0.0), dict(bead_radius=0.0),
                                    dict(packing_fraction=0.0)])
def test_area_errors(kwargs):
    kw = dict(mean_area=1.0, bead_radius=1.0) | kwargs
    with pytest.raises(ValueError) as exc:
        n_from_area(kw.pop("mean_area"), **kw)
    assert str(exc.value) == ("mean cluster area, bead radius and packing fraction must be "
                              "positive")


@pytest.fixture(scope="module")
def synth():
    return voronoi_packing((512, 512), n_cells=10, bead_radius=5, seed=41)


def test_frames_imaged_and_wet(synth):
    s = synth
    img = crackvision.analyze(s.image, spacing=2.0, bead_radius=10.0, bead_radius_err=1.0,
                              packing_area="solid")
    assert img.radii["bead"] == "imaged" and img.radii["packing"] == "solid"
    # The image frame counts beads in the bead-covered area: the outline's area less
    # the crack gaps.
    seg = img.segmentation
    solid = np.count_nonzero(seg.packing & ~seg.cracks)
    assert 0 < solid < img.packing_area_px2
    L, Rp, R = img.crack_length_px, math.sqrt(solid / math.pi), 5.0
    assert img.radii["packing_radius_px"] == pytest.approx(Rp, rel=1e-12)
    L_eff = L - img.boundary_length_px / 2  # the outline borders one cluster only
    assert img.boundary_length_px > 0
    expect = 2 * math.sqrt(3) * math.pi * HEX_PACKING_FRACTION * Rp ** 4 / (L_eff ** 2 * R ** 2)
    assert img.N == pytest.approx(expect, rel=1e-9)
    # First order: the bead radius (10 %) and L_c (the default relative uncertainty, of
    # L_c over L_eff) enter twice, the imaged outline radius (half a pixel) four times.
    expect_rel = math.hypot(math.hypot(2 * 0.1, 2 * LENGTH_REL_ERR * L / L_eff), 4 * 0.5 / Rp)
    assert img.N_err / img.N == pytest.approx(expect_rel, rel=1e-9)
    wet = crackvision.analyze(s.image, spacing=2.0, bead_radius=10.0, wet_bead_radius=20.0,
                              packing_radius=2 * Rp * 2.0)
    assert wet.radii == {"bead": "wet", "packing": "given", "bead_radius_px": 10.0,
                         "packing_radius_px": pytest.approx(2 * Rp)}
    # R doubled (N / 4) and Rp doubled (N * 16): N * 4.
    assert wet.N == pytest.approx(4 * img.N, rel=1e-9)
    # N from the mean cluster area: the area scales with (Rp/Rp_img)^2, R^2 with 4: same.
    assert wet.N_area == pytest.approx(img.N_area, rel=1e-9)
    # The outline's area instead (the paper's Rp read off the image) counts the crack
    # gaps as beads: N larger by (A_outline / A_solid)**2.
    out = crackvision.analyze(s.image, spacing=2.0, bead_radius=10.0, packing_area="outline")
    assert out.radii["packing"] == "imaged"
    assert out.N == pytest.approx(img.N * (img.packing_area_px2 / solid) ** 2, rel=1e-9)
    # The cell frame: beads from the solid area, cells from the outlined one, so N is
    # the solid frame's times A_outline / A_solid; the clusters' bead count is the same.
    cells = crackvision.analyze(s.image, spacing=2.0, bead_radius=10.0, packing_area="cells")
    assert cells.radii["packing"] == "cells"
    assert cells.N == pytest.approx(img.N * img.packing_area_px2 / solid, rel=1e-9)
    assert cells.N_area == pytest.approx(img.N_area, rel=1e-9)
    assert img.N < cells.N < out.N
    with pytest.raises(ValueError, match="packing_area"):
        crackvision.analyze(s.image, spacing=2.0, bead_radius=10.0, packing_area="disk")


def test_cell_frame_against_the_generator_geometry(synth):
    # The generator's areas: the outline is its disk, the solid area that disk less the
    # cracks (each segment's length times its width). N_cells = 2 sqrt(3) pi eta
    # (A_solid/pi) (A_outline/pi) / (L_eff**2 R**2), with L_eff = interior + boundary/2.
    s = synth
    seg = np.linalg.norm(s.segments[:, 1] - s.segments[:, 0], axis=1)
    outline = math.pi * s.packing_radius_px ** 2
    solid = outline - float((seg * s.widths).sum())
    assert 0.8 * outline < solid < 0.97 * outline  # the frames differ here
    l_eff = s.interior_length_px + 0.5 * s.boundary_length_px
    truth = (2 * math.sqrt(3) * math.pi * HEX_PACKING_FRACTION * (solid / math.pi)
             * (outline / math.pi) / (l_eff ** 2 * 5.0 ** 2))
    res = crackvision.analyze(s.image, spacing=2.0, bead_radius=10.0)  # the default frame
    assert res.radii["packing"] == "cells"
    assert res.solid_area_px2 == pytest.approx(solid, rel=0.05)
    assert res.packing_area_px2 == pytest.approx(outline, rel=0.03)
    assert res.N == pytest.approx(truth, rel=0.10)
    # uncertainty: Rp (half a pixel) and L_c (the default relative uncertainty) as in
    # the solid frame; eta and R are exact here
    L = res.crack_length_px
    rp = res.radii["packing_radius_px"]
    expect_rel = math.hypot(2 * LENGTH_REL_ERR * L / (L - 0.5 * res.boundary_length_px), 2 / rp)
    assert res.N_err / res.N == pytest.approx(expect_rel, rel=1e-9)


def test_without_bead_radius_no_N(synth):
    res = crackvision.analyze(synth.image)
    assert res.N is None and res.summary()["N"] is None
    assert res.summary()["crack_length_um"] is None
    with pytest.raises(ValueError, match="pixel size"):
        res.crack_length_um


def test_result_object_plots_and_tables(synth, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    res = crackvision.analyze(synth.image, spacing=2.0, bead_radius=10.0)
    ax = res.plot()
    assert ax.get_title().startswith("<array>")
    png = res._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    path = res.save_overlay(tmp_path / "o.png")
    assert path.is_file()
    g = res.graph
    assert {"src", "dst", "length_px", "length_um", "kind"} <= set(g.columns)
    assert g["length_px"].sum() == pytest.approx(res.interior_crack_length_px)
    assert res.cluster_table["area_um2"].sum() == pytest.approx(
        4.0 * res.cluster_table["area_px"].sum())
    assert res.packing_mask.shape == res.crack_mask.shape == res.skeleton.shape == synth.image.shape
    assert np.all(res.crack_mask <= res.packing_mask)


def test_a_mean_area_under_one_unit_is_valid():
    # Areas are in any unit: 0.5 (of, say, mm**2) is a mean cluster area like any other.
    N, _ = n_from_area(0.5, bead_radius=0.1, packing_fraction=0.9)
    assert N == pytest.approx(0.9 * 0.5 / (math.pi * 0.01), rel=1e-12)


@pytest.mark.parametrize("kw", [{"bead_radius_err": -1.0}, {"packing_fraction_err": -0.01},
                                {"packing_radius_err": float("nan")},
                                {"wet_bead_radius_err": float("inf")},
                                {"length_rel_err": -0.07}, {"length_rel_err": "7%"}])
def test_bad_uncertainty_is_a_clear_error(kw):
    # A negative uncertainty would enter N_err squared and pass unnoticed; NaN would
    # make N_err NaN. Both are refused before the image is read.
    (name, value), = kw.items()
    with pytest.raises(ValueError, match=f"{name} must be a finite number >= 0"):
        crackvision.analyze(np.zeros((8, 8)), bead_radius_px=4, **kw)
