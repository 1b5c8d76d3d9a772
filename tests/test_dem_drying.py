"""Drying runs: limits worked out by hand, hard cases, events, determinism, invariance."""

import math

import numpy as np
import pytest

from dem import Params, simulate
from dem.drying import drying_schedule
from dem.params import params_from_dimensional


def test_phi_one_breaks_nothing_and_nothing_moves():
    r = simulate(Params(phi=1.0, delta_hat=0.1, friction=0.05, disk_radius=5))
    assert (r.M, r.bonds_initial, r.bonds_intact, len(r.events)) == (91, 240, 240, 0)
    np.testing.assert_array_equal(r.positions, r.initial_positions)
    assert r.u == 33 and r.n_clusters == 1
    assert r.N_u == pytest.approx(12 * 91 ** 2 / 33 ** 2)  # 91.3 (model.md section 6)


def test_zero_friction_is_affine_and_breaks_nothing_even_at_phi_8_5():
    p = Params(phi=8.5, delta_hat=0.1, friction=0.0, disk_radius=3)
    r = simulate(p)
    assert r.bonds_intact == r.bonds_initial == 90 and len(r.events) == 0
    # Uniform shrinkage: every bond sits at delta_eq(rho_dry) = delta_hat * Phi**(-m).
    i, j = r.bonds.T
    delta = r.radii[i] + r.radii[j] - np.linalg.norm(r.positions[i] - r.positions[j], axis=1)
    np.testing.assert_allclose(delta, 0.1 * 8.5 ** -2.25, rtol=1e-5)
    np.testing.assert_allclose(r.radii, 8.5 ** (-1 / 3), rtol=1e-14)


def test_fixed_coarse_steps_break_bonds_that_adaptive_drying_keeps():
    # model.md section 8: 20 equal radius steps of 0.026 shrink each overlap by 0.051,
    # far more than delta_eq late in drying (3e-3 at rho = 0.6): bonds pass contact in
    # one step and, exerting no force there, are lost even without friction.
    coarse = Params(phi=8.5, delta_hat=0.1, friction=0.0, disk_radius=3, schedule="radius",
                    n_steps=20, max_overlap_step=1e6)
    assert len(drying_schedule(coarse)) == 20
    assert simulate(coarse).bonds_intact < 90


def test_schedule_is_volume_linear_and_capped_by_delta_eq():
    p = Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=1, n_steps=50,
               max_overlap_step=0.1)
    rho = np.concatenate([[1.0], drying_schedule(p)])
    assert rho[-1] == p.rho_dry and np.all(np.diff(rho) < 0)
    drop = -np.diff(rho)
    cap = 0.5 * 0.1 * 0.1 * rho[:-1] ** 6.75
    # d_rho <= max_overlap_step * delta_eq(rho) / 2 (two beads shrink, overlap drops 2 d_rho).
    assert np.all(drop <= cap * (1 + 1e-9))
    capped = drop > cap * (1 - 1e-9)
    assert capped.any() and (~capped).any()
    # Where the cap is not active the volume steps are exactly (1 - 1/Phi)/n_steps.
    dv = -np.diff(rho ** 3)[~capped]
    np.testing.assert_allclose(dv[:-1], 0.5 / 50, rtol=1e-9)


def test_friction_far_above_bond_strength_breaks_every_bond_in_index_order():
    # Bond strength <= 0.272 sqrt(0.1) = 0.086 per bond, six bonds per bead: f_fr = 10
    # holds every bead in place. Spacing 1.9 then loses contact at rho = 0.95 exactly,
    # all bonds at once (an exact tie broken by bond index).
    p = Params(phi=2.0, delta_hat=0.1, friction=10.0, disk_radius=3)
    r = simulate(p)
    assert r.bonds_intact == 0 and r.n_clusters == r.M == 37
    np.testing.assert_array_equal(r.positions, r.initial_positions)
    np.testing.assert_array_equal(r.events["bond"].to_numpy(), np.arange(r.bonds_initial))
    assert r.events["rho"].nunique() == 1
    rho_break = r.events["rho"].iloc[0]
    sched = np.concatenate([[1.0], drying_schedule(p)])
    k = int(np.searchsorted(-sched, -0.95))  # first increment at or below rho = 0.95
    assert rho_break == sched[k] and sched[k - 1] > 0.95 >= rho_break


