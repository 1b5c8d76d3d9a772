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
    ({"threads": True}, f"threads must be an integer in 1..{N_THREADS}, got True"),
])
def test_bad_keywords_raise_one_message_naming_them(kwargs, message):
    with pytest.raises(ValueError) as err:
        dem.simulate(SMALL, **kwargs)
    assert str(err.value) == message


def test_params_must_be_a_params_object():
    with pytest.raises(ValueError) as err:
        dem.simulate({"phi": 2.0})
    assert str(err.value) == "params must be a dem.Params, got dict"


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


class _Bar:
    """Stands in for tqdm: records what the run tells its progress bar."""

    made = []

    def __init__(self, **kw):
        self.kw, self.updates, self.postfix, self.closed = kw, [], [], False
        _Bar.made.append(self)

    def update(self, n):
        self.updates.append(n)

    def set_postfix(self, **kw):
        self.postfix.append(kw)

    def close(self):
        self.closed = True


def test_progress_bar_counts_increments_and_shows_events_and_u(monkeypatch):
    import tqdm.auto

    _Bar.made = []
    monkeypatch.setattr(tqdm.auto, "tqdm", _Bar)
    frames = []
    r = dem.simulate(SMALL, progress=True, observer=frames.append)
    (bar,) = _Bar.made
    n = r.stats["increments"]
    assert bar.kw == {"total": n, "initial": 0, "unit": "incr", "desc": "drying",
                      "leave": False}
    assert bar.updates == [1] * n and bar.closed
    # after each increment: the events so far and u = 3M - intact bonds, without a
    # redraw of its own (the update does that)
    want = [{"events": f["events_so_far"], "u": f["u"], "refresh": False} for f in frames[1:]]
    assert bar.postfix == want
    assert bar.postfix[-1]["u"] == r.u and bar.postfix[-1]["events"] == len(r.events)


class _Stop(Exception):
    pass


def interrupt(checkpoint, *, at_step):
    """Run SMALL with a checkpoint and stop it (an exception from the observer) when
    increment ``at_step`` is reached: the checkpoint holds the increments before it."""

    def stop_at(frame):
        if frame["step"] == at_step:
            raise _Stop

    with pytest.raises(_Stop):
        dem.simulate(SMALL, checkpoint=checkpoint, observer=stop_at)


def test_a_resumed_run_starts_its_bar_at_the_checkpoint(tmp_path, monkeypatch):
    import tqdm.auto

    ck = tmp_path / "ck.npz"
    interrupt(ck, at_step=30)
    _Bar.made = []
    monkeypatch.setattr(tqdm.auto, "tqdm", _Bar)
    dem.simulate(SMALL, checkpoint=ck, progress=True)
    assert _Bar.made[0].kw["initial"] == 29 and len(_Bar.made[0].updates) == 100 - 29


def test_checkpoints_record_the_time_spent_and_resumes_add_to_it(tmp_path):
    import numpy as np

    ck = tmp_path / "ck.npz"
    t0 = time.perf_counter()
    interrupt(ck, at_step=60)
    spent = time.perf_counter() - t0
    with np.load(ck) as z:
        elapsed = float(z["elapsed_s"])
    assert 0 < elapsed <= spent
    r = dem.simulate(SMALL, checkpoint=ck)
    assert r.wall_s > elapsed


def test_the_run_ends_at_the_dry_radius():
    import numpy as np

    r = dem.simulate(SMALL)
    np.testing.assert_allclose(r.radii, r.wet_radii * SMALL.phi ** (-1 / 3), rtol=1e-12)


def test_phi_one_has_no_increments():
    p = dem.Params(phi=1.0, delta_hat=0.1, friction=0.05, disk_radius=2)
    assert dem.drying.drying_schedule(p).size == 0
    assert dem.simulate(p).stats["increments"] == 0


def test_a_schedule_longer_than_the_increment_cap_is_an_error(monkeypatch):
    n = dem.drying.drying_schedule(SMALL).size
    monkeypatch.setattr(dem.drying, "MAX_INCREMENTS", n)  # exactly n is allowed
    assert dem.drying.drying_schedule(SMALL).size == n
    monkeypatch.setattr(dem.drying, "MAX_INCREMENTS", n - 1)
    with pytest.raises(ValueError) as err:
        dem.drying.drying_schedule(SMALL)
    assert str(err.value) == (f"drying needs more than {n - 1} increments at "
                              "delta_hat=0.1, phi=1.5; raise max_overlap_step")
