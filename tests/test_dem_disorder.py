"""Packing disorder as a seeded input: lattice polydispersity, site jitter, preparation."""

import functools
import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

import dem
from dem.drying import build_packing as _build
from dem.packing import lattice_disk
from dem.params import Params

BASE = dict(phi=2.0, delta_hat=0.1, friction=0.01)
ORDERED = Params(**BASE, disk_radius=9)                   # 301 beads
DISORDERED = Params(**BASE, beads=300, disordered=True)


@functools.lru_cache(maxsize=None)
def build_packing(params):
    """Packings are immutable in these tests: build each once (the suite stays fast)."""
    return _build(params)


def _same(a, b):
    return all(np.array_equal(getattr(a, k), getattr(b, k))
               for k in ("positions", "radii", "bonds"))


def test_zero_disorder_is_todays_lattice_whatever_the_seed():
    want = lattice_disk(9, delta_hat=0.1)
    for seed in (0, 7):
        assert _same(build_packing(ORDERED.replace(seed=seed)), want)
    by_count = build_packing(Params(**BASE, beads=301, seed=3))
    assert _same(by_count, want)


@pytest.mark.parametrize("kw", [dict(lattice_polydispersity=0.05), dict(site_jitter=0.3),
                                dict(preparation="pendular", disordered=True, beads=300)])
def test_same_seed_same_packing_other_seed_differs(kw):
    base = ORDERED if "disordered" not in kw else DISORDERED
    p = base.replace(**kw)
    a, b = build_packing(p), _build(p)  # one cached, one fresh
    assert _same(a, b)
    assert not np.array_equal(build_packing(p.replace(seed=1)).positions, a.positions)


@pytest.mark.parametrize("p", [0.02, 0.1, 0.5])
def test_lattice_radii_mean_one_within_range(p):
    r = build_packing(ORDERED.replace(lattice_polydispersity=p)).radii
    assert r.mean() == pytest.approx(1.0, abs=1e-12)
    # uniform draws rescaled to mean 1: inside [1-p, 1+p] up to that factor (~p/sqrt(3M))
    slack = 3 * p / np.sqrt(3 * len(r))
    assert r.min() >= 1 - p - slack and r.max() <= 1 + p + slack
    # a uniform distribution's std/mean is p/sqrt(3)
    assert r.std() == pytest.approx(p / np.sqrt(3), rel=0.15)


def test_disordered_lattice_keeps_only_touching_lattice_bonds():
    pk = build_packing(ORDERED.replace(lattice_polydispersity=0.1, site_jitter=0.2))
    lattice = {tuple(b) for b in lattice_disk(9, delta_hat=0.1).bonds}
    assert {tuple(b) for b in pk.bonds} < lattice  # a strict subset: some opened
    i, j = pk.bonds.T
    assert (pk.radii[i] + pk.radii[j] - np.hypot(*(pk.positions[i] - pk.positions[j]).T)
            > 0).all()


def _residual_and_move(pk, delta_hat):
    """Largest net force on a bead [force], and the largest move of a tight
    frictionless relaxation from the packing [R_wet]."""
    from dem import _kernels
    from dem.relax import Contacts, relax

    x = pk.positions.copy()
    contacts = Contacts(pk.bonds, np.ones(len(pk.bonds), bool), x, pk.radii)
    force = np.empty_like(x)
    _kernels.csr_forces(x, pk.radii, contacts.indptr, contacts.nbr, contacts.kind,
                        delta_hat, force)
    relax(x, x.copy(), pk.radii, contacts, delta_hat, 0.0, tol=1e-9, max_iter=200_000)
    return np.hypot(*force.T).max(), np.abs(x - pk.positions).max()


@pytest.mark.parametrize("params, move", [(ORDERED.replace(lattice_polydispersity=0.05), 3e-5),
                                          (ORDERED.replace(site_jitter=0.2), 3e-5),
                                          (DISORDERED.replace(preparation="pendular"), 1e-3)])
def test_packing_starts_in_equilibrium(params, move):
    # built to a force residual of 1e-6 (dem._disordered.equilibrate); lattices are
    # stiff, so tightening that to 1e-9 moves beads by about ten times as much (1.3e-5
    # with the scattered lattice, where the solver stopped on its way along the softest
    # mode); a random packing (coordination ~4, near isostatic) has soft modes and moves
    # ~100 times more
    residual, moved = _residual_and_move(build_packing(params), params.delta_hat)
    assert residual <= 1.01e-6 and moved < move


def test_site_jitter_alone_relaxes_back_to_the_lattice():
    # equal beads: the perfect lattice is the bonded equilibrium, so the relaxation
    # undoes the jitter (up to a rigid motion); only bonds it opened are lost
    pk = build_packing(ORDERED.replace(site_jitter=0.1))
    s = dem.packing_stats(pk, 0.1)
    assert s["B"] == 840 and s["overlap_std"] < 1e-3


