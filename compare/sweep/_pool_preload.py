"""Imported once by the local pool's fork server, so that its workers start warm.

The fork server imports ``dem`` here, and every worker forked from it inherits the
imports. It must not *run* ``dem``: loading the solver (a numba ``parallel=True``
kernel) starts numba's thread pool, and GNU OpenMP's pool (numba's ``omp`` layer) does
not survive ``fork``: every worker would be terminated at its first threaded loop
("Terminating: fork() called from a process already using GNU OpenMP"), i.e. in every
run of at least ``dem._kernels.PAR_MIN`` pairs. So one tiny run goes to a separate
process instead, which compiles the kernels into the on-disk cache if they are not
there yet (once, rather than in every worker at the same time); each worker then
loads them from the cache (about half a second). Any failure here is ignored: the
workers then compile for themselves, and a real problem shows up in the runs, where it
is reported.
"""

import subprocess
import sys

try:
    subprocess.run([sys.executable, "-c",
                    "import dem; dem.simulate(dem.Params(phi=1.5, delta_hat=0.1, "
                    "friction=0.05, disk_radius=1))"],
                   capture_output=True, timeout=900, check=False)
    import dem  # noqa: F401
except Exception:  # pragma: no cover - see the module docstring
    pass
