"""Numba's threads: the threaded solver kernel gives the serial one's result bit for bit
at any thread count, ``simulate(threads=...)`` picks the kernel, and a one-thread run
leaves numba's thread pool unstarted, so processes forked after it can use threads.

Every test that loads a ``parallel=True`` kernel is in this module, so that a fresh
checkout compiles it in one test process (the subprocess tests below come after the
in-process ones and find it in the disk cache).

Fork safety: numba's ``omp`` threading layer (GNU OpenMP) does not survive ``fork``: a
child forked from a process whose pool was started is terminated at its first threaded
loop ("Terminating: fork() called from a process already using GNU OpenMP"). Loading a
compiled ``parallel=True`` function starts the pool, so before the serial kernel every
``simulate`` did, and the local sweep pool's fork server (which runs a warm-up
simulation, then forks its workers) lost every run large enough for threaded loops
(a 7333-bead ``reproduce`` finite-size run) to a dead worker.
"""

import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

import dem
import dem.drying
from dem import _kernels as K
from dem.relax import Contacts, parallel_from, relax

PHYS = dict(phi=2.0, delta_hat=0.1, friction=0.01)
#: 19 beads, 100 increments: a run takes milliseconds.
SMALL = dem.Params(phi=1.5, delta_hat=0.1, friction=0.05, disk_radius=2)
N_THREADS = numba.config.NUMBA_NUM_THREADS


def _shrunk_lattice(radius=75, seed=0):
    pk = dem.lattice_disk(radius, delta_hat=0.1)
    rng = np.random.default_rng(seed)
    x = pk.positions + rng.normal(0.0, 2e-3, pk.positions.shape)
    radii = pk.radii * 0.995
    return x, radii, pk.bonds, 0.1 * 0.995 ** 6.75


def test_solver_is_bit_identical_for_one_and_two_threads_and_the_serial_twin():
    x, radii, bonds, deq = _shrunk_lattice()
    assert len(x) >= K.PAR_MIN  # large enough for the threaded loops
    out = []

    def run():
        xx = x.copy()
        c = Contacts(bonds, np.ones(len(bonds), bool), xx, radii)
        rep = relax(xx, x.copy(), radii, c, deq, 0.01, max_iter=40)
        return xx, rep.iterations, rep.residual

    out.append(run())  # default context: prox_solve_serial
    before = numba.get_num_threads()
    token = parallel_from.set(K.PAR_MIN)  # the threaded kernel, as simulate(threads=2)
    try:
        for n in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(n)
            out.append(run())
    finally:
        numba.set_num_threads(before)
        parallel_from.reset(token)
    for other in out[1:]:
        np.testing.assert_array_equal(out[0][0], other[0])
        assert out[0][1:] == other[1:]


def test_dense_pair_forces_equal_the_per_bead_gather_bit_for_bit():
    x, radii, bonds, deq = _shrunk_lattice(radius=8)
    intact = np.ones(len(bonds), bool)
    intact[::7] = False  # some broken bonds (Hertz only), listed as non-bonded pairs
    c = Contacts(bonds, intact, x, radii)
    gather, dense = np.zeros_like(x), np.zeros_like(x)
    K.csr_forces(x, radii, c.indptr, c.nbr, c.kind, deq, gather)
    K._dense_forces(x, radii, c.indptr, c.pairs, c.pair_kind, c.slot_ref, 1.0 / deq,
                    c.pair_force, dense, K.PAR_MIN)
    np.testing.assert_array_equal(dense, gather)
    assert np.abs(gather).max() > 1e-3


def test_simulate_threads_keyword():
    p = dem.Params(disk_radius=3, **PHYS)
    a, b = dem.simulate(p, threads=1), dem.simulate(p, threads=2)
    np.testing.assert_array_equal(a.positions, b.positions)
    with pytest.raises(ValueError, match="threads"):
        dem.simulate(p, threads=0)
    with pytest.raises(ValueError, match="relaxation"):
        dem.simulate(p, relaxation="fast")


def test_every_thread_count_up_to_numbas_runs_and_the_setting_is_restored():
    before = numba.get_num_threads()
    ref = dem.simulate(SMALL)
    for threads in (N_THREADS, None):
        r = dem.simulate(SMALL, threads=threads)
        assert r.u == ref.u and (r.positions == ref.positions).all()
        assert numba.get_num_threads() == before


@pytest.mark.parametrize("threads, kernel", [(1, "prox_solve_serial"), (2, "prox_solve"),
                                             (None, "prox_solve")])
def test_one_thread_runs_the_serial_kernel_and_more_the_threaded_one(monkeypatch, threads,
                                                                      kernel):
    # dem.relax.parallel_from: a one-thread run must not load the parallel=True kernel
    # (loading it starts numba's thread pool, which a later fork does not survive).
    from dem import _kernels as K
    from dem.relax import parallel_from

    calls = []
    for name in ("prox_solve", "prox_solve_serial"):
        real = getattr(K, name)
        monkeypatch.setattr(K, name, lambda *a, _n=name, _r=real: (calls.append(_n), _r(*a)))
    if threads == 2 and N_THREADS < 2:
        pytest.skip("one numba thread on this machine")
    dem.simulate(SMALL, threads=threads)
    assert calls and set(calls) == {kernel}
    assert parallel_from.get() == K.NEVER_PARALLEL  # the context is restored




def _run(code):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=300)


def test_a_one_thread_run_does_not_start_numbas_thread_pool():
    proc = _run("""
        import dem
        from numba.np.ufunc import parallel
        dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=3))
        print(parallel._is_initialized)
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False"]


def test_a_child_forked_after_a_run_can_use_threaded_loops():
    # The parent runs a simulation, as the fork server's warm-up does; the forked child
    # then relaxes a 20,000-bead lattice with the threaded loops on (par_min = PAR_MIN,
    # as simulate(threads=2) sets it) and reports its iterations.
    proc = _run("""
        import multiprocessing as mp, os
        import numpy as np
        import dem
        from dem import _kernels as K
        from dem.relax import Contacts, parallel_from, relax

        def child(q):
            parallel_from.set(K.PAR_MIN)
            pk = dem.lattice_disk(80, delta_hat=0.1)
            x = pk.positions + np.random.default_rng(0).normal(0, 2e-3, pk.positions.shape)
            radii = pk.radii * 0.995
            c = Contacts(pk.bonds, np.ones(len(pk.bonds), bool), x, radii)
            assert len(x) >= K.PAR_MIN
            rep = relax(x, x.copy(), radii, c, 0.1 * 0.995 ** 6.75, 0.01, max_iter=3)
            q.put(rep.iterations)

        dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=3))
        ctx = mp.get_context("fork")
        q = ctx.Queue()
        p = ctx.Process(target=child, args=(q,))
        p.start()
        p.join(240)
        print(p.exitcode, q.get(timeout=5) if p.exitcode == 0 else None)
    """)
    assert proc.returncode == 0, proc.stderr
    assert "Terminating" not in proc.stderr
    assert proc.stdout.split() == ["0", "3"], proc.stdout + proc.stderr
