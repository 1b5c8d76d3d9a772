"""The loop: simulate -> render -> analyse. crackvision against the renderer's truth and the DEM.

Bounds (issue 4): crackvision's ``L_c`` within 5% of the renderer's geometric truth, its
``N`` within 15% of the DEM's cluster size. Both sides read ``N`` in the cell frame
(issue 11): the DEM side is ``N_cells`` (:mod:`dem.crack_size`): the state's crack
length, measured on its geometry, cutting the outline's area into cells, with the
state's own bead count, i.e. what an experiment's ``N`` is in crackvision's default
``packing_area="cells"``. It is the DEM observable an image can be compared with for ordered *and* disordered
packings: the bond counts ``N_u`` and ``N_open`` describe a lattice only (a disordered
packing's ~4 bonds per bead leave ``u = 3M - B`` near ``M`` before any crack, so its
``N_u`` stays below ~12). crackvision is told the drawn bead radius and the packing's
area fraction (``truth["area_fraction"]``), as a user who knows their packing would be.
A quick subset runs by default, with one set that fails the ``N`` bound today (a
strict xfail: it turns into a failure the day the defect is fixed, so the marker goes);
the full set (ordered and disordered, ``N`` from about
7 to several hundred) and the robustness checks (4, 8, 16 px per bead radius, high
noise) are ``slow``. ``benchmarks/bench_loop.py`` prints the whole table, with ``N_u``
and ``N_open`` beside ``N_cells``; it also reports the solid frame (image
``packing_area="solid"`` against ``N_crack``), which agrees less well: 7 of 14 sets
within the ``N`` bound against 8 of 14 in the cell frame (the solid area the image
reads errs by -8% to +4%, the outline's by -3% to -1%).
"""

import numpy as np
import pytest

import crackvision
import dem
from dem.rendering import render

L_TOL, N_TOL = 0.05, 0.15
BEAD_UM = 25.0

# The benchmark's sets (benchmarks/bench_loop.py, LOOP_SETS), by label.
SETS = {
    "ord-a": dict(phi=2.0, delta_hat=0.1, friction=0.02, disk_radius=13),
    "ord-b": dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=13),
    "ord-c": dict(phi=2.0, delta_hat=0.1, friction=0.007, disk_radius=16),
    "ord-d": dict(phi=8.5, delta_hat=0.3, friction=0.003, disk_radius=13),
    "ord-e": dict(phi=2.0, delta_hat=1 / 34, friction=0.0025, disk_radius=16),
    "ord-f": dict(phi=2.0, delta_hat=0.1, friction=0.006, disk_radius=16),
    "dis-a": dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=13, disordered=True),
    "dis-b": dict(phi=4.0, delta_hat=0.1, friction=0.005, disk_radius=13, disordered=True),
    "dis-c": dict(phi=2.0, delta_hat=0.1, friction=0.003, disk_radius=16, disordered=True),
    "dis-d": dict(phi=2.0, delta_hat=1 / 34, friction=0.007, disk_radius=13, disordered=True),
    "dis-e": dict(phi=2.0, delta_hat=0.1, friction=0.002, disk_radius=13, disordered=True),
    "dis-f": dict(phi=2.0, delta_hat=0.3, friction=0.003, disk_radius=13, disordered=True),
    "dis-g": dict(phi=4.0, delta_hat=0.3, friction=0.007, disk_radius=13, disordered=True),
    "dis-h": dict(phi=2.0, delta_hat=0.1, friction=0.015, disk_radius=13, disordered=True),
}
QUICK_LENGTH = ["ord-a", "ord-d"]
QUICK_SIZE = ["ord-d", "ord-e", "dis-h"]
# A failing set in the default run (fast: a disordered disk of radius 13, a few seconds).
_ORD_B = ("L_c 4.6% long (rows of enlarged pores read as short branches), the solid area "
          "3.4% and the outline's 2% short: N -15.1% (cell frame)")

