"""dem.crack_size: the cluster size from a state's crack length, against hand-worked answers."""

import math

import numpy as np
import pytest

import dem
from dem.geometry import _bead_free_area, crack_geometry
from dem.crack_size import CRACK_RULE, crack_network, crack_size
from dem.rendering import _load_state, render

from test_render_truth import chord, split_disk


def test_bead_free_area_of_an_equilateral_triangle_of_touching_beads():
    # Side 2, unit beads at the corners: each covers a 60-degree sector, pi/6.
    centres = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, math.sqrt(3.0)]])
    area = _bead_free_area(centres, np.ones(3), np.array([[0, 1, 2]]))
    assert area[0] == pytest.approx(math.sqrt(3.0) - math.pi / 2, rel=1e-12)


def test_bead_free_area_is_never_negative():
    # Heavily overlapping beads cover more than the triangle: clipped to zero.
    centres = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    assert _bead_free_area(centres, np.ones(3), np.array([[0, 1, 2]]))[0] == 0.0


def test_crack_size_formulae_on_a_hand_made_network():
    geo = dict(medial_interior_length=10.0, boundary_length=20.0, packing_area=100.0,
               crack_area=4.0)
    out = crack_size(geo, np.ones(5))
    # The solid area never drops below the beads' own (5 pi here).
    assert crack_size({**geo, "crack_area": 99.0}, np.ones(5))["solid_area"] == 5 * math.pi
    assert out["L_eff"] == 20.0 and out["solid_area"] == 96.0
    assert out["u_crack"] == 20.0
    assert out["N_crack"] == pytest.approx(2 * math.sqrt(3) * 5 * 96 / 400)
    # The cell frame: the outline's whole area (100), cracks included.
    assert out["packing_area"] == 100.0
    assert out["N_cells"] == pytest.approx(2 * math.sqrt(3) * 5 * 100 / 400)
    assert out["area_fraction"] == pytest.approx(5 * math.pi / 96)


def test_no_crack_and_no_outline_gives_infinite_size_not_nan():
    geo = dict(medial_interior_length=0.0, boundary_length=0.0, packing_area=0.0,
               crack_area=0.0)
    out = crack_size(geo, np.ones(3))
    assert out["N_crack"] == math.inf and out["area_fraction"] == pytest.approx(1.0)
    assert out["N_cells"] == math.inf


@pytest.mark.parametrize("radius, lo, hi", [(5, 0.0, 0.03), (13, 0.15, 0.30), (16, 0.15, 0.30)])
def test_uncracked_lattice_disk_against_the_bond_count(radius, lo, hi):
    # model.md section 6: an uncracked 91-bead disk has N_u = 12 M^2/u^2 = 91.3. With
    # no crack, N_crack counts the outline (half of it) where N_u counts the boundary
    # beads' missing bonds: the 91-bead disk agrees within 2%; the larger disks' faceted
    # outlines miss about 1.15 bonds per bead radius of outline, so their N_crack runs
    # 15-30% above N_u (241 beads and up; the image formula has the same convention).
    p = dem.lattice_disk(radius, delta_hat=0.1)
    m = len(p.radii)
    intact = np.ones(len(p.bonds), bool)
    out = crack_size(crack_network(p.positions, p.radii, np.zeros(m, int), p.bonds, intact),
                     p.radii)
    n_u = 12 * m ** 2 / (3 * m - len(p.bonds)) ** 2
    if radius == 5:
        assert n_u == pytest.approx(91.25, abs=0.01)
    assert lo <= out["N_crack"] / n_u - 1 <= hi
    # Triangular lattice at spacing 2 - delta: pi / (2 sqrt 3) / (1 - delta/2)**2, less
    # the outline's margin (the outline follows the outer beads' rims).
    assert 0.85 < out["area_fraction"] < math.pi / (2 * math.sqrt(3)) / 0.95 ** 2


