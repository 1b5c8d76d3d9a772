"""The loop through a time lapse: simulate -> draw the drying -> read it from the beads.

``compare.drying_reading.read_drying`` reads a time lapse by the simulation's own crack
rule, so its ``N`` is compared with the state's ``N_cells`` directly and its ``L_c``
with the rule's length (``dem.render_time_lapse``'s truth). Bounds: the issue's worst
case, ``|N / N_cells - 1| <= 10%``, and ``|L_c| <= 5%``. A quick subset runs by default
(bench_loop's quick sets that dry in under 70 increments at 8 px per dried radius); the
loop sets at 16 px are ``slow``. ``benchmarks/bench_loop_timelapse.py`` prints the whole
panel.
"""

import pytest

import dem
from compare.drying_reading import read_drying
from test_render_loop import SETS  # the loop sets, by label (bench_loop.LOOP_SETS)

N_TOL, L_TOL = 0.10, 0.05
CADENCE = 5

QUICK = ["ord-a", "ord-e", "dis-h"]


def _loop(params, px_per_radius):
    rec = dem.FrameRecorder(every=CADENCE)
    dem.simulate(dem.Params(**params), observer=rec)
    px_wet = px_per_radius * params["phi"] ** (1 / 3)
    lapse = dem.render_time_lapse(rec.finish(), px_per_wet_radius=px_wet)
    reading = read_drying(lapse.images, px_wet)
    t = lapse.truth
    return (reading.N / t["N_cells"] - 1, reading.crack_length_px / t["crack_length_px"] - 1,
            reading)


@pytest.mark.parametrize("label", QUICK)
def test_a_time_lapse_reads_the_state_s_n_cells_at_8_px(label):
    n_err, l_err, reading = _loop(SETS[label], 8.0)
    assert reading.beads_lost <= 0.02 * reading.beads
    assert abs(l_err) <= L_TOL, f"{label}: L_c {l_err:+.1%}"
    assert abs(n_err) <= N_TOL, f"{label}: N {n_err:+.1%}"


def test_beads_lost_where_cracks_open_are_found_again():
    # dis-f (delta_hat 0.3, few cracks: N_cells 251) loses four of its 583 followed beads
    # on the way at 8 px: two leave their bonded neighbours where a crack opens and are
    # predicted 0.7-1.1 radii off, two sit beside a stronger false ring in the dried
    # frame. Each hole reads as crack: N was 10% low when they were sought within half
    # a radius only (session 26; benchmarks/results/findings.md, session 27).
    n_err, l_err, reading = _loop(SETS["dis-f"], 8.0)
    assert reading.beads_lost == 0
    assert abs(n_err) <= 0.05, f"dis-f: N {n_err:+.1%}"
    assert abs(l_err) <= L_TOL, f"dis-f: L_c {l_err:+.1%}"


@pytest.mark.slow
@pytest.mark.parametrize("label", sorted(SETS))
def test_every_loop_set_reads_within_the_bounds_at_16_px(label):
    n_err, l_err, _ = _loop(SETS[label], 16.0)
    assert abs(l_err) <= L_TOL, f"{label}: L_c {l_err:+.1%}"
    assert abs(n_err) <= N_TOL, f"{label}: N {n_err:+.1%}"


def test_a_compressed_random_packing_with_every_contact_bonded_reads_within_5_percent():
    # The paper's Fig. 1e class at H 4 (Phi 8.5, delta_hat 21/59) on a random packing
    # prepared "pendular", so that every wet contact is a bond and the wet frame shows
    # the bonds exactly. Its wet beads overlap to 1.5 radii apart; before the finder
    # measured room for a weak ring against the packing's own spacing it missed beads
    # there (565 followed where 578 are now), each a hole read as crack, and N read
    # -11.7 % (benchmarks/results/findings.md, sessions 26 and 28); now -3.3 %.
    params = dict(phi=8.5, delta_hat=21 / 59, friction=0.005, disk_radius=13, seed=1,
                  disordered=True, preparation="pendular")
    n_err, l_err, reading = _loop(params, 8.0)
    assert abs(n_err) <= 0.05, f"fig1e-H4-dis pendular: N {n_err:+.1%}"
    assert abs(l_err) <= L_TOL, f"fig1e-H4-dis pendular: L_c {l_err:+.1%}"
