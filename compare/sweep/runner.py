"""What a worker does for one run: simulate, then write the run directory atomically.

This module is imported in pool workers and on Dask workers, so it stays light: ``dem``
is imported inside :func:`execute_run`. Everything a task needs travels in its
arguments (plain dicts and strings); the result is a small status dict.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import threading
import time
import traceback
from pathlib import Path

from compare.sweep import catalog as _catalog

# Thread-count variables of the numeric libraries; each pool worker gets its share of
# the cores so that N workers do not each start a thread per core. Numba is not among
# them: a worker forked from the fork server may inherit numba's launched thread pool,
# and numba refuses (RuntimeError at the next compilation) an environment whose
# NUMBA_NUM_THREADS changed after launch; its share is set with numba.set_num_threads.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
_NUMBA_THREADS = None


def init_worker(threads: int, watch_pid: int) -> None:
    """Initializer of a local pool worker.

    Parameters
    ----------
    threads : int
        Threads each worker's numeric libraries may use.
    watch_pid : int
        Process id of the sweep; the worker exits soon after it is gone, so that a
        sweep killed with SIGKILL leaves no workers behind (``ProcessPoolExecutor``
        workers would otherwise wait on their queue forever).
    """
    global _WATCH_PID, _NUMBA_THREADS
    _WATCH_PID = watch_pid
    _NUMBA_THREADS = int(threads)
    # Ctrl-C reaches the whole process group: let the sweep alone handle it (it stops
    # the workers), rather than each worker turning it into a failed run.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in _THREAD_VARS:
        os.environ.setdefault(var, str(threads))
    _die_with_parent()
    # Portable fallback, and the case where the parent is a forkserver: poll.
    thread = threading.Thread(target=_watch_parent, args=(watch_pid, os.getppid()),
                              name="crackscale-sweep-watchdog", daemon=True)
    thread.start()


# The sweep process of this pool worker (None outside a local pool).
_WATCH_PID = None


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this process as soon as its parent exits."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _watch_parent(watch_pid: int, parent: int, interval: float = 0.25) -> None:
    while True:
        time.sleep(interval)
        if os.getppid() != parent or not _alive(watch_pid):
            os._exit(3)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    try:  # a zombie is dead for our purpose
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


def _default_run(params, **kwargs):
    import dem

    if _NUMBA_THREADS is not None:  # a local pool worker: its share of the cores
        import numba

        numba.set_num_threads(max(1, min(_NUMBA_THREADS, numba.config.NUMBA_NUM_THREADS)))
    return dem.simulate(params, **kwargs)


def execute_run(key: str, params: dict, out: str, run_fn=None,
                trajectory_every: int | None = None) -> dict:
    """Run one simulation and record it under ``out/key``; never raises for a bad run.

    Parameters
    ----------
    key : str
        Run name (:func:`compare.sweep.catalog.run_key` of ``params``).
    params : dict
        ``dem.Params.to_dict()`` of the run.
    out : str
        Sweep directory (shared by the workers).
    run_fn : callable, optional
        ``run_fn(dem.Params, **kwargs) -> result`` with ``result.summary()`` and
        ``result.save(path)``; ``dem.simulate`` by default. Tests pass cheap fakes.
    trajectory_every : int, optional
        Also write ``trajectory.gsd`` with every K-th drying increment.

    Returns
    -------
    dict
        ``key``, ``status`` (``"done"``, ``"duplicate"``, ``"skipped"`` or
        ``"failed"``), ``error`` (one line or None), ``wall_s``.
    """
    out_dir = Path(out)
    t0 = time.perf_counter()
    if _catalog.is_finished(out_dir, key):
        return {"key": key, "status": "skipped", "error": None, "wall_s": 0.0}
    run_fn = run_fn or _default_run
    tmp = None
    try:
        import dem

        p = dem.Params.from_dict(params)
        tmp = _catalog.new_temp_dir(out_dir, key)
        kwargs = {}
        writer = None
        if trajectory_every:
            from dem.trajectory import TrajectoryWriter

            writer = TrajectoryWriter(tmp / "trajectory.gsd", every=trajectory_every)
            kwargs["observer"] = writer
        try:
            result = run_fn(p, **kwargs)
        except BaseException:
            if writer is not None:
                writer.close(discard=True)
            raise
        if writer is not None:
            writer.close()
        _catalog.write_json(tmp / "params.json", p.to_dict())
        result.save(tmp / "state.npz")
        # summary.json last: its presence marks the directory complete.
        _catalog.write_json(tmp / "summary.json", result.summary())
        if _WATCH_PID is not None and not _alive(_WATCH_PID):
            os._exit(3)  # the sweep was killed: leave the run to the resumed sweep
        status = _catalog.commit_run(tmp, out_dir, key)
        error = None
    except Exception as exc:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        _catalog.write_error(out_dir, key, params, exc, tb=traceback.format_exc())
        status, error = "failed", _one_line(exc)
    return {"key": key, "status": status, "error": error,
            "wall_s": time.perf_counter() - t0}


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"