def test_straight_crack_area_is_its_gap_plus_the_pores_it_opens():
    # Rows of beads of radius rho, spacing s, pulled apart by ``gap``: between the two
    # rows lie two triangles per s, of height h = s sqrt(3)/2 + gap, each with pi rho^2/2
    # covered by its corner sectors. Bead-free area per unit length: h - pi rho^2 / s.
    gap, rho = 0.3, 0.6
    state, y_crack = split_disk(gap=gap, rho=rho)
    labels = _load_state(state).labels
    geo = crack_geometry(state["positions"], state["radii"], labels,
                         state["bonds"][state["intact"]], state["bonds"][~state["intact"]],
                         bridge_gap=1.2)
    s = 2 * rho - 0.001
    per_length = s * math.sqrt(3) / 2 + gap - math.pi * rho ** 2 / s
    expected = per_length * chord(geo["outlines"][0], y_crack)
    assert geo["crack_area"] == pytest.approx(expected, rel=0.05)


def test_a_diameter_cut_lowers_n_by_the_hexagon_tiling_factor():
    # Hexagons tiling area A with crack length L hold N = 2 sqrt(3) M A / L**2 beads.
    # Uncut, L = outline/2 = pi Rp; cut along a diameter, L = pi Rp + 2 Rp times the
    # medial axis' zig-zag factor sqrt(1 + (a/h)**2) (test_render_truth), and A loses
    # the crack's area: the ratio is worked out from those alone.
    gap, rho = 0.3, 0.6
    state, y_crack = split_disk(radius=10, gap=gap, rho=rho)
    labels = _load_state(state).labels
    cut_geo = crack_network(state["positions"], state["radii"], labels, state["bonds"],
                            state["intact"])
    whole = np.ones(len(state["bonds"]), bool)
    whole_geo = crack_network(state["positions"], state["radii"], np.zeros_like(labels),
                              state["bonds"], whole)
    cut, uncut = crack_size(cut_geo, state["radii"]), crack_size(whole_geo, state["radii"])
    assert whole_geo["medial_interior_length"] == 0.0
    a = 0.5 * (2 * rho - 0.001)
    h = (2 * rho - 0.001) * math.sqrt(3) / 2 + gap
    l_cut = (0.5 * cut_geo["boundary_length"]
             + chord(cut_geo["outlines"][0], y_crack) * math.sqrt(1 + (a / h) ** 2))
    area_ratio = 1 - cut_geo["crack_area"] / cut_geo["packing_area"]
    expected = area_ratio * (0.5 * whole_geo["boundary_length"] / l_cut) ** 2
    assert cut["N_crack"] / uncut["N_crack"] == pytest.approx(expected, rel=0.03)
    # About pi**2 / (pi + 2)**2 = 0.37 for a round disk.
    assert 0.30 < cut["N_crack"] / uncut["N_crack"] < 0.40


def test_invariant_under_translation_rotation_and_units():
    res = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=6))
    ref = crack_size(crack_network(res.positions, res.radii, res.labels, res.bonds, res.intact),
                     res.radii)
    c, s = math.cos(0.7), math.sin(0.7)
    rot = np.array([[c, -s], [s, c]])
    k = 3.5
    moved = (res.positions @ rot.T + [10.0, -4.0]) * k
    out = crack_size(crack_network(moved, res.radii * k, res.labels, res.bonds, res.intact),
                     res.radii * k)
    assert out["N_crack"] == pytest.approx(ref["N_crack"], rel=1e-6)
    assert out["u_crack"] == pytest.approx(ref["u_crack"], rel=1e-6)
    assert out["area_fraction"] == pytest.approx(ref["area_fraction"], rel=1e-6)


