"""``dem.drying``'s other paths and its bookkeeping, against independent references.

Mutation testing (benchmarks/mutation.py) found these unpinned: the global relaxation
path (the slow reference of the local one), bisection events, the solver counters in
``Result.stats``, the secant predictor, the FISTA acceleration and the tolerance
handed to the solver. The references are:

- for a chain of beads stuck by friction (nothing moves), the event list by hand: at
  each increment, the bonds past the criterion (``delta = 2 rho - d`` against
  ``delta_eq = delta_hat rho**(3m)``), most overstretched first;
- for the counters, every solver call recorded by a wrapper around the solver, summed
  here.
"""

import numpy as np
import pytest

import dem._local
import dem.drying
from dem import Params, simulate
from dem.drying import drying_schedule
from _chains import chain

STUCK = dict(phi=2.0, delta_hat=0.1, friction=10.0, beads=4, schedule="radius",
             n_steps=6, max_overlap_step=1e6)
GAPS = [1.900, 1.904, 1.908, 1.80]


def hand_events(p, gaps):
    """(step, bond, stretch) of a stuck chain: nothing moves, so each bond's overlap is
    ``2 rho - d``; at each increment the bonds past the criterion break, the most
    stretched first (ties: lower index)."""
    out, broken = [], set()
    for step, rho in enumerate(drying_schedule(p), start=1):
        deq = p.delta_hat * rho ** (3 * p.m)
        due = []
        for b, d in enumerate(gaps):
            delta = 2 * rho - d
            past = delta <= 0 if p.criterion == "contact_loss" else delta < deq / 3
            if past and b not in broken:
                due.append((-(1 - delta / deq), b))
        for neg_s, b in sorted(due):
            out.append((step, b, -neg_s))
            broken.add(b)
    return out


@pytest.mark.parametrize("relaxation", ["global", "local"])
@pytest.mark.parametrize("criterion", ["contact_loss", "max_tension"])
def test_stuck_chain_events_by_hand_on_both_relaxation_paths(with_packing, relaxation,
                                                             criterion):
    with_packing(chain(GAPS))
    p = Params(**STUCK, criterion=criterion)
    r = simulate(p, relaxation=relaxation)
    want = hand_events(p, GAPS)
    assert len(want) >= 3
    assert list(zip(r.events["step"], r.events["bond"])) == [(s, b) for s, b, _ in want]
    np.testing.assert_array_equal(r.events[["i", "j"]].to_numpy(), r.bonds[r.events["bond"]])
    np.testing.assert_allclose(r.events["stretch"], [s for *_, s in want], rtol=1e-9)
    np.testing.assert_array_equal(r.positions, r.initial_positions)


def test_global_and_local_paths_reach_the_same_state_on_a_sliding_packing():
    p = Params(phi=3.0, delta_hat=0.1, friction=0.02, disk_radius=4)
    a, b = simulate(p, relaxation="global"), simulate(p, relaxation="local")
    assert len(a.events) > 10
    assert a.events["bond"].tolist() == b.events["bond"].tolist()
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)


def test_bisection_breaks_at_the_bracketed_contact_loss(with_packing):
    # contact is lost at rho = d/2; bisection brackets it to bisection_tolerance * delta_eq
    with_packing(chain(GAPS))
    p = Params(**STUCK, events="bisection")
    r = simulate(p)
    order = [b for _, b, _ in hand_events(Params(**STUCK), GAPS)]
    assert sorted(r.events["bond"]) == sorted(order)
    for b, rho in zip(r.events["bond"], r.events["rho"]):
        width = p.bisection_tolerance * p.delta_eq(rho)
        assert GAPS[b] / 2 - width <= rho <= GAPS[b] / 2 + 1e-12


class Calls:
    """Every solver report of a run: the global solver and the local event relaxer."""

    def __init__(self, monkeypatch):
        self.reports = []
        solve, local = dem.drying.relax, dem._local.EventRelaxer.relax

        self.options = []

        def solve_rec(*a, **k):
            rep = solve(*a, **k)
            self.reports.append(rep)
            self.options.append(k)
            return rep

        def local_rec(obj, *a, **k):
            rep = local(obj, *a, **k)
            self.reports.append(rep)
            self.options.append(dict(k, event=True))
            return rep

        monkeypatch.setattr(dem.drying, "relax", solve_rec)
        monkeypatch.setattr(dem._local.EventRelaxer, "relax", local_rec)


@pytest.mark.parametrize("max_iter", [200_000, 40])
def test_stats_are_the_sums_over_every_solver_call(monkeypatch, max_iter):
    calls = Calls(monkeypatch)
    p = Params(phi=2.5, delta_hat=0.1, friction=0.02, disk_radius=3, max_iter=max_iter)
    r = simulate(p)
    reps = calls.reports
    # one relaxation of the wet packing, one per increment, one per event ("one")
    assert len(reps) == 1 + r.stats["increments"] + len(r.events)
    assert r.stats["relaxations"] == len(reps)
    assert r.iterations == sum(q.iterations for q in reps)
    assert r.stats["bead_updates"] == sum(q.work for q in reps)
    assert r.stats["max_residual"] == max(q.residual for q in reps)
    n_bad = sum(not q.converged for q in reps)
    assert r.stats["unconverged"] == n_bad
    assert (n_bad == 0) == (max_iter == 200_000)  # 40 iterations are too few somewhere


@pytest.mark.parametrize("relaxation", ["local", "global"])
def test_fista_takes_fewer_iterations_than_plain_proximal_descent(relaxation):
    base = dict(phi=2.5, delta_hat=0.1, friction=0.01, disk_radius=3)
    fista = simulate(Params(**base), relaxation=relaxation)
    plain = simulate(Params(**base, solver="proximal"), relaxation=relaxation)
    assert fista.iterations < 0.5 * plain.iterations
    assert fista.events["bond"].tolist()[:5] == plain.events["bond"].tolist()[:5]


