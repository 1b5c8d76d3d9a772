"""``dem.simulate``'s keyword contract: argument checks with their one-line messages,
the numba thread setting restored, the checkpoint cadence, and the reported wall time.

Mutation testing (benchmarks/mutation.py) found these unpinned: the drying tests call
``simulate`` with good arguments and look only at the physics.
"""

import time

import numba
import pytest

import dem
import dem.drying

#: 19 beads, 100 increments: a run takes milliseconds.
SMALL = dem.Params(phi=1.5, delta_hat=0.1, friction=0.05, disk_radius=2)
N_THREADS = numba.config.NUMBA_NUM_THREADS


@pytest.mark.parametrize("kwargs, message", [
    ({"relaxation": "fast"}, "relaxation must be 'local' or 'global', got 'fast'"),
    ({"checkpoint_every": 0}, "checkpoint_every must be an integer >= 1, got 0"),
    ({"checkpoint_every": -2}, "checkpoint_every must be an integer >= 1, got -2"),
    ({"checkpoint_every": 1.5}, "checkpoint_every must be an integer >= 1, got 1.5"),
    ({"checkpoint_every": True}, "checkpoint_every must be an integer >= 1, got True"),
    ({"threads": 0}, f"threads must be an integer in 1..{N_THREADS}, got 0"),
    ({"threads": N_THREADS + 1},
     f"threads must be an integer in 1..{N_THREADS}, got {N_THREADS + 1}"),
    ({"threads": 1.0}, f"threads must be an integer in 1..{N_THREADS}, got 1.0"),
])
def test_bad_keywords_raise_one_message_naming_them(kwargs, message):
    with pytest.raises(ValueError) as err:
        dem.simulate(SMALL, **kwargs)
    assert str(err.value) == message


def test_params_must_be_a_params_object():
    with pytest.raises(ValueError) as err:
        dem.simulate({"phi": 2.0})
    assert str(err.value) == "params must be a dem.Params, got dict"


def test_every_thread_count_up_to_numbas_runs_and_the_setting_is_restored():
    before = numba.get_num_threads()
    ref = dem.simulate(SMALL)
    for threads in (N_THREADS, None):
        r = dem.simulate(SMALL, threads=threads)
        assert r.u == ref.u and (r.positions == ref.positions).all()
        assert numba.get_num_threads() == before


@pytest.mark.parametrize("every", [None, 1, 40])
def test_checkpoints_are_written_every_k_increments_and_at_the_end(tmp_path, monkeypatch,
                                                                    every):
    saved = []
    real = dem.drying._checkpoint.save
    monkeypatch.setattr(dem.drying._checkpoint, "save",
                        lambda path, run, k, elapsed: (saved.append(k),
                                                       real(path, run, k, elapsed)))
    kw = {} if every is None else {"checkpoint_every": every}
    r = dem.simulate(SMALL, checkpoint=tmp_path / "ck.npz", **kw)
    n = r.stats["increments"]
    assert n == 100  # the default schedule of 100 volume steps
    # default: every increment; every 40: increments 40, 80 and the last
    assert saved == (list(range(1, n + 1)) if every in (None, 1) else [40, 80, 100])


def test_wall_time_is_the_runs_own():
    t0 = time.perf_counter()
    r = dem.simulate(SMALL)
    assert 0 < r.wall_s <= time.perf_counter() - t0