def test_result_summary_and_render_truth_agree():
    res = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=6))
    s = res.summary()
    t = render(res, px_per_radius=4, bead_radius_um=25.0).truth
    assert s["N_crack"] == pytest.approx(t["N_crack"], rel=1e-9)
    assert s["N_cells"] == pytest.approx(t["N_cells"], rel=1e-9) == res.N_cells
    assert s["u_crack"] == pytest.approx(t["u_crack"], rel=1e-9)
    assert s["area_fraction"] == pytest.approx(t["area_fraction"], rel=1e-9)
    assert t["solid_area_um2"] == pytest.approx(t["packing_area_um2"] - t["crack_area_um2"])
    # The Result measures its own dry state: the same numbers as the network of its
    # positions, dry radii and labels; a copy each call (a caller's edit cannot reach
    # the cache).
    direct = crack_size(crack_network(res.positions, res.radii, res.labels, res.bonds,
                                      res.intact), res.radii)
    obs = res.crack_observables()
    assert obs == direct
    obs["N_crack"] = -1.0
    assert res.crack_observables() == direct


@pytest.mark.parametrize("beads", [1, 2, 3, 4])
def test_tiny_packings_are_finite(beads):
    res = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disordered=True,
                                  beads=beads))
    s = res.summary()
    assert math.isfinite(s["N_crack"]) and s["N_crack"] > 0
    assert math.isfinite(s["u_crack"]) and s["u_crack"] > 0


def test_packing_shattered_into_single_beads_reads_a_bead_or_less():
    # Every bond broken, beads held (within 0.13 R_wet) at their lattice sites while they
    # shrink to rho = 8.5**(-1/3) = 0.49: each bead is its own cluster, and the crack
    # network is the Voronoi (honeycomb) net of the sites, worked out here by hand.
    # Hexagonal disk of n = 4 rings, mean spacing a: a bond inside the hull has a
    # Voronoi edge a/sqrt(3); each of the 6n hull bonds runs from its inner vertex,
    # a/(2 sqrt 3) inside, out to the outline a dry radius beyond the hull. The outline
    # is the hull offset by rho: perimeter 6 n a + 2 pi rho. The solid area is that of
    # the beads (the pores between them are all crack), M pi rho**2; the triangles'
    # sector sums put it 5% higher (the rims along the outline).
    res = dem.simulate(dem.Params(phi=8.5, delta_hat=0.1, friction=0.1, disk_radius=4))
    assert res.n_clusters == res.M == 61
    rho = 8.5 ** (-1 / 3)
    i, j = res.bonds.T
    a = np.linalg.norm(res.positions[i] - res.positions[j], axis=1).mean()
    n, n_bonds = 4, res.bonds_initial
    interior = (n_bonds - 6 * n) * a / math.sqrt(3) + 6 * n * (a / (2 * math.sqrt(3)) + rho)
    boundary = 6 * n * a + 2 * math.pi * rho
    l_eff = interior + boundary / 2
    solid = res.M * math.pi * rho ** 2
    s = res.summary()
    obs = res.crack_observables()
    assert obs["L_eff"] == pytest.approx(l_eff, rel=0.01)
    assert s["u_crack"] == pytest.approx(l_eff / rho, rel=0.01)
    assert obs["solid_area"] == pytest.approx(solid, rel=0.06)
    assert solid <= obs["solid_area"] and s["area_fraction"] <= 1.0
    # N = 2 sqrt(3) M A / L**2: about a quarter of a bead.
    assert s["N_crack"] == pytest.approx(2 * math.sqrt(3) * res.M * solid / l_eff ** 2,
                                         rel=0.07)
    # The cell frame cuts the outline's area (the hull, a hexagon of side n a, offset by
    # rho) into cells: one bead per cell, within the disk's edge effects.
    outline = 1.5 * math.sqrt(3) * (n * a) ** 2 + 6 * n * a * rho + math.pi * rho ** 2
    assert obs["packing_area"] == pytest.approx(outline, rel=0.02)
    assert s["N_cells"] == pytest.approx(2 * math.sqrt(3) * res.M * outline / l_eff ** 2,
                                         rel=0.03)
    assert 0.9 < s["N_cells"] < 1.1 and s["N_cells"] > 3 * s["N_crack"]