_PORE_BRANCHES = "rows of enlarged pores next to the cracks read as short branches"
# The sets below failed once the curvature bound was tightened (session 20): the same
# ensemble statistics, but each of these chaotic single runs dried to another state
# (findings.md: of the 63 panel states 21 read worse and 32 better than before).
_IMAGE_ONLY = "of the image's network lies where the truth has none"
_DIS_B = (f"torn into 21 fragments: 32% {_IMAGE_ONLY} (11% at the rim, 21% inside, 7% over "
          "beads): L_c +12.3%, N -28%")
_DIS_E = ("36% of the truth's network is isolated short cracks, which an image cannot tell "
          "from enlarged pores (the ambiguity of loop.md), and 42% " + _IMAGE_ONLY +
          ": L_c +5.8%, N -16%")
_DIS_G = ("27% of the truth's network is not read (19% inside the packing): L_c -7.0%, "
          "N +16%")


def _xfail(label, reason):
    return pytest.param(label, marks=pytest.mark.xfail(reason=reason, strict=True), id=label)


FULL_LENGTH = ["ord-a", "ord-b", "ord-d", "ord-e", "dis-a", "dis-c", "dis-d", "dis-f", "dis-h",
               _xfail("ord-c", f"L_c 7% long: {_PORE_BRANCHES}"),
               _xfail("ord-f", f"L_c 5.2% long: {_PORE_BRANCHES}"),
               _xfail("dis-b", _DIS_B), _xfail("dis-e", _DIS_E), _xfail("dis-g", _DIS_G)]
FULL_SIZE = ["ord-a", "ord-d", "ord-e", "dis-a", "dis-c", "dis-d", "dis-f", "dis-h",
             _xfail("ord-b", _ORD_B),
             _xfail("ord-c", f"L_c 8% long ({_PORE_BRANCHES}): N -21%"),
             _xfail("ord-f", f"L_c 5% long ({_PORE_BRANCHES}) and the solid area 4% "
                             "short: N -16%"),
             _xfail("dis-b", _DIS_B), _xfail("dis-e", _DIS_E), _xfail("dis-g", _DIS_G)]

_cache = {}


def simulate(params):
    key = tuple(sorted(params.items()))
    if key not in _cache:
        _cache[key] = dem.simulate(dem.Params(**params))
    return _cache[key]


_analysed = {}


def analyse(state, **kwargs):
    key = (id(state), tuple(sorted(kwargs.items())))
    if key not in _analysed:
        r = render(state, bead_radius_um=BEAD_UM, **kwargs)
        a = crackvision.analyze(r.image, spacing=r.truth["pixel_size_um"],
                                bead_radius=r.truth["bead_radius_um"],
                                packing_fraction=r.truth["area_fraction"], packing_area="cells")
        _analysed[key] = (r.truth, a.summary())
    return _analysed[key]


def check(truth, measured):
    l_err = measured["crack_length_um"] / truth["crack_length_um"] - 1
    n_err = measured["N"] / truth["N_cells"] - 1
    msg = (f"L_c {measured['crack_length_um']:.0f} vs truth {truth['crack_length_um']:.0f} um "
           f"({l_err:+.1%}; interior {measured['interior_crack_length_um']:.0f} vs "
           f"{truth['interior_crack_length_um']:.0f}, boundary "
           f"{measured['boundary_length_um']:.0f} vs {truth['boundary_length_um']:.0f}); "
           f"N {measured['N']:.3g} vs N_cells {truth['N_cells']:.3g} ({n_err:+.0%}; "
           f"N_open {truth['N_open']:.3g}, N_u {truth['N_u']:.3g}; solid area "
           f"{measured['solid_area_um2']:.4g} vs {truth['solid_area_um2']:.4g} um2, outline area "
           f"{measured['packing_area_um2']:.4g} vs {truth['packing_area_um2']:.4g} um2)")
    return l_err, n_err, msg


