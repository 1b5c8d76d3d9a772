"""The event rule of model.md section 5, pinned on hand-built packings.

A chain of beads on a line, bonded neighbour to neighbour, with friction far above any
bond force so that nothing moves: each bond's overlap is then ``2*rho - d`` with ``d``
its fixed centre distance, and every number below follows from that by hand. The
packing is handed to ``simulate`` in place of the one its parameters describe.
"""

import numpy as np
import pytest

from dem import Params, simulate
from dem.drying import drying_schedule
from _chains import chain


# Coarse, equal radius steps (0.041 each): several bonds pass contact in one increment.
STUCK = dict(phi=2.0, delta_hat=0.1, friction=10.0, beads=4, schedule="radius",
             n_steps=5, max_overlap_step=1e6)


def test_most_overstretched_bond_breaks_first_not_the_lowest_index(with_packing):
    # Centre distances 1.900, 1.904, 1.908: contact is lost at rho = d/2, i.e. 0.950,
    # 0.952, 0.954, all between the first and second increment (rho 0.9587 -> 0.9175).
    # Bond 2 (widest) is then the most overstretched, then bond 1, then bond 0: the
    # reverse of index order.
    with_packing(chain([1.900, 1.904, 1.908]))
    p = Params(**STUCK)
    sched = drying_schedule(p)
    assert sched[0] > 0.954 and sched[1] < 0.950
    r = simulate(p)
    ev = r.events
    assert ev["bond"].tolist() == [2, 1, 0]
    assert (ev["step"] == 2).all() and (ev["rho"] == sched[1]).all()
    # Logged stretch: 1 - delta/delta_eq with delta = 2 rho - d, delta_eq = 0.1 rho^6.75.
    rho = sched[1]
    deq = 0.1 * rho ** 6.75
    expected = [1 - (2 * rho - d) / deq for d in (1.908, 1.904, 1.900)]
    np.testing.assert_allclose(ev["stretch"], expected, rtol=1e-9)
    assert r.bonds_intact == 0
    np.testing.assert_array_equal(r.positions, r.initial_positions)


def test_batch_breaks_the_same_bonds_at_once_in_index_order(with_packing):
    with_packing(chain([1.900, 1.904, 1.908]))
    one = simulate(Params(**STUCK))
    batch = simulate(Params(**STUCK, events="batch"))
    assert batch.events["bond"].tolist() == [0, 1, 2]  # every due bond, as found
    np.testing.assert_array_equal(one.intact, batch.intact)
    np.testing.assert_array_equal(one.positions, batch.positions)
    assert sorted(one.events["bond"]) == sorted(batch.events["bond"])


def test_a_bond_not_yet_past_contact_does_not_break(with_packing):
    # d = 1.99: contact is lost only at rho = 0.995, inside the first increment; d = 1.5
    # keeps its overlap down to rho = 0.75, below rho_dry = 2**(-1/3) = 0.794.
    with_packing(chain([1.99, 1.5]))
    r = simulate(Params(**STUCK))
    assert r.events["bond"].tolist() == [0]
    assert r.intact.tolist() == [False, True]


# Friction between the largest bond tension (at delta = delta_eq/3) and the pull the
# middle bead feels once one of its bonds has broken under max_tension (the tension of
# the other plus the Hertz push of the broken, still-compressed pair): the ends never
# slide, the middle bead slides after the first break. Near rho = 0.94 (delta_eq 0.066):
# largest tension (2/3) sqrt(delta_eq/6) = 0.070, middle after one break 0.105.
TENSION = dict(phi=2.0, delta_hat=0.1, friction=0.09, beads=3, criterion="max_tension")


def test_one_and_batch_part_ways_under_max_tension(with_packing):
    with_packing(chain([1.9, 1.9]))
    one = simulate(Params(**TENSION))
    batch = simulate(Params(**TENSION, events="batch"))
    # Batch: both (tied) bonds are due at one radius and break together; the beads
    # never move.
    assert batch.events["bond"].tolist() == [0, 1]
    assert batch.events["rho"].nunique() == 1
    np.testing.assert_array_equal(batch.positions, batch.initial_positions)
    # One: the exact tie goes to the lower index; the middle bead, pulled by the other
    # bond and pushed by the broken pair's Hertz repulsion, slides towards bead 2, which
    # restores that bond: it breaks only later in the drying.
    ev = one.events
    assert ev["bond"].tolist()[0] == 0
    assert ev["rho"].iloc[0] == batch.events["rho"].iloc[0]
    assert one.positions[1, 0] > one.initial_positions[1, 0]
    assert len(ev) == 1 or ev["rho"].iloc[1] < ev["rho"].iloc[0]
    np.testing.assert_array_equal(one.positions[[0, 2]], one.initial_positions[[0, 2]])


@pytest.mark.parametrize("tie_tolerance, first", [(1e-9, 1), (1e-2, 0)])
def test_tie_tolerance_decides_what_counts_as_a_tie(with_packing, tie_tolerance, first):
    # Bond 1 is wider by 1e-6: its stretch at the break is larger by
    # 1e-6 / delta_eq ~ 1.5e-5. Within a tolerance of 1e-9 that is a real difference
    # and bond 1 breaks first; within 1e-2 the two are tied and the lower index wins.
    with_packing(chain([1.9, 1.9 + 1e-6]))
    r = simulate(Params(**TENSION, events="one", tie_tolerance=tie_tolerance))
    assert r.events["bond"].iloc[0] == first