@pytest.mark.parametrize("spread", [1.25, 1.5])
def test_isolated_beads_on_a_lattice_are_one_bead_per_cell(spread):
    # A 613-bead lattice disk pulled apart uniformly (gaps of 0.4-0.9 R): every bond is
    # an open crack, and the network is the honeycomb of the sites. A honeycomb cell of
    # a site at spacing a has area sqrt(3)/2 a**2 and perimeter 2 sqrt(3) a (each edge
    # shared by two), so L_eff = sqrt(3) a M and K = L_eff**2 / (2 sqrt(3) A) = M:
    # N_cells = 1 up to the disk's rim. The solid frame counts only the beads' area,
    # pi / (sqrt(3)/2 a**2) of each cell, and reads well under a bead.
    p = dem.lattice_disk(13, delta_hat=0.1)
    m = len(p.radii)
    out = crack_size(crack_network(p.positions * spread, p.radii, np.arange(m), p.bonds,
                                   np.zeros(len(p.bonds), bool)), p.radii)
    assert out["N_cells"] == pytest.approx(1.0, rel=0.04)
    a = 1.9 * spread
    assert out["N_crack"] == pytest.approx(math.pi / (math.sqrt(3) / 2 * a ** 2), rel=0.06)


@pytest.mark.parametrize("radius", [5, 13])
def test_uncracked_lattice_disk_cells_are_the_whole_disk(radius):
    # No crack: L_eff is half the outline and N_cells = 2 sqrt(3) M A / (P/2)**2. For a
    # circle (A = P**2 / 4 pi) that is 2 sqrt(3) M / pi; the outline of a lattice disk is
    # faceted, between a circle and a hexagon (A/P**2 a factor 0.907 of the circle's), and
    # rounder as the disk grows.
    p = dem.lattice_disk(radius, delta_hat=0.1)
    m = len(p.radii)
    out = crack_size(crack_network(p.positions, p.radii, np.zeros(m, int), p.bonds,
                                   np.ones(len(p.bonds), bool)), p.radii)
    ratio = out["N_cells"] / (2 * math.sqrt(3) * m / math.pi)
    assert 0.90 < ratio <= 1.0
    if radius == 13:
        assert ratio == pytest.approx(1.0, abs=0.04)
    assert out["N_cells"] == pytest.approx(out["N_crack"], rel=1e-12)  # no crack area


def test_single_bead_is_about_one_bead():
    # One bead of radius R: L_eff = pi R (half its rim), A = pi R^2, so
    # N = 2 sqrt(3) pi R^2 / (pi R)^2 = 2 sqrt(3)/pi (a hexagon tiling of one bead).
    geo = crack_network(np.zeros((1, 2)), np.ones(1), np.zeros(1, int),
                        np.empty((0, 2), int), np.empty(0, bool))
    assert crack_size(geo, np.ones(1))["N_crack"] == pytest.approx(2 * math.sqrt(3) / math.pi,
                                                                    rel=1e-3)


def test_disordered_packing_counts_cracks_the_bond_count_misses():
    # A disordered packing touches ~4 neighbours per bead, so u = 3M - B starts near M
    # and N_u stays small whatever the cracking; the crack length does not.
    res = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=8,
                                  disordered=True))
    assert res.N_u < 12
    assert res.N_crack > 2 * res.N_u
    assert 0.78 < res.summary()["area_fraction"] < 0.88


def test_unknown_rule_option_is_an_error():
    with pytest.raises(TypeError, match="crack_hop"):
        crack_network(np.zeros((1, 2)), np.ones(1), np.zeros(1, int), np.empty((0, 2), int),
                      np.empty(0, bool), crack_hop=2)
    assert set(CRACK_RULE) == {"bridge_gap", "crack_hops", "min_crack_gap", "wide_crack_gap"}
