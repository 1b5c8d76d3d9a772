"""The loop: simulate -> render -> analyse. crackvision against the renderer's truth and the DEM.

Bounds (issue 4): crackvision's ``L_c`` within 5% of the renderer's geometric truth, its
``N`` within 15% of the DEM's ``N_u = 12 M^2/u^2``. A quick subset runs by default; the
full set (ordered and disordered, ``N_u`` from about 5 up) and the robustness checks
(4, 8, 16 px per bead radius, high noise) are ``slow``. ``benchmarks/bench_loop.py``
prints the whole table.
"""

import math

import numpy as np
import pytest

import dem
from dem.render import render

crackvision = pytest.importorskip("crackvision")

L_TOL, N_TOL = 0.05, 0.15
BEAD_UM = 25.0

QUICK = [dict(phi=2.0, delta_hat=0.1, friction=0.02, disk_radius=13),
         dict(phi=8.5, delta_hat=0.3, friction=0.003, disk_radius=13)]
FULL = QUICK + [
    dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=13),
    dict(phi=2.0, delta_hat=0.1, friction=0.007, disk_radius=16),
    dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=13, disordered=True),
    dict(phi=4.0, delta_hat=0.1, friction=0.005, disk_radius=13, disordered=True),
]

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
                                bead_radius=r.truth["bead_radius_um"])
        _analysed[key] = (r.truth, a.summary())
    return _analysed[key]


def check(truth, measured):
    l_err = measured["crack_length_um"] / truth["crack_length_um"] - 1
    n_err = measured["N"] / truth["N_u"] - 1
    msg = (f"L_c {measured['crack_length_um']:.0f} vs truth {truth['crack_length_um']:.0f} um "
           f"({l_err:+.1%}; interior {measured['interior_crack_length_um']:.0f} vs "
           f"{truth['interior_crack_length_um']:.0f}, boundary "
           f"{measured['boundary_length_um']:.0f} vs {truth['boundary_length_um']:.0f}); "
           f"N {measured['N']:.3g} vs N_u {truth['N_u']:.3g} ({n_err:+.0%})")
    return l_err, n_err, msg


def test_truth_matches_the_dem_counts():
    res = simulate(QUICK[0])
    t = render(res, px_per_radius=4, bead_radius_um=BEAD_UM).truth
    assert t["u"] == res.u and t["M"] == res.M
    assert t["N_u"] == pytest.approx(res.N_u)
    assert t["n_clusters"] == res.n_clusters
    assert t["bead_radius_um"] == pytest.approx(BEAD_UM)


@pytest.mark.xfail(reason="crackvision (06b5ecd) joins crack ends by straight skeleton "
                          "segments across intact clusters and adds branches where no bond "
                          "broke, so its L_c runs 6-17% long on ordered packings; see the "
                          "issue 4 report and benchmarks/results/loop.md", strict=False)
@pytest.mark.parametrize("params", QUICK, ids=lambda p: f"phi{p['phi']}-f{p['friction']}")
def test_loop_length(params):
    truth, measured = analyse(simulate(params), px_per_radius=8)
    l_err, _, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg


@pytest.mark.xfail(reason="N from L_c and N_u = 12 M^2/u^2 count different things: "
                          "crackvision's N weighs the packing outline fully where u weighs "
                          "it half (N low when the outline is much of L_c), and u counts "
                          "every broken bond, also lone or closed ones no image shows "
                          "(N_u low); see benchmarks/results/loop.md", strict=False)
@pytest.mark.parametrize("params", QUICK, ids=lambda p: f"phi{p['phi']}-f{p['friction']}")
def test_loop_cluster_size(params):
    truth, measured = analyse(simulate(params), px_per_radius=8)
    _, n_err, msg = check(truth, measured)
    assert abs(n_err) <= N_TOL, msg


@pytest.mark.slow
@pytest.mark.parametrize("params", FULL, ids=lambda p: "-".join(f"{k}{v}" for k, v in p.items()))
def test_loop_full(params):
    truth, measured = analyse(simulate(params), px_per_radius=8)
    l_err, n_err, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL and abs(n_err) <= N_TOL, msg


@pytest.mark.slow
@pytest.mark.parametrize("px_per_radius, photons", [(4, 2000), (8, 2000), (16, 2000), (8, 150)])
def test_loop_robust_to_resolution_and_noise(px_per_radius, photons):
    truth, measured = analyse(simulate(QUICK[0]), px_per_radius=px_per_radius, photons=photons)
    l_err, _, msg = check(truth, measured)
    assert abs(l_err) <= L_TOL, msg
    assert math.isfinite(measured["N"]) and np.isfinite(truth["crack_length_um"])
