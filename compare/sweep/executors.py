"""Where sweep runs execute: a local process pool or a Dask distributed cluster.

Both back ends offer the same three operations, so the sweep loop in
:mod:`compare.sweep` is one code path:

- ``submit(fn, *args, name=...) -> future`` (a future with ``.result()``),
- ``as_completed(futures)`` iterating futures as they finish,
- ``close()``.

The local pool starts its workers with the ``forkserver`` method where available:
``fork`` from a process that already runs threads (a progress bar, numba's threading
layer, a Dask client) can deadlock or crash the child.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import uuid

from compare.sweep import runner as _runner


def available_cores() -> int:
    """Cores this process may use (its CPU affinity where the platform reports it)."""
    if hasattr(os, "process_cpu_count"):  # Python >= 3.13
        return max(1, os.process_cpu_count() or 1)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - no affinity (macOS, Windows)
        return max(1, os.cpu_count() or 1)


def _mp_context():
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    if ctx.get_start_method() == "forkserver":
        # Import (and warm) the heavy modules once in the server; workers fork from it.
        ctx.set_forkserver_preload(["compare.sweep.runner", "compare.sweep._pool_preload"])
    return ctx


class LocalPool:
    """``ProcessPoolExecutor`` back end: ``workers`` processes on this machine."""

    kind = "local"

    def __init__(self, workers: int):
        self.workers = int(workers)
        threads = max(1, available_cores() // self.workers)
        self._pool = cf.ProcessPoolExecutor(
            max_workers=self.workers, mp_context=_mp_context(),
            initializer=_runner.init_worker, initargs=(threads, os.getpid()))

    def submit(self, fn, *args, name=None):
        return self._pool.submit(fn, *args)

    @staticmethod
    def as_completed(futures):
        return cf.as_completed(futures)

    @staticmethod
    def is_broken(exc: BaseException) -> bool:
        """True if ``exc`` says the pool itself died (a worker crashed), not the run."""
        return isinstance(exc, cf.process.BrokenProcessPool)

    def close(self, *, cancel: bool = False):
        """Shut the pool down; ``cancel=True`` also stops the runs in progress at once.

        Their temporary directories stay behind and are removed by the next sweep.
        """
        if not cancel:
            self._pool.shutdown(wait=True)
            return
        if hasattr(self._pool, "terminate_workers"):  # Python >= 3.14
            self._pool.terminate_workers()
            return
        # No public way to stop running workers before 3.14; shutdown() alone would wait
        # for the runs already handed to them (minutes, for large packings).
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join(timeout=10)


class DaskCluster:
    """Dask ``distributed`` back end: the workers of the scheduler at ``address``.

    ``address`` may also be an existing ``distributed.Client``, which is then used and
    left open. The sweep directory must be on a filesystem every worker shares, and the
    workers need crackscale installed. Give them one thread each
    (``dask worker --nthreads 1 --nworkers N``): the numba kernels hold the GIL, so the
    threads of one worker would not run in parallel.
    """

    kind = "dask"

    def __init__(self, address):
        try:
            from distributed import Client
        except ImportError:
            raise ImportError("a sweep on a Dask cluster needs the optional 'distributed' "
                              "package: pip install 'crackscale[distributed]'") from None
        if isinstance(address, Client):
            self.client, self._owned = address, False
        else:
            try:
                self.client = Client(address, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise OSError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
            self._owned = True
        self.workers = len(self.client.scheduler_info().get("workers", {}))

    def submit(self, fn, *args, name=None):
        # A named key shows the run in the dashboard; pure=False since runs write files.
        # The random suffix keeps a retry from reusing an old task with the same name.
        kwargs = {"key": f"crackscale-run-{name}-{uuid.uuid4().hex[:8]}"} if name else {}
        return self.client.submit(fn, *args, pure=False, **kwargs)

    @staticmethod
    def as_completed(futures):
        from distributed import as_completed

        return as_completed(futures)

    @staticmethod
    def is_broken(exc: BaseException) -> bool:
        return False  # the scheduler retries lost workers itself (KilledWorker at the end)

    def close(self, *, cancel: bool = False):
        if self._owned:
            self.client.close()


def open_backend(workers=None, scheduler=None):
    """The back end for ``--workers``/``--scheduler``: Dask if a scheduler is named."""
    if scheduler is not None:
        return DaskCluster(scheduler)
    return LocalPool(available_cores() if workers is None else check_workers(workers))


def check_workers(workers) -> int:
    """``workers`` as an int; ``ValueError`` unless it is a positive integer."""
    try:
        ok = not isinstance(workers, bool) and int(workers) == workers and workers >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    return int(workers)
