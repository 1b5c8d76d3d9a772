"""Params: validation with one-sentence errors naming the parameter; derived values."""

import dataclasses
import math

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