def test_perfect_lattice_stats_by_hand():
    s = dem.packing_stats(lattice_disk(5, delta_hat=0.1), 0.1)
    # 91 beads, 240 bonds (model.md section 6); every bond at delta_hat
    assert (s["M"], s["B"], s["rattlers"]) == (91, 240, 0)
    assert s["coordination"] == pytest.approx(480 / 91)
    assert s["interior_coordination"] == 6.0 and s["n_interior"] > 0
    assert s["overlap_mean"] == pytest.approx(1.0) and s["overlap_std"] < 1e-12
    assert s["radius_polydispersity"] == 0.0
    assert 0.9 < s["packing_fraction"] < np.pi / (2 * np.sqrt(3)) / 0.95 ** 2
    json.dumps(s)


def test_hull_depth_in_row_blocks_is_the_whole_table():
    # A unit square: depth = distance to the nearest side; blocks of 1 to all rows.
    from scipy.spatial import ConvexHull

    from dem.packing import _hull_depth

    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    pts = np.array([[0.5, 0.5], [0.1, 0.5], [0.5, 0.9], [0.0, 0.3], [0.25, 0.2]])
    eq = ConvexHull(corners).equations
    for chunk in (1, 7, 10**6):
        assert _hull_depth(pts, eq, chunk=chunk) == pytest.approx([0.5, 0.1, 0.1, 0.0, 0.2],
                                                                  abs=1e-12)
    x = lattice_disk(12, delta_hat=0.1).positions
    eq = ConvexHull(x).equations
    whole = -(x @ eq[:, :2].T + eq[:, 2]).max(axis=1)
    assert _hull_depth(x, eq, chunk=1000) == pytest.approx(whole, abs=1e-12)


def test_stats_of_two_lone_beads():
    pk = dem.Packing(np.array([[0.0, 0.0], [5.0, 0.0]]), np.ones(2), np.empty((0, 2), int))
    s = dem.packing_stats(pk, 0.1)
    assert (s["M"], s["B"], s["rattlers"], s["coordination"]) == (2, 0, 2, 0.0)
    assert np.isnan(s["overlap_mean"]) and np.isnan(s["packing_fraction"])


def _unbonded_contacts(pk):
    pairs = cKDTree(pk.positions).query_pairs(2 * pk.radii.max(), output_type="ndarray")
    i, j = pairs.T
    touching = pk.radii[i] + pk.radii[j] - np.hypot(*(pk.positions[i] - pk.positions[j]).T) > 0
    bonded = {tuple(b) for b in pk.bonds}
    return [tuple(sorted(p)) for p in pairs[touching] if tuple(sorted(p)) not in bonded]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_protocol_coordination_and_overlap_in_documented_range(seed):
    jammed = dem.packing_stats(build_packing(DISORDERED.replace(seed=seed)), 0.1)
    pend_pk = build_packing(DISORDERED.replace(seed=seed, preparation="pendular"))
    pendular = dem.packing_stats(pend_pk, 0.1)
    lat = dem.packing_stats(build_packing(ORDERED.replace(seed=seed,
                                                          lattice_polydispersity=0.1)), 0.1)
    assert 3.7 <= jammed["coordination"] <= 4.3        # documented: Params.preparation
    assert 4.0 <= pendular["coordination"] <= 4.6
    assert pendular["B"] > jammed["B"]
    assert 4.6 <= lat["coordination"] <= 5.2           # p = 0.1 at 301 beads
    for s in (jammed, pendular, lat):
        assert s["rattlers"] == 0 and s["overlap_min"] > 0
        assert 0.95 <= s["overlap_mean"] <= 1.02 and s["overlap_max"] < 2.0
    assert _unbonded_contacts(pend_pk) == []            # every contact holds a bridge


@pytest.mark.parametrize("field", ["lattice_polydispersity", "site_jitter"])
@pytest.mark.parametrize("value", [-0.01, 0.51, float("nan")])
def test_out_of_range_disorder_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ORDERED.replace(**{field: value})


def test_unknown_preparation_raises():
    with pytest.raises(ValueError, match="preparation must be one of jammed, pendular"):
        DISORDERED.replace(preparation="loose")


def test_defaults_reproduce_todays_params():
    p = Params(**BASE, disk_radius=3)
    assert (p.lattice_polydispersity, p.site_jitter, p.preparation) == (0.0, 0.0, "jammed")


def test_cli_flags_exist_and_run(capsys):
    from compare.cli import main

    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = capsys.readouterr().out
    for flag in ("--lattice-polydispersity", "--site-jitter", "--preparation"):
        assert flag in text
    assert main(["simulate", "--phi", "1.5", "--delta-hat", "0.1", "--friction", "0.05",
                 "--disk-radius", "4", "--lattice-polydispersity", "0.05",
                 "--site-jitter", "0.1", "--seed", "2", "--json"]) == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert s["M"] == 61 and 4.0 < s["coordination_initial"] < 6.0
    assert main(["simulate", "--phi", "1.5", "--delta-hat", "0.1", "--friction", "0.05",
                 "--beads", "40", "--disordered", "--preparation", "pendular",
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert s["M"] == 40 and s["disordered"]
