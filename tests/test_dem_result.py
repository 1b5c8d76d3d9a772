"""Result: observables by hand, clusters, save/load, summary keys, plot."""

import json

import numpy as np
import pandas as pd
import pytest

import dem
from dem import Params, Result, load_result, simulate
from dem.result import cluster_labels

SIMULATE_KEYS = {"M", "bonds_initial", "bonds_intact", "u", "N_u", "n_clusters",
                 "mean_cluster_size", "events", "iterations", "wall_s", "phi", "delta_hat",
                 "friction", "m", "H_eff"}


def _hand_result():
    # Five beads; bonds 0-1, 1-2 intact, 3-4 intact, 2-3 broken: clusters {0,1,2}, {3,4}.
    bonds = np.array([[0, 1], [1, 2], [2, 3], [3, 4]], dtype=np.int64)
    intact = np.array([True, True, False, True])
    pos = np.arange(10, dtype=float).reshape(5, 2)
    events = pd.DataFrame({"step": [3], "rho": [0.9], "bond": [2], "i": [2], "j": [3],
                           "stretch": [1.2]})
    return Result(params=Params(phi=2, delta_hat=0.1, friction=0.05, beads=5), positions=pos,
                  radii=np.full(5, 0.8), initial_positions=pos, wet_radii=np.ones(5),
                  bonds=bonds, intact=intact, labels=cluster_labels(5, bonds, intact),
                  events=events, iterations=7, wall_s=0.5)


def test_observables_by_hand():
    r = _hand_result()
    assert list(r.labels) == [0, 0, 0, 1, 1]
    assert (r.M, r.bonds_initial, r.bonds_intact) == (5, 4, 3)
    assert r.u == 3 * 5 - 3 == 12
    assert r.N_u == pytest.approx(12 * 25 / 144)
    assert list(r.cluster_sizes) == [3, 2] and r.n_clusters == 2
    assert r.mean_cluster_size == pytest.approx(2.5)
    assert r.mass_weighted_cluster_size == pytest.approx((9 + 4) / 5)


def test_open_u_counts_a_broken_bond_only_where_its_gap_opened():
    r = _hand_result()
    # Beads 2 at (4, 5) and 3 at (6, 7): surface gap 2 sqrt(2) - 1.6 = 1.23, 1.5 radii:
    # an open crack, so u_open == u.
    assert r.u_open == r.u == 12 and r.N_open == pytest.approx(r.N_u)
    # Pull bead 3 back to a gap of 0.1 radii (0.08): a hairline, counted as present.
    e = (r.positions[3] - r.positions[2]) / np.linalg.norm(r.positions[3] - r.positions[2])
    r.positions[3] = r.positions[2] + e * (1.6 + 0.08)
    assert r.u == 12 and r.u_open == 11
    assert r.N_open == pytest.approx(12 * 25 / 121)
    # Just above and just below the threshold (0.25 radii = 0.2).
    for gap, expect in ((0.2 + 1e-9, 12), (0.2 - 1e-9, 11)):
        r.positions[3] = r.positions[2] + e * (1.6 + gap)
        assert r.u_open == expect
    hair = dem.hairline_breaks(r.positions, r.radii, r.bonds, r.intact, open_gap=0.0)
    assert not hair.any()  # open_gap 0: every separated pair is open
    with pytest.raises(ValueError, match="open_gap"):
        dem.hairline_breaks(r.positions, r.radii, r.bonds, r.intact, open_gap=-1)


def test_labels_numbered_by_first_bead():
    bonds = np.array([[0, 3], [1, 2]], dtype=np.int64)
    assert list(cluster_labels(5, bonds, np.array([True, True]))) == [0, 1, 1, 0, 2]
    assert list(cluster_labels(3, np.empty((0, 2), np.int64), np.empty(0, bool))) == [0, 1, 2]


def test_summary_has_the_architecture_keys_and_is_json():
    s = _hand_result().summary()
    assert SIMULATE_KEYS <= set(s)
    json.dumps(s)
    assert s["H_eff"] == pytest.approx(20)


def test_save_and_load_round_trip(tmp_path):
    r = simulate(Params(phi=2.0, delta_hat=0.1, friction=0.03, disk_radius=3))
    path = tmp_path / "run" / "state.npz"
    r.save(path)
    assert [p.name for p in path.parent.iterdir()] == ["state.npz"]  # no temporary left
    back = load_result(path)
    for name in ("positions", "radii", "initial_positions", "wet_radii", "bonds", "intact",
                 "labels"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.params == r.params
    pd.testing.assert_frame_equal(back.events, r.events)
    assert back.summary() == r.summary()
    with np.load(path) as z:  # what the renderer reads
        assert json.loads(str(z["summary_json"]))["u"] == r.u
        assert Params.from_dict(json.loads(str(z["params_json"]))) == r.params


def test_load_missing_file_is_oserror(tmp_path):
    with pytest.raises(OSError):
        load_result(tmp_path / "nope.npz")


def test_plot_returns_axes():
    import matplotlib

    matplotlib.use("Agg")
    ax = _hand_result().plot()
    assert len(ax.collections) == 1
    assert "N_u" in ax.get_title()


def test_public_surface():
    for name in ("Params", "simulate", "Result", "load_result"):
        assert name in dem.__all__ and hasattr(dem, name)