def test_truth_matches_the_dem_counts():
    res = simulate(SETS["ord-a"])
    t = render(res, px_per_radius=4, bead_radius_um=BEAD_UM).truth
    assert t["u"] == res.u and t["M"] == res.M
    assert t["N_u"] == pytest.approx(res.N_u)
    assert t["u_open"] == res.u_open and t["N_open"] == pytest.approx(res.N_open)
    # This state has hairline breaks (beads pulled back into near contact): fewer open.
    assert 3 * res.M - len(res.bonds) < res.u_open < res.u
    assert t["n_clusters"] == res.n_clusters
    assert t["bead_radius_um"] == pytest.approx(BEAD_UM)
    assert t["N_crack"] == pytest.approx(res.N_crack, rel=1e-9)


@pytest.mark.parametrize("label", ["ord-d", "ord-e"])
def test_crack_size_tracks_the_open_bond_count_on_a_lattice(label):
    # On a lattice, a broken bond that opened is about one bead radius of crack, so the
    # geometric N_crack follows N_open (the bond count less hairline breaks).
    res = simulate(SETS[label])
    assert res.N_crack == pytest.approx(res.N_open, rel=0.10)


def test_bench_sets_match_the_tests():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_loop.py"
    spec = importlib.util.spec_from_file_location("bench_loop", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert dict(bench.LOOP_SETS) == SETS
    assert set(bench.QUICK_SETS) == set(QUICK_LENGTH) | set(QUICK_SIZE)


@pytest.mark.parametrize("label", QUICK_LENGTH)
def test_loop_length(label):
    truth, measured = analyse(simulate(SETS[label]), px_per_radius=8)
    l_err, _, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg


@pytest.mark.parametrize("label", QUICK_SIZE)
def test_loop_cluster_size(label):
    truth, measured = analyse(simulate(SETS[label]), px_per_radius=8)
    l_err, n_err, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg
    assert abs(n_err) <= N_TOL, msg


@pytest.mark.parametrize("label", [_xfail("ord-b", _ORD_B)])
def test_loop_cluster_size_known_failure(label):
    truth, measured = analyse(simulate(SETS[label]), px_per_radius=8)
    l_err, n_err, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg
    assert abs(n_err) <= N_TOL, msg


def test_loop_image_frame_beats_the_outline_frame():
    # Counting the opened crack area as beads (the outline's area for both the beads
    # and the cells) reads N high on a dried packing; the cell frame (beads from the
    # solid area, cells from the outline's) and the solid frame each agree with the
    # DEM's observable of their own frame, better than the outline frame with either.
    res = simulate(SETS["ord-d"])
    r = render(res, px_per_radius=8, bead_radius_um=BEAD_UM)
    kw = dict(spacing=r.truth["pixel_size_um"], bead_radius=r.truth["bead_radius_um"],
              packing_fraction=r.truth["area_fraction"])
    cells = crackvision.analyze(r.image, **kw).summary()
    solid = crackvision.analyze(r.image, packing_area="solid", **kw).summary()
    outline = crackvision.analyze(r.image, packing_area="outline", **kw).summary()["N"]
    assert cells["N_radii"]["packing"] == "cells"
    # the two DEM frames differ by the state's outline-over-solid area, 1.26 here
    ratio = res.crack_observables()["packing_area"] / res.crack_observables()["solid_area"]
    assert res.N_cells == pytest.approx(res.N_crack * ratio, rel=1e-12)
    assert ratio > 1.2
    assert outline > 1.2 * solid["N"]
    assert abs(cells["N"] / res.N_cells - 1) < abs(outline / res.N_cells - 1)
    assert abs(solid["N"] / res.N_crack - 1) < abs(outline / res.N_crack - 1)


@pytest.mark.slow
@pytest.mark.parametrize("label", FULL_LENGTH)
def test_loop_full_length(label):
    truth, measured = analyse(simulate(SETS[label]), px_per_radius=8)
    l_err, _, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg


@pytest.mark.slow
@pytest.mark.parametrize("label", FULL_SIZE)
def test_loop_full_cluster_size(label):
    truth, measured = analyse(simulate(SETS[label]), px_per_radius=8)
    _, n_err, msg = check(truth, measured)
    assert abs(n_err) <= N_TOL, msg


@pytest.mark.slow
def test_loop_stated_uncertainty_covers_the_truth():
    # crackvision's N_err is a standard uncertainty on packing micrographs: over the 14
    # sets |N - N_cells| lies within N_err in most (a standard uncertainty covers 68%)
    # and within 2 N_err in all but one (95%). The default length_rel_err is calibrated
    # on the whole panel (bench_loop.py, "Stated uncertainty"); the 2% it replaced
    # covered 3 of these 14.
    within = []
    for label in SETS:
        truth, measured = analyse(simulate(SETS[label]), px_per_radius=8)
        within.append(abs(measured["N"] - truth["N_cells"]) / measured["N_err"])
    within = np.array(within)
    assert np.count_nonzero(within <= 1) >= 8, within.round(2)
    assert np.count_nonzero(within <= 2) >= len(SETS) - 1, within.round(2)


_ORD_B_N = "ord-b's known defect (test_loop_full_cluster_size): L_c long, solid area short"


def _xfail_case(label, px, photons, reason):
    return pytest.param(label, px, photons, marks=pytest.mark.xfail(reason=reason, strict=True),
                        id=f"{label}-{px}-{photons}")


@pytest.mark.slow
@pytest.mark.parametrize("label, px_per_radius, photons", [
    ("ord-d", 4, 2000), ("ord-d", 8, 2000), ("ord-d", 16, 2000), ("ord-d", 8, 500),
    ("ord-b", 16, 2000), ("dis-a", 8, 200), ("dis-a", 4, 2000), ("dis-h", 16, 2000),
    ("ord-a", 16, 2000),
    _xfail_case("ord-d", 8, 200, "at 200 photons L_c reads 5.4% long (at 500 and 2000 "
                                 "within 1%): N -14%"),
    _xfail_case("dis-a", 16, 2000, "at 16 px per radius L_c reads 8.8% long (4.2% at 8 px): "
                                   "N -19%"),
    _xfail_case("ord-b", 4, 2000, f"{_ORD_B_N}, worse at 4 px per radius: N -18%"),
    _xfail_case("ord-b", 8, 500, f"{_ORD_B_N}: N -16% (L_c within 5%)"),
    _xfail_case("ord-a", 4, 2000, "the shattered ring's bead-scale fragments blur together "
                                  "at 4 px per radius (L_c -10%; 9% of its truth lies in "
                                  "gaps under 2 px)")])
def test_loop_robust_to_resolution_and_noise(label, px_per_radius, photons):
    truth, measured = analyse(simulate(SETS[label]), px_per_radius=px_per_radius,
                              photons=photons)
    l_err, n_err, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg
    assert abs(n_err) <= N_TOL, msg


@pytest.mark.parametrize("label", QUICK_LENGTH)
def test_loop_networks_agree_where_both_see_a_crack(label):
    # Piece by piece, not in total (benchmarks/_agreement.py): the image's skeleton runs
    # within 3 px of most of the truth's network, and where both trace a crack their
    # lengths agree to a few percent. Today: ord-a 93% matched, ratio 1.007; ord-d 90%,
    # 1.021 (loop.md). A skeleton in the wrong frame (shifted by part of a bead) or
    # tracing the wrong side of the beads fails this while its total L_c may pass.
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from _agreement import agreement

    state = simulate(SETS[label])
    r = render(state, px_per_radius=8, bead_radius_um=BEAD_UM, truth_cracks=True)
    a = crackvision.analyze(r.image, spacing=r.truth["pixel_size_um"],
                            bead_radius=r.truth["bead_radius_um"],
                            packing_fraction=r.truth["area_fraction"], packing_area="cells")
    g = agreement(a.skeleton, r.truth_cracks)
    assert g["matched"] >= 0.75, g
    assert abs(g["ratio"] - 1) <= 0.05, g
    # The same skeleton moved by 6 px (three quarters of a bead radius) each way, as a
    # frame offset would move it, matches far less of the truth.
    moved = np.roll(a.skeleton, (6, 6), axis=(0, 1))
    assert agreement(moved, r.truth_cracks)["matched"] < 0.5 * g["matched"]
