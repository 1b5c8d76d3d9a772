"""Parameter sweeps: many DEM runs in parallel, on this machine or a Dask cluster, resumable.

>>> from compare.sweep import run_sweep                      # doctest: +SKIP
>>> summary = run_sweep("examples/sweep_fig2d.toml", "out/fig2d", workers=2)
>>> summary.ok, summary.table_path                           # doctest: +SKIP

Each run is written to its own directory ``OUT/<key>`` (``key`` a hash of its full
parameters, :func:`run_key`), atomically; finished runs are skipped when the sweep is
run again, so a sweep that was killed is completed by running it again. The run table
``OUT/runs.csv`` (and ``runs.parquet`` with pyarrow) is rebuilt from every finished run
directory under ``OUT``. Layout: :mod:`compare.sweep.catalog`; configuration files:
:mod:`compare.sweep.config`; back ends: :mod:`compare.sweep.executors`.
"""

from __future__ import annotations

import functools
import json
import sys
import time
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from compare.sweep import catalog as _catalog, executors as _executors, runner as _runner
from compare.sweep.catalog import run_key as _key_of_dict
from compare.sweep.config import expand_config, load_config

__all__ = ["run_sweep", "SweepSummary", "load_config", "expand_config", "run_key",
           "rebuild_table"]

# How often a broken local pool (a worker killed by the OS, a segfault) is replaced
# before the remaining runs are given up as failed.
_MAX_POOL_RESTARTS = 3
# Seconds between rebuilds of the run table while a sweep runs (it is rebuilt at the end).
_TABLE_EVERY_S = 60.0


def run_key(params) -> str:
    """Directory name of the run with these parameters (``dem.Params`` or its dict)."""
    d = params.to_dict() if hasattr(params, "to_dict") else dict(params)
    return _key_of_dict(d)


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did.

    Attributes
    ----------
    out : Path
        The sweep directory.
    keys : tuple of str
        Run directories of this sweep, in run order (duplicates removed).
    done, skipped, failed : int
        Runs completed now, found finished already, and failed.
    wall_s : float
        Wall time of the sweep [s].
    failures : dict
        ``key -> one-line error`` of the failed runs (``OUT/<key>/error.json`` has the
        traceback).
    tables : tuple of Path
        The run tables written (``runs.csv``, ``runs.parquet``).
    backend : str
        ``"local"`` or ``"dask"``; ``workers`` their number.
    """

    out: Path
    keys: tuple
    done: int
    skipped: int
    failed: int
    wall_s: float
    failures: dict = field(default_factory=dict)
    tables: tuple = ()
    backend: str = "local"
    workers: int = 1

    @property
    def total(self) -> int:
        return len(self.keys)

    @property
    def ok(self) -> bool:
        """True when no run failed."""
        return self.failed == 0

    @property
    def table_path(self) -> Path:
        return Path(self.out) / "runs.csv"

    def line(self) -> str:
        """The closing summary line."""
        where = f" ({self.backend}, {self.workers} workers)" if self.workers else ""
        return (f"sweep: {self.total} runs: {self.done} done, {self.skipped} skipped, "
                f"{self.failed} failed in {self.wall_s:.1f} s{where} -> {self.out}")

    def to_dict(self) -> dict:
        return {"out": str(self.out), "total": self.total, "done": self.done,
                "skipped": self.skipped, "failed": self.failed, "wall_s": self.wall_s,
                "backend": self.backend, "workers": self.workers,
                "failures": dict(self.failures), "tables": [str(p) for p in self.tables]}

    def table(self):
        """The run-table rows of this sweep's finished runs (a pandas DataFrame)."""
        from compare.tables import read_table

        df = read_table(self.table_path)
        return df[df["run"].isin(self.keys)].reset_index(drop=True)


def _as_param_dicts(runs_or_config) -> list[dict]:
    import dem

    if isinstance(runs_or_config, (str, Path)):
        runs = load_config(runs_or_config)
    elif isinstance(runs_or_config, Mapping):
        runs = expand_config(dict(runs_or_config))
    elif isinstance(runs_or_config, Iterable):
        runs = []
        for i, r in enumerate(runs_or_config):
            if isinstance(r, dem.Params):
                runs.append(r)
            elif isinstance(r, Mapping):
                try:
                    runs.append(dem.Params.from_dict(dict(r)))
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"run {i}: {exc}") from None
            else:
                raise ValueError(f"run {i} is a {type(r).__name__}, not dem.Params or a dict")
    else:
        raise ValueError(f"expected a configuration file, a mapping or a list of runs, got "
                         f"{type(runs_or_config).__name__}")
    return [p.to_dict() for p in runs]


def _row(out: Path, key: str) -> dict:
    from compare.rows import simulation_row

    params, summary = _catalog.read_run(out, key)
    row = simulation_row(summary, params=params)
    # Solver diagnostics, so that a table reader can filter runs the solver capped.
    for name in ("converged", "events", "iterations"):
        if name in summary:
            row[name] = summary[name]
    row["run"] = key
    return row


