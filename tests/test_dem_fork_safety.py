"""A one-thread run leaves numba's thread pool unstarted, so processes forked after it
can use threads (the local sweep pool's fork server runs a warm-up simulation, then
forks its workers).

numba's ``omp`` threading layer (GNU OpenMP) does not survive ``fork``: a child forked
from a process whose pool was started is terminated at its first threaded loop, with
"Terminating: fork() called from a process already using GNU OpenMP". Loading a compiled
``parallel=True`` function starts the pool, so before the serial kernel every
``simulate`` did, and a sweep of packings large enough for threaded loops (a 7333-bead
``reproduce`` finite-size run) lost every such run to a dead worker.
"""

import subprocess
import sys
import textwrap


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
