"""Numba's threads: the solver gives the same result bit for bit at any thread count,
``simulate(threads=...)`` sets and restores numba's thread count, and the sweep pool's
fork server leaves numba's thread pool unstarted, so that its workers can use threads.

Every test that runs the solver on threads is in this module, so that a fresh checkout
compiles the threaded loops in one test process.

Fork safety: numba's ``omp`` threading layer (GNU OpenMP) does not survive ``fork``: a
child forked from a process whose pool was started is terminated at its first threaded
loop ("Terminating: fork() called from a process already using GNU OpenMP"). Loading
the compiled solver (``parallel=True``) starts the pool, and the fork server used to
run a warm-up simulation before forking its workers: a sweep lost every run large
enough for threaded loops (full ``reproduce``'s 7333-bead finite-size runs) to a dead
worker.
"""

import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

import dem
from dem import _kernels as K
from dem.relax import Contacts, relax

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


# FISTA (the default) and the inertial solver (Params.solver="fire", whose sums are
# taken in fixed chunks of beads)
@pytest.mark.parametrize("inertial", [False, True])
def test_solver_is_bit_identical_for_one_and_two_threads(inertial):
    x, radii, bonds, deq = _shrunk_lattice()
    assert len(x) >= K.PAR_MIN  # large enough for the threaded loops
    out = []
    before = numba.get_num_threads()
    try:
        for n in (1, min(2, N_THREADS)):
            numba.set_num_threads(n)
            xx = x.copy()
            c = Contacts(bonds, np.ones(len(bonds), bool), xx, radii)
            rep = relax(xx, x.copy(), radii, c, deq, 0.01, max_iter=40, inertial=inertial)
            out.append((xx, rep.iterations, rep.residual))
    finally:
        numba.set_num_threads(before)
    assert out[0][1] == 40  # capped: every iteration ran on the threads
    np.testing.assert_array_equal(out[0][0], out[1][0])
    assert out[0][1:] == out[1][1:]


def test_dense_pair_forces_equal_the_per_bead_gather_bit_for_bit():
    x, radii, bonds, deq = _shrunk_lattice(radius=8)
    intact = np.ones(len(bonds), bool)
    intact[::7] = False  # some broken bonds (Hertz only), listed as non-bonded pairs
    c = Contacts(bonds, intact, x, radii)
    gather, dense = np.zeros_like(x), np.zeros_like(x)
    K.csr_forces(x, radii, c.indptr, c.nbr, c.kind, deq, gather)
    K._dense_forces(x, radii, c.indptr, c.pairs, c.pair_kind, c.slot_ref, 1.0 / deq,
                    c.pair_force, dense)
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


def _run(code):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=300)


def test_the_sweep_pools_fork_server_leaves_numbas_thread_pool_unstarted():
    proc = _run("""
        import compare.sweep._pool_preload
        from numba.np.ufunc import parallel
        print(parallel._is_initialized)
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False"]


def test_a_worker_forked_from_the_fork_servers_state_can_use_threaded_loops():
    # The parent is in the fork server's state (its preload imported); the forked child,
    # as a sweep worker, relaxes a 20,000-bead lattice, large enough for the threaded
    # loops, and reports its iterations.
    proc = _run("""
        import multiprocessing as mp
        import numpy as np
        import compare.sweep._pool_preload
        import dem
        from dem import _kernels as K
        from dem.relax import Contacts, relax

        def child(q):
            pk = dem.lattice_disk(80, delta_hat=0.1)
            x = pk.positions + np.random.default_rng(0).normal(0, 2e-3, pk.positions.shape)
            radii = pk.radii * 0.995
            c = Contacts(pk.bonds, np.ones(len(pk.bonds), bool), x, radii)
            assert len(x) >= K.PAR_MIN
            rep = relax(x, x.copy(), radii, c, 0.1 * 0.995 ** 6.75, 0.01, max_iter=3)
            q.put(rep.iterations)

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