def rebuild_table(out) -> tuple[Path, ...]:
    """Rewrite ``out/runs.csv`` (and ``runs.parquet``) from the finished run directories.

    One row per finished run in the run-table schema (``compare.tables``), plus ``run``
    (its directory name); rows sorted by parameters. Returns the paths written (none if
    no run has finished).
    """
    import pandas as pd

    from compare.tables import write_tables

    out = Path(out)
    rows = []
    for key in sorted(_catalog.finished_keys(out)):
        try:
            rows.append(_row(out, key))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            # One odd directory (hand-edited, another schema) must not hide the others.
            warnings.warn(f"run table: skipping {out / key}: {exc}", RuntimeWarning,
                          stacklevel=2)
    if not rows:
        return ()
    df = pd.DataFrame(rows)
    order = [c for c in ("Phi", "delta_hat", "H_eff", "M", "disordered", "seed", "run")
             if c in df.columns]
    df = df.sort_values(order, kind="stable").reset_index(drop=True)
    return tuple(write_tables(df, out / "runs"))


def _progress_bar(total: int, initial: int, enabled):
    from tqdm.auto import tqdm

    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, initial=initial, unit="run", desc="sweep", dynamic_ncols=True,
                disable=not enabled, file=sys.stderr, smoothing=0.1)


def run_sweep(runs_or_config, out, *, workers=None, scheduler=None, progress=None,
              trajectory_every: int | None = None, run_fn=None) -> SweepSummary:
    """Run every run not yet finished under ``out``; record each one in its own directory.

    Parameters
    ----------
    runs_or_config : str, Path, mapping, or iterable of dem.Params or dicts
        A TOML configuration file (:func:`load_config`), a parsed configuration
        (``{"sweep": ..., "fixed": ...}``), or the runs themselves.
    out : str or Path
        Sweep directory; created if missing. On a Dask cluster it must be a path every
        worker can write (a shared filesystem).
    workers : int, optional
        Local pool size; all available cores by default. Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        Dask scheduler address (``tcp://host:8786``) or a client: the runs go to that
        cluster's workers instead of a local pool.
    progress : bool, optional
        Show a progress bar with ETA on stderr; by default when stderr is a terminal.
    trajectory_every : int, optional
        Also write ``OUT/<key>/trajectory.gsd`` with every K-th drying increment.
    run_fn : callable, optional
        Replaces ``dem.simulate`` (``run_fn(params, **kwargs) -> result``); must be
        importable by name in the workers. For tests and benchmarks.

    Returns
    -------
    SweepSummary
        Counts, failures and the tables written. Failed runs do not raise: check
        ``summary.ok``.

    Raises
    ------
    ValueError
        Bad configuration (before any run starts), or bad ``workers``.
    OSError
        ``out`` is not writable, another sweep holds it, or the scheduler is unreachable.
    """
    t0 = time.perf_counter()
    tasks = {}
    for params in _as_param_dicts(runs_or_config):
        tasks.setdefault(_key_of_dict(params), params)
    if trajectory_every is not None and (isinstance(trajectory_every, bool)
                                         or int(trajectory_every) != trajectory_every
                                         or trajectory_every < 1):
        raise ValueError(f"trajectory_every must be a positive integer, got {trajectory_every!r}")
    if trajectory_every:
        from dem.trajectory import _import_gsd_hoomd

        _import_gsd_hoomd()  # a missing gsd stops the sweep here, not in every run
    if scheduler is None and workers is not None:
        _executors.check_workers(workers)
    out = Path(out).expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)
    with _catalog.sweep_lock(out):
        _catalog.clean_stale(out)
        _catalog.migrate(out)
        finished = _catalog.finished_keys(out)
        todo = [k for k in tasks if k not in finished]
        tally = _Tally(out, skipped=len(tasks) - len(todo))
        backend_kind = "dask" if scheduler is not None else "local"
        n_workers = 0
        if todo:
            backend = _executors.open_backend(workers, scheduler)
            backend_kind, n_workers = backend.kind, backend.workers
            tally.bar = _progress_bar(len(tasks), tally.skipped, progress)
            try:
                _drive(backend, todo, tasks, out, run_fn, trajectory_every, tally)
            except KeyboardInterrupt:
                tally.bar.close()
                rebuild_table(out)  # an interrupted sweep still leaves a current table
                raise
            finally:
                tally.bar.close()
        tables = rebuild_table(out)
    return SweepSummary(out=out, keys=tuple(tasks), done=tally.done, skipped=tally.skipped,
                        failed=tally.failed, wall_s=time.perf_counter() - t0,
                        failures=tally.failures, tables=tables, backend=backend_kind,
                        workers=n_workers)