def test_event_modes_agree_in_the_stuck_limit():
    # Stuck beads at spacing 1.9: every bond loses contact at rho = 0.95 exactly. ``one``
    # and ``batch`` break them all at the first increment at or below 0.95 (same final
    # state, same events); ``bisection`` places that break within its tolerance of 0.95.
    kw = dict(phi=2.0, delta_hat=0.1, friction=10.0, disk_radius=2)
    runs = {ev: simulate(Params(**kw, events=ev)) for ev in ("one", "batch", "bisection")}
    one, batch, bis = runs["one"], runs["batch"], runs["bisection"]
    for r in runs.values():
        assert r.bonds_intact == 0
        np.testing.assert_array_equal(r.positions, r.initial_positions)
    sched = np.concatenate([[1.0], drying_schedule(Params(**kw))])
    first_below = sched[np.searchsorted(-sched, -0.95)]
    assert (one.events["rho"] == first_below).all() and (batch.events["rho"] == first_below).all()
    assert one.events.equals(batch.events)  # exact tie: index order in both modes
    assert sorted(bis.events["bond"]) == list(range(one.bonds_initial))
    rho_bis = bis.events["rho"].iloc[0]
    assert 0.95 - 1e-3 * 0.1 <= rho_bis <= 0.95 and first_below < 0.95 - 1e-3 * 0.1
    np.testing.assert_array_equal(bis.intact, one.intact)


def test_max_tension_breaks_earlier_than_contact_loss():
    # Stuck beads: delta = 2 rho - 1.9 falls below delta_eq/3 before reaching 0.
    a = simulate(Params(phi=2.0, delta_hat=0.1, friction=10.0, disk_radius=1))
    b = simulate(Params(phi=2.0, delta_hat=0.1, friction=10.0, disk_radius=1,
                        criterion="max_tension"))
    assert b.events["rho"].max() > a.events["rho"].max()
    rho = b.events["rho"].iloc[0]
    assert 2 * rho - 1.9 < 0.1 * rho ** 6.75 / 3
    assert (b.events["stretch"] > 2 / 3).all() and (a.events["stretch"] >= 1).all()


HARD = [
    dict(delta_hat=1e-3),
    dict(delta_hat=0.5),
    dict(phi=20.0),
    dict(friction=1e-4),
    dict(friction=0.0, phi=20.0, delta_hat=0.5),
    dict(disk_radius=None, beads=1),
    dict(disk_radius=None, beads=2, disordered=True, polydispersity=0.0),
]


@pytest.mark.parametrize("change", HARD, ids=[str(h) for h in HARD])
def test_hard_cases_finish_with_finite_results(change):
    kw = dict(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=2)
    kw.update(change)
    r = simulate(Params(**kw))
    s = r.summary()
    assert np.all(np.isfinite(r.positions)) and np.all(np.isfinite(r.radii))
    assert s["converged"]
    # The event log and the bond state are kept apart: every logged bond is broken,
    # once, and every broken bond is logged.
    broken = np.flatnonzero(~r.intact)
    assert sorted(r.events["bond"]) == broken.tolist()
    assert s["bonds_intact"] == s["bonds_initial"] - len(r.events)
    # Dry radii are the wet ones times rho_dry = phi**(-1/3).
    np.testing.assert_allclose(r.radii, r.wet_radii * kw["phi"] ** (-1 / 3), rtol=1e-12)
    assert math.isfinite(s["N_u"]) and s["N_u"] > 0


def test_two_free_beads_dry_to_delta_eq():
    r = simulate(Params(phi=8.5, delta_hat=0.1, friction=0.0, beads=2, disordered=True,
                        polydispersity=0.0))
    assert r.M == 2 and r.bonds_intact == 1
    d = np.linalg.norm(r.positions[0] - r.positions[1])
    assert 2 * 8.5 ** (-1 / 3) - d == pytest.approx(0.1 * 8.5 ** -2.25, rel=1e-6)


def test_same_inputs_same_outputs_bit_for_bit():
    p = Params(phi=2.0, delta_hat=0.1, friction=0.03, disk_radius=4)
    a, b = simulate(p), simulate(p)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.intact, b.intact)
    assert a.events.equals(b.events) and a.iterations == b.iterations
    assert 0 < len(a.events) < a.bonds_initial  # a run that actually cracks


@pytest.mark.parametrize("scale", [(1.0, 1.0), (3.7, 0.013), (1e-3, 250.0)])
def test_dimensional_invariance(scale):
    # Rescaling gamma by a and R_wet (and R_dry) by b at fixed groups: K_wet ~ a/b,
    # F_fr ~ a*b. The run must see the same groups and so break the same bonds.
    a, b = scale
    gamma, R = 0.072 * a, 40e-6 * b
    K = 8 * math.pi * gamma / (3 * 0.1 * R)
    p = params_from_dimensional(gamma=gamma, K_wet=K, R_wet=R, R_dry=R / 2 ** (1 / 3),
                                F_fr=0.03 * 2 * math.pi * gamma * R, disk_radius=4)
    r = simulate(p)
    ref = simulate(Params(phi=2.0, delta_hat=0.1, friction=0.03, disk_radius=4))
    assert p.delta_hat == pytest.approx(0.1, rel=1e-13) and p.phi == pytest.approx(2, rel=1e-13)
    cols = ["step", "bond", "i", "j"]
    assert r.events[cols].equals(ref.events[cols])
    np.testing.assert_allclose(r.events["rho"], ref.events["rho"], rtol=1e-9)
    assert r.u == ref.u


