"""Params: validation with one-sentence errors naming the parameter; derived values."""

import dataclasses
import math
from fractions import Fraction

import pytest

from dem import Params
from dem.params import params_from_dimensional

BASE = dict(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=13)


def test_defaults_and_derived():
    p = Params(**BASE)
    assert p.m == 9 / 4 and p.events == "one" and p.criterion == "contact_loss"
    assert p.schedule == "volume" and p.solver == "fista"
    assert p.H_eff == pytest.approx(20.0)
    assert Params(**{**BASE, "friction": 0.0}).H_eff == math.inf
    assert p.rho_dry == pytest.approx(2 ** (-1 / 3))
    assert p.delta_eq(0.5) == pytest.approx(0.1 * 0.5 ** 6.75)


def test_frozen():
    p = Params(**BASE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.phi = 3.0
    assert p.phi == 2.0
    q = p.replace(phi=3.0)  # the way to change a field: a new Params
    assert (q.phi, p.phi) == (3.0, 2.0) and q == Params(**{**BASE, "phi": 3.0})


def test_dict_round_trip():
    p = Params(**{**BASE, "events": "batch", "tol": 1e-9})
    assert Params.from_dict(p.to_dict()) == p
    with pytest.raises(ValueError, match="unknown"):
        Params.from_dict({**p.to_dict(), "bogus": 1})


@pytest.mark.parametrize("change, name", [
    (dict(phi=0.99), "phi"),
    (dict(phi=float("nan")), "phi"),
    (dict(delta_hat=0.0), "delta_hat"),
    (dict(delta_hat=1.0), "delta_hat"),
    (dict(delta_hat=-0.1), "delta_hat"),
    (dict(friction=-1e-3), "friction"),
    (dict(friction=float("nan")), "friction"),
    (dict(m=float("inf")), "m"),
    (dict(disk_radius=-1.0), "disk_radius"),
    (dict(disk_radius=None, beads=0), "beads"),
    (dict(disk_radius=None, beads=2.5), "beads"),
    (dict(beads=91), "disk_radius and beads"),
    (dict(disk_radius=None), "disk_radius and beads"),
    (dict(events="all"), "events"),
    (dict(criterion="snap"), "criterion"),
    (dict(schedule="log"), "schedule"),
    (dict(solver="newton"), "solver"),
    (dict(n_steps=0), "n_steps"),
    (dict(max_overlap_step=0.0), "max_overlap_step"),
    (dict(tol=0.0), "tol"),
])
def test_bad_values_raise_one_sentence_naming_the_parameter(change, name):
    with pytest.raises(ValueError) as exc:
        Params(**{**BASE, **change})
    msg = str(exc.value)
    assert name in msg and "\n" not in msg


def test_from_dimensional_inputs():
    # delta_hat = 8 pi gamma / (3 K R), f = F / (2 pi gamma R), Phi = (R_wet/R_dry)^3.
    gamma, K, R = 0.072, 8 * math.pi * 0.072 / (3 * 0.1 * 50e-6), 50e-6
    p = params_from_dimensional(gamma=gamma, K_wet=K, R_wet=R, R_dry=R / 2 ** (1 / 3),
                                F_fr=0.05 * 2 * math.pi * gamma * R, disk_radius=5)
    assert p.delta_hat == pytest.approx(0.1, rel=1e-12)
    assert p.friction == pytest.approx(0.05, rel=1e-12)
    assert p.phi == pytest.approx(2.0, rel=1e-12)


# Each rule's exact one-line message, and the values just inside every bound.
MESSAGES = [
    (dict(phi="abc"), "phi must be a number, got 'abc'"),
    (dict(phi=float("inf")), "phi must be finite, got inf"),
    (dict(phi=0.5), "phi must be >= 1.0, got 0.5"),
    (dict(delta_hat=0.0), "delta_hat must be > 0.0, got 0.0"),
    (dict(delta_hat=1.0), "delta_hat must be < 1.0, got 1.0"),
    (dict(friction=-1.0), "friction must be >= 0.0, got -1.0"),
    (dict(m=-0.5), "m must be >= 0.0, got -0.5"),
    (dict(disk_radius=-2.0), "disk_radius must be >= 0.0, got -2.0"),
    (dict(disk_radius=None, beads=0), "beads must be >= 1, got 0"),
    (dict(disk_radius=None, beads=2.5), "beads must be an integer, got 2.5"),
    (dict(disk_radius=None, beads=True), "beads must be an integer, got True"),
    (dict(beads=7), "give exactly one of disk_radius and beads"),
    (dict(disordered=1), "disordered must be True or False, got 1"),
    (dict(seed=-1), "seed must be >= 0, got -1"),
    (dict(seed=1.5), "seed must be an integer, got 1.5"),
    (dict(polydispersity=0.6), "polydispersity must be <= 0.5, got 0.6"),
    (dict(polydispersity=-0.1), "polydispersity must be >= 0.0, got -0.1"),
    (dict(lattice_polydispersity=0.6), "lattice_polydispersity must be <= 0.5, got 0.6"),
    (dict(lattice_polydispersity=-0.1), "lattice_polydispersity must be >= 0.0, got -0.1"),
    (dict(lattice_polydispersity="x"), "lattice_polydispersity must be a number, got 'x'"),
    (dict(site_jitter=0.51), "site_jitter must be <= 0.5, got 0.51"),
    (dict(site_jitter=-0.01), "site_jitter must be >= 0.0, got -0.01"),
    (dict(site_jitter=float("inf")), "site_jitter must be finite, got inf"),
    (dict(preparation="dry"), "preparation must be one of jammed, pendular; got 'dry'"),
    (dict(schedule="log"), "schedule must be one of volume, radius; got 'log'"),
    (dict(n_steps=0), "n_steps must be >= 1, got 0"),
    (dict(max_overlap_step=0.0), "max_overlap_step must be > 0.0, got 0.0"),
    (dict(events="all"), "events must be one of one, batch, bisection; got 'all'"),
    (dict(criterion="snap"), "criterion must be one of contact_loss, max_tension; got 'snap'"),
    (dict(tie_tolerance=-1e-3), "tie_tolerance must be >= 0.0, got -0.001"),
    (dict(tie_tolerance=float("nan")), "tie_tolerance must be finite, got nan"),
    (dict(bisection_tolerance=0.0), "bisection_tolerance must be > 0.0, got 0.0"),
    (dict(solver="newton"), "solver must be one of fista, proximal, fire; got 'newton'"),
    (dict(predictor="linear"), "predictor must be one of none, secant; got 'linear'"),
    (dict(tol=0.0), "tol must be > 0.0, got 0.0"),
    (dict(max_iter=0), "max_iter must be >= 1, got 0"),
    (dict(max_iter=1.5), "max_iter must be an integer, got 1.5"),
    (dict(rebond="yes"), "rebond must be True or False, got 'yes'"),
    (dict(rebond=True), "rebond=True is not implemented yet; broken bonds do not re-form"),
    (dict(friction_scaling="rho"), "friction_scaling must be one of constant, radius; got 'rho'"),
]


@pytest.mark.parametrize("change, message", MESSAGES, ids=[m for _, m in MESSAGES])
def test_each_rule_has_its_exact_message(change, message):
    with pytest.raises(ValueError) as exc:
        Params(**{**BASE, **change})
    assert str(exc.value) == message


@pytest.mark.parametrize("change", [
    dict(phi=1.0), dict(m=0.0), dict(m=0.5), dict(friction=0.0), dict(disk_radius=0.0),
    dict(disk_radius=0.5), dict(disk_radius=None, beads=1), dict(seed=0),
    dict(polydispersity=0.0), dict(polydispersity=0.5), dict(n_steps=1), dict(max_iter=1),
    dict(tie_tolerance=0.0), dict(bisection_tolerance=1e-12), dict(predictor="secant"),
    dict(predictor="none"), dict(friction_scaling="radius"), dict(delta_hat=0.999),
    dict(lattice_polydispersity=0.0), dict(lattice_polydispersity=0.5),
    dict(site_jitter=0.0), dict(site_jitter=0.5), dict(preparation="pendular"),
    dict(preparation="jammed"),
], ids=str)
def test_values_on_or_just_inside_a_bound_are_accepted(change):
    p = Params(**{**BASE, **change})
    for name, value in change.items():
        assert getattr(p, name) == value


def test_fields_are_normalised_to_their_types():
    # Integers given for float fields become floats, integral floats for integer
    # fields become ints: the catalog's run keys hash these values.
    p = Params(phi=2, delta_hat=Fraction(1, 10), friction=0, m=2, disk_radius=13,
               polydispersity=0, lattice_polydispersity=0, site_jitter=Fraction(1, 4),
               max_overlap_step=1, tie_tolerance=0, bisection_tolerance=1, tol=1, seed=3.0,
               n_steps=50.0, max_iter=10.0)
    for name in ("phi", "delta_hat", "friction", "m", "disk_radius", "polydispersity",
                 "lattice_polydispersity", "site_jitter", "max_overlap_step", "tie_tolerance", "bisection_tolerance", "tol"):
        assert type(getattr(p, name)) is float, name
    for name in ("seed", "n_steps", "max_iter"):
        assert type(getattr(p, name)) is int, name
    q = Params(phi=2.0, delta_hat=0.1, friction=0.1, beads=61.0)
    assert type(q.beads) is int and q.beads == 61 and q.disk_radius is None


def test_friction_at_scales_with_rho_only_when_asked():
    assert Params(**BASE).friction_at(0.5) == 0.05
    assert Params(**BASE, friction_scaling="radius").friction_at(0.5) == 0.025
    assert Params(**BASE, friction_scaling="radius").friction_at(1.0) == 0.05


def test_unknown_fields_are_all_named_in_order():
    with pytest.raises(ValueError) as exc:
        Params.from_dict({**Params(**BASE).to_dict(), "zeta": 1, "alpha": 2})
    assert str(exc.value) == "unknown Params field(s): alpha, zeta"


def test_from_dimensional_passes_m_and_options_on():
    p = params_from_dimensional(gamma=1.0, K_wet=100.0, R_wet=1.0, R_dry=0.5, F_fr=0.1, m=2.0,
                                disk_radius=3, seed=4)
    assert (p.m, p.disk_radius, p.seed) == (2.0, 3.0, 4)
    assert p.phi == pytest.approx(8.0, rel=1e-12)
    assert p.delta_hat == pytest.approx(8 * math.pi / 300, rel=1e-12)
    assert p.friction == pytest.approx(0.1 / (2 * math.pi), rel=1e-12)


def test_field_help_is_the_first_plain_sentence_of_each_field():
    # The command line's help texts. Expected strings are read off the Params docstring
    # by hand: inline-code and bold markup dropped, continuation lines joined with one
    # space, cut at the first full stop followed by a capital.
    from dem.params import field_help

    helps = field_help()
    # every field documented once (the docstring order groups related fields)
    assert sorted(helps) == sorted(f.name for f in dataclasses.fields(Params))
    assert helps["phi"] == "Shrinkability Phi = R_wet**3 / R_dry**3 [-], >= 1."
    # two lines joined; the second sentence ("Per bead ...") cut
    assert helps["friction"] == ("Static substrate friction threshold "
                                 "f_fr = F_fr / (2*pi*gamma*R_wet) [force], >= 0.")
    # **choice** loses its bold markers, rho**3 (not a bold word) keeps its stars
    assert helps["schedule"] == ("Drying schedule (choice): rho**3 linear in the step count "
                                 "(constant evaporation rate; default) or rho linear.")
    # "i.e. d_rho" is not a sentence end; "Doubling" is
    assert helps["max_overlap_step"] == (
        "Adaptive drying (model.md section 8): one increment may shrink the overlap of a "
        "bond held in place by at most this fraction of the current delta_eq(rho), i.e. "
        "d_rho <= max_overlap_step * delta_eq(rho) / 2 (default 0.1).")
    for name, text in helps.items():
        assert text and "``" not in text and "  " not in text and text == text.strip(), name