def _drive(backend, todo, tasks, out, run_fn, trajectory_every, tally):
    """Submit ``todo`` to ``backend`` and account for each outcome as it arrives.

    A local pool whose worker dies (killed by the OS, a crash in compiled code) breaks
    for every queued run. The runs that were being written then (they have a temporary
    directory) are suspects: they are run again one at a time at the end, where a crash
    can only be the crashing run's own; the other runs go to a fresh pool at once.
    """
    pending, quarantine, alone = list(todo), [], False
    restarts = 0
    while pending:
        broken = set(_submit_all(backend, pending, tasks, out, run_fn, trajectory_every,
                                 tally))
        if broken:
            suspects = _catalog.temp_dirs_for(out, broken)
            backend.close(cancel=True)
            _catalog.clean_stale(out)
            if alone:
                # One worker takes runs in order: the first one lost is the one that died.
                culprit = next(k for k in pending if k in broken)
                _fail(out, culprit, tasks[culprit], tally)
                suspects = {culprit}
            else:
                restarts += 1
                if restarts > _MAX_POOL_RESTARTS or not suspects:
                    suspects = broken
                quarantine += [k for k in pending if k in suspects]
            pending = [k for k in pending if k in broken and k not in suspects]
        else:
            backend.close()
            pending = []
        if not pending and quarantine and not alone:
            pending, quarantine, alone = quarantine, [], True
        if pending:
            backend = _executors.open_backend(1 if alone else backend.workers, None)


def _submit_all(backend, keys, tasks, out, run_fn, trajectory_every, tally) -> list:
    """Run ``keys`` on ``backend``; return the keys lost to a broken pool."""
    futures = {backend.submit(_runner.execute_run, k, tasks[k], str(out), run_fn,
                              trajectory_every, name=k): k for k in keys}
    broken = []
    try:
        for fut in backend.as_completed(list(futures)):
            key = futures[fut]
            try:
                outcome = fut.result()
            except (KeyboardInterrupt, SystemExit):
                raise
            except BaseException as exc:  # the task never reported: infrastructure
                if backend.is_broken(exc):
                    broken.append(key)
                    continue
                _catalog.write_error(out, key, tasks[key], exc)
                outcome = {"key": key, "status": "failed",
                           "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
            if backend.kind != "local" and outcome["status"] in ("done", "duplicate"):
                outcome = _check_visible(out, key, tasks[key], outcome)
            tally.account(outcome)
    except BaseException:
        backend.close(cancel=True)
        raise
    return broken


def _check_visible(out: Path, key: str, params: dict, outcome: dict) -> dict:
    """A remote worker finished ``key``: make sure its directory is visible here."""
    deadline = time.monotonic() + 10.0  # network filesystems may lag a little
    while not _catalog.is_finished(out, key):
        if time.monotonic() > deadline:
            message = (f"the run finished on a worker but {out / key} is not visible here; "
                       "is the sweep directory on a filesystem all workers share?")
            _catalog.write_error(out, key, params, message=message)
            return {"key": key, "status": "failed", "error": f"WorkerError: {message}"}
        time.sleep(0.2)
    return outcome


def _fail(out, key, params, tally) -> None:
    message = ("the worker process running this run died (killed by the OS, out of "
               "memory, or a crash in compiled code)" + _main_guard_hint())
    _catalog.write_error(out, key, params, message=message)
    tally.account({"key": key, "status": "failed", "error": f"WorkerError: {message}"})


@functools.lru_cache(maxsize=1)
def _main_guard_hint() -> str:
    """A hint for the commonest death in a user's script: the local pool's workers
    (forkserver or spawn) import the main script, and without a ``__main__`` guard its
    top level starts another sweep inside the worker, which kills it. Read once per
    process."""
    import __main__

    if getattr(__main__, "__file__", None) and not getattr(__main__, "__spec__", None):
        src = Path(__main__.__file__)
        try:
            text = src.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""
        if "__name__" not in text:
            return (f"; or {src.name} has no 'if __name__ == \"__main__\":' guard: the "
                    "workers import the main script, and its top level must not start a "
                    "sweep")
    return ""


class _Tally:
    """Counts of a running sweep, its progress bar, and a table kept roughly current."""

    def __init__(self, out: Path, *, skipped: int):
        self.out, self.done, self.skipped, self.failed = out, 0, skipped, 0
        self.failures: dict[str, str] = {}
        self.bar = None
        self._table_at = time.monotonic()

    def account(self, outcome: dict) -> None:
        status = outcome["status"]
        # "skipped" from a worker: the run was unfinished when this sweep started and
        # got finished meanwhile (a run lost with a broken pool after it was written, or
        # a worker of an earlier, killed sweep): done during this sweep, all the same.
        if status in ("done", "duplicate", "skipped"):
            self.done += 1
        else:
            self.failed += 1
            self.failures[outcome["key"]] = outcome.get("error") or "failed"
            self.bar.set_postfix(failed=self.failed, refresh=False)
        self.bar.update(1)
        if time.monotonic() - self._table_at > _TABLE_EVERY_S:
            # A long sweep keeps runs.csv current enough to look at while it runs.
            rebuild_table(self.out)
            self._table_at = time.monotonic()


def load_error(out, key) -> dict:
    """The ``error.json`` record of a failed run."""
    with open(Path(out) / key / "error.json", encoding="utf-8") as fh:
        return json.load(fh)
