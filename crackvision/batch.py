"""Many micrographs at once: :func:`analyze_many`, one process per core, one results table.

Each image is analysed by :func:`crackvision.analyze` exactly as on its own (same
arguments, same code, one image per task), so a batch row equals the single-image
result. Worker processes start with the ``forkserver`` method (``spawn`` where that
does not exist) from a server that has imported the analysis and loaded its compiled
kernels once (``crackvision/_pool_preload.py``), and run OpenCV single-threaded, so that ``workers``
processes use ``workers`` cores. A file that cannot be analysed gives a row with an ``error``
message, and the others go on.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from pathlib import Path

import pandas as pd

#: Up to this many images are analysed in this process by default (starting worker
#: processes costs about a second each, the import of scikit-image and OpenCV).
FEW_IMAGES = 3


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def default_workers(n_tasks: int) -> int:
    """Worker processes for ``n_tasks``: 1 for a few, else every core (at most one per task)."""
    if n_tasks <= FEW_IMAGES:
        return 1
    return max(1, min(n_tasks, available_cores()))


def check_workers(workers, n_tasks: int) -> int:
    """``workers`` validated (None: :func:`default_workers`), capped at ``n_tasks``."""
    if workers is None:
        return default_workers(n_tasks)
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    return max(1, min(int(workers), n_tasks))


def _init_worker() -> None:
    import cv2

    from ._memory import reuse_freed_memory

    reuse_freed_memory()

    if cv2.getNumThreads() != 1:  # one core per worker process
        cv2.setNumThreads(1)


def error_text(exc: BaseException) -> str:
    """One line naming what went wrong (``internal <Type>:`` for an unexpected error)."""
    text = " ".join((str(exc) or type(exc).__name__).split())
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in text:
        text = f"{text}: {exc.filename}"
    if not isinstance(exc, (ValueError, OSError)):
        text = f"internal {type(exc).__name__}: {text}"
    return text


def run_tasks(fn, tasks, *, workers: int = 1, progress: bool = False, desc: str = "images",
              unit: str = "img", sizes=None, on_error=None):
    """Yield ``fn(*task)`` for each task, in task order, ``workers`` processes at a time.

    ``fn`` must be importable by name (it runs in worker processes) and should not
    raise for a bad input (return the error instead). ``workers=1`` runs in this
    process. A tqdm bar on stderr counts finished tasks when ``progress`` (task ``i``
    counts ``sizes[i]`` units when given). If a worker process dies, the tasks it
    takes down yield ``on_error(task, exc)`` (or raise without ``on_error``).
    """
    from tqdm import tqdm

    tasks = list(tasks)
    sizes = [1] * len(tasks) if sizes is None else list(sizes)
    bar = tqdm(total=sum(sizes), desc=desc, unit=unit, disable=not progress, leave=False)
    try:
        if workers <= 1 or len(tasks) <= 1:
            for t, k in zip(tasks, sizes):
                out = fn(*t)
                bar.update(k)
                yield out
            return
        if "forkserver" in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context("forkserver")
            # workers fork from a server that has loaded the analysis (the preload
            # applies only if no fork server runs yet in this process)
            ctx.set_forkserver_preload(["crackvision._pool_preload"])
        else:
            ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                    initializer=_init_worker) as pool:
            futures = [pool.submit(fn, *t) for t in tasks]
            for f, k in zip(futures, sizes):
                f.add_done_callback(lambda _f, k=k: bar.update(k))
            try:
                for t, f in zip(tasks, futures):
                    try:
                        out = f.result()
                    except cf.process.BrokenProcessPool as exc:
                        # a worker died (out of memory, a crash in a C library): its
                        # task and those queued behind it fail, with that message
                        if on_error is None:
                            raise
                        out = on_error(t, exc)
                    yield out
            except BaseException:  # Ctrl-C: drop what has not started
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    finally:
        bar.close()


def analyze_one(path, kwargs: dict, overlay_path=None) -> dict:
    """Analyse one image file; returns ``{"image", "summary", "error"}`` (never raises
    for a bad file: ``error`` holds the message, ``summary`` is None)."""
    from .analysis import analyze

    try:
        res = analyze(path, **kwargs)
        summary = res.summary()
        summary["image"] = str(path)
        if overlay_path is not None:
            res.save_overlay(overlay_path)
        return {"image": str(path), "summary": summary, "error": None}
    except Exception as exc:  # one bad file must not stop the batch
        return {"image": str(path), "summary": None, "error": error_text(exc)}


def flat_row(summary: dict | None, image: str, error: str | None) -> dict:
    """One table row from a ``summary()`` dict: nested keys flattened, warnings joined."""
    row = {"image": image}
    for k, v in (summary or {}).items():
        if k == "image":
            continue
        if k == "N_radii":
            row["N_radii_bead"] = (v or {}).get("bead")
            row["N_radii_packing"] = (v or {}).get("packing")
        elif k == "warnings":
            row["warnings"] = "; ".join(v)
        else:
            row[k] = v
    row["error"] = error
    return row


def analyze_many(paths, *, workers=None, progress: bool = False, overlay_dir=None,
                 **analyze_kwargs) -> pd.DataFrame:
    """Analyse many micrographs in worker processes; one row per image.

    Parameters
    ----------
    paths : iterable of str or Path
        Image files (TIFF, PNG, JPEG), one image each (stacks: :func:`analyze_stack`).
    workers : int, optional
        Worker processes; default 1 for up to :data:`FEW_IMAGES` images, else every
        available core. At most one per image.
    progress : bool
        Show a tqdm progress bar on stderr.
    overlay_dir : str or Path, optional
        Write ``overlay_dir/<stem>_overlay.png`` for each image analysed.
    **analyze_kwargs
        Passed to :func:`crackvision.analyze` for every image (``bead_radius``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per path, in the order given: ``image``, the :meth:`CrackAnalysis.summary`
        keys (``N_radii`` as ``N_radii_bead``/``N_radii_packing``, ``warnings`` joined by
        ``"; "``), and ``error`` (missing, i.e. NaN, or the one-line message of a file that could not
        be analysed; its other columns are then empty). Rows equal the single-image
        summaries: same code, same arguments, deterministic.

    Raises
    ------
    ValueError
        Bad ``workers``, or no paths.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no image files given")
    workers = check_workers(workers, len(paths))
    odir = Path(overlay_dir) if overlay_dir is not None else None
    tasks = [(p, analyze_kwargs, odir / f"{p.stem}_overlay.png" if odir else None)
             for p in paths]
    def died(task, exc):
        return {"image": str(task[0]), "summary": None,
                "error": f"worker process died ({error_text(exc)})"}

    rows = [flat_row(r["summary"], r["image"], r["error"])
            for r in run_tasks(analyze_one, tasks, workers=workers, progress=progress,
                               on_error=died)]
    return pd.DataFrame(rows)