def test_observer_sees_every_increment():
    frames = []
    p = Params(phi=2.0, delta_hat=0.1, friction=0.03, disk_radius=2)
    r = simulate(p, observer=frames.append)
    n = len(drying_schedule(p))
    assert [f["step"] for f in frames] == list(range(n + 1))
    keys = {"step", "rho", "positions", "radii", "bonds", "intact", "u", "events_so_far"}
    assert all(keys <= set(f) for f in frames)
    assert frames[-1]["u"] == r.u and frames[-1]["events_so_far"] == len(r.events)
    assert frames[0]["rho"] == 1.0 and frames[-1]["rho"] == p.rho_dry
    np.testing.assert_array_equal(frames[-1]["positions"], r.positions)


def test_progress_bar_is_drawn_on_stderr_and_changes_nothing(capsys):
    p = Params(phi=1.5, delta_hat=0.1, friction=0.03, disk_radius=1)
    quiet = simulate(p)
    assert capsys.readouterr().err == ""
    shown = simulate(p, progress=True)
    err = capsys.readouterr().err
    assert "drying" in err and f"/{len(drying_schedule(p))}" in err
    np.testing.assert_array_equal(shown.positions, quiet.positions)


def test_disordered_packing_same_seed_same_packing():
    from dem.drying import build_packing

    p = Params(phi=2.0, delta_hat=0.1, friction=0.05, beads=120, disordered=True, seed=4)
    a, b = build_packing(p), build_packing(p)
    c = build_packing(p.replace(seed=5))
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.bonds, b.bonds)
    assert a.n_beads == 120 and not np.array_equal(a.radii, c.radii)
    assert 0.85 < a.radii.min() and a.radii.max() < 1.15
    i, j = a.bonds.T
    delta = a.radii[i] + a.radii[j] - np.linalg.norm(a.positions[i] - a.positions[j], axis=1)
    assert np.all(delta > 0) and np.all(i < j)
    assert np.std(a.radii) > 0.02  # polydisperse
    # Bonded and relaxed without friction: a bond's force vanishes at delta = delta_hat,
    # so the typical (median) bond sits there; frustration moves the mean by under 1%.
    assert np.median(delta) == pytest.approx(0.1, rel=1e-3)
    assert delta.mean() == pytest.approx(0.1, rel=0.01)
    # Connected: one cluster before drying.
    from dem.result import cluster_labels

    assert cluster_labels(a.n_beads, a.bonds, np.ones(len(a.bonds), bool)).max() == 0


def test_disordered_run():
    r = simulate(Params(phi=2.0, delta_hat=0.1, friction=0.03, beads=60, disordered=True,
                        seed=1))
    assert r.M == 60 and r.summary()["converged"]
    assert not np.allclose(r.wet_radii, 1.0)


@pytest.mark.parametrize("option", [dict(predictor="secant"), dict(friction_scaling="radius"),
                                    dict(schedule="radius"), dict(solver="proximal")])
def test_options_in_the_stuck_limit_break_every_bond_at_0_95(option):
    # Whatever the option, beads held by friction (10 or 10 rho, far above any bond
    # force) lose every contact at rho = 0.95: at the first increment of the option's
    # own schedule at or below 0.95.
    p = Params(phi=2.0, delta_hat=0.1, friction=10.0, disk_radius=2, **option)
    r = simulate(p)
    assert r.summary()["converged"] and r.bonds_intact == 0
    sched = np.concatenate([[1.0], drying_schedule(p)])
    assert (r.events["rho"] == sched[np.searchsorted(-sched, -0.95)]).all()


def test_secant_predictor_changes_the_start_not_the_answer():
    # The predictor only moves the solver's starting point; the anchored problem is the
    # same, so a cracking run ends in the same bond state, in fewer iterations.
    kw = dict(phi=2.0, delta_hat=0.1, friction=0.03, disk_radius=4)
    a, b = simulate(Params(**kw)), simulate(Params(**kw, predictor="secant"))
    assert len(a.events) > 0
    np.testing.assert_array_equal(a.intact, b.intact)
    assert b.iterations < a.iterations


def test_radius_scaled_friction_cracks_less():
    # F_fr ~ rho lowers the threshold as beads dry (by 21% at rho_dry): beads slide
    # sooner and fewer bonds are pulled apart (72 of 156 intact against 54).
    a = simulate(Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=4))
    b = simulate(Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=4,
                        friction_scaling="radius"))
    assert b.bonds_intact > a.bonds_intact + 0.05 * a.bonds_initial


@pytest.mark.parametrize("radius, friction", [(3, 0.05), (4, 0.03)])
def test_fista_and_plain_proximal_runs_end_in_the_same_bond_state(radius, friction):
    kw = dict(phi=2.0, delta_hat=0.1, friction=friction, disk_radius=radius)
    a = simulate(Params(**kw))
    b = simulate(Params(**kw, solver="proximal"))
    assert len(a.events) > 0
    np.testing.assert_array_equal(a.intact, b.intact)
    assert a.iterations < b.iterations