def test_secant_predictor_saves_iterations_and_changes_no_physics():
    base = dict(phi=1.6, delta_hat=0.1, friction=0.005, disk_radius=4)
    none = simulate(Params(**base))
    secant = simulate(Params(**base, predictor="secant"))
    assert secant.iterations < 0.9 * none.iterations
    assert sorted(secant.events["bond"]) == sorted(none.events["bond"])
    np.testing.assert_allclose(secant.positions, none.positions, atol=1e-5)


@pytest.mark.parametrize("relaxation", ["local", "global"])
def test_the_run_tolerance_reaches_the_solver(relaxation):
    base = dict(phi=2.5, delta_hat=0.1, friction=0.02, disk_radius=3)
    tight = simulate(Params(**base), relaxation=relaxation)
    loose = simulate(Params(**base, tol=1e-4), relaxation=relaxation)
    assert loose.iterations < tight.iterations
    assert tight.stats["max_residual"] <= 1e-8 < loose.stats["max_residual"] <= 1e-4


def test_zero_tie_tolerance_still_breaks_exact_ties_lowest_index_first(with_packing):
    # three equal gaps: exactly equal stretches; with no tolerance the largest (all of
    # them) still wins, and the smallest index first
    with_packing(chain([1.9, 1.9, 1.9]))
    r = simulate(Params(**STUCK, tie_tolerance=0.0))
    assert r.events["bond"].tolist() == [0, 1, 2]


@pytest.mark.parametrize("relaxation", ["global", "local"])
@pytest.mark.parametrize("solver", ["fista", "proximal", "fire"])
def test_every_solver_call_gets_the_runs_options(monkeypatch, relaxation, solver):
    # tolerance, iteration cap and acceleration are the run's, for the increments and
    # for every event relaxation on either path (the global path passes the seed beads
    # by keyword, the local relaxer takes them as its second argument)
    calls = Calls(monkeypatch)
    p = Params(phi=2.5, delta_hat=0.1, friction=0.02, disk_radius=3, tol=3e-5,
               max_iter=9000, solver=solver)
    r = simulate(p, relaxation=relaxation)
    assert len(r.events) > 5
    seeded = [k for k in calls.options if k.get("seeds") is not None]
    assert len(seeded) == (len(r.events) if relaxation == "global" else 0)
    assert len(calls.options) == r.stats["relaxations"]
    for k in calls.options:
        assert k["tol"] == 3e-5 and k["max_iter"] == 9000
        assert k["accelerate"] == (solver in ("fista", "fire"))
        # "fire": the increments inertial, every event relaxation by FISTA
        increment = k.get("seeds") is None and not k.get("event")
        assert k.get("inertial", False) == (solver == "fire" and increment)


def test_secant_start_is_the_last_displacement_scaled_by_the_radius_step(monkeypatch):
    # predictor="secant": each increment's solver starts at anchor + d_prev * (drho /
    # drho_prev), d_prev the previous increment's relaxation displacement and drho the
    # radius steps (model.md; _Run.relax_increment). Recorded at every increment call.
    solve = dem.drying.relax
    calls = []

    def rec(x, x0, radii, *a, **k):
        start = x.copy()
        rep = solve(x, x0, radii, *a, **k)
        if k.get("seeds") is None:
            calls.append((start, x0.copy(), x.copy(), radii[0]))
        return rep

    monkeypatch.setattr(dem.drying, "relax", rec)
    p = Params(phi=2.5, delta_hat=0.1, friction=0.02, disk_radius=3, predictor="secant",
               events="one")
    simulate(p, relaxation="local")
    wet = calls[0][3]  # the wet relaxation, at rho = 1
    rhos = [c[3] / wet for c in calls]
    checked = 0
    for prev, cur, k in zip(calls[1:-1], calls[2:], range(2, len(calls))):
        d_prev = prev[2] - prev[1]
        drho_prev, drho = rhos[k - 2] - rhos[k - 1], rhos[k - 1] - rhos[k]
        if drho_prev <= 0 or drho <= 0:
            continue
        np.testing.assert_allclose(cur[0] - cur[1], d_prev * (drho / drho_prev),
                                   rtol=1e-9, atol=1e-15)
        checked += 1
    assert checked > 50
    # the steps are not all equal, so the scaling is seen (the schedule is linear in
    # volume, not in radius)
    steps = -np.diff(rhos[1:])
    assert steps.max() / steps.min() > 1.05


@pytest.mark.parametrize("tolerance", [1e-3, 0.5])
def test_bisection_does_no_relaxation_after_the_events_of_an_increment(monkeypatch,
                                                                       tolerance):
    # events="bisection": an increment with a break brackets the break radius, relaxes
    # there, breaks and re-relaxes (seeded calls on the global path); the next solver
    # call is the next increment's, at a new radius. (With a bracket tolerance wider
    # than the increments, every break is placed at the increment's end: the case
    # where the loop over the bracket must stop at the target itself.)
    solve = dem.drying.relax
    calls = []

    def rec(x, x0, radii, *a, **k):
        calls.append((float(radii[0]), k.get("seeds") is not None))
        return solve(x, x0, radii, *a, **k)

    monkeypatch.setattr(dem.drying, "relax", rec)
    p = Params(phi=2.5, delta_hat=0.1, friction=0.02, disk_radius=3, events="bisection",
               bisection_tolerance=tolerance)
    r = simulate(p, relaxation="global")
    assert len(r.events) > 5
    after_events = [(a, b) for a, b in zip(calls, calls[1:]) if a[1] and not b[1]]
    assert after_events and all(b[0] < a[0] for a, b in after_events)
