"""reproduce's plans as data: today's run lists unchanged, geometries settable."""

from dataclasses import replace

from compare.reproduce.plans import (BASE, DEFAULT_GEOMETRIES, PHYSICAL_GEOMETRIES, PLANS,
                                     finite_size_runs, geometry_runs, seeded, sweep_runs)


def _legacy_geoms(plan):
    # the run list before geometries were data: the lattice once, disordered per seed
    return [{"disordered": False, "seed": 0}] + [{"disordered": True, "seed": s}
                                                 for s in plan.seeds]


def test_default_geometries_run_what_the_plans_ran_before_geometries_were_data():
    # the named plans now sweep PHYSICAL_GEOMETRIES (issue 11); a plan left at the
    # default geometries runs exactly the old list
    for plan in (replace(p, geometries=DEFAULT_GEOMETRIES) for p in PLANS.values()):
        old = [(var, {**BASE, key: v, "disk_radius": plan.disk_radius, **g})
               for var, key, vals in (("H_eff", "friction", plan.frictions),
                                      ("Phi", "phi", plan.phis),
                                      ("delta_hat", "delta_hat", plan.delta_hats))
               for v in vals for g in _legacy_geoms(plan)]
        assert sweep_runs(plan) == old
        assert finite_size_runs(plan) == [{**BASE, "disk_radius": r, **g}
                                          for r in plan.finite_size_radii
                                          for g in _legacy_geoms(plan)]


def test_a_seeded_lattice_runs_at_every_seed():
    plan = replace(PLANS["full"], geometries=(
        {"disordered": False, "polydispersity": 0.05}, {"disordered": True},
        {"disordered": False, "polydispersity": 0.05, "seeded": False}))
    g = geometry_runs(plan)
    assert g[:3] == [{"disordered": False, "polydispersity": 0.05, "seed": s}
                     for s in (1, 2, 3)]
    assert g[3:6] == [{"disordered": True, "seed": s} for s in (1, 2, 3)]
    assert g[6:] == [{"disordered": False, "polydispersity": 0.05, "seed": 0}]
    assert not seeded({"disordered": False}) and seeded({"disordered": True})
    assert not seeded({"disordered": False, "polydispersity": 0.1})  # the default value


def test_the_named_plans_sweep_the_physical_packings_at_every_seed():
    for plan in PLANS.values():
        assert plan.geometries == PHYSICAL_GEOMETRIES
        g = geometry_runs(plan)
        # both geometries are seeded: each runs at every seed of the plan
        assert len(g) == 2 * len(plan.seeds)
        assert {r["seed"] for r in g} == set(plan.seeds)
        assert all(seeded(x) for x in plan.geometries)
