"""The on-disk catalog of a sweep: one directory per run, named by a hash of its parameters.

Layout of a sweep directory ``OUT``::

    OUT/.sweep.lock                 held (flock) while a sweep writes here
    OUT/<key>/params.json           finished run: Params.to_dict()
    OUT/<key>/summary.json          ... Result.summary()
    OUT/<key>/state.npz             ... Result.save()
    OUT/<key>/params.json           failed run: the parameters
    OUT/<key>/error.json            ... message, exception type, traceback
    OUT/.tmp-<key>-<token>/         a run being written (stale ones are removed)
    OUT/runs.csv, OUT/runs.parquet  the run table, rebuilt from the finished runs

A run directory is built under a temporary name and renamed into place, so a reader
(or a resumed sweep) sees a run either complete or not at all. ``summary.json`` is
the mark of a finished run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import socket
import traceback
import uuid
from pathlib import Path

from _crackscale_io import make_readable, to_jsonable

__all__ = ["run_key", "migrate", "is_finished", "finished_keys", "clean_stale", "sweep_lock",
           "new_temp_dir", "commit_run", "write_error", "read_run"]

# Part of the hashed payload: bump it if the canonical form ever changes, so that old
# and new catalogs never share a name for different parameter sets (:func:`migrate`
# renames the runs of an older catalog). 1: every Params field; 2: fields at their
# default left out, so that a new field with a default keeps every existing name.
_KEY_VERSION = 2
KEY_LENGTH = 12
_KEY_RE = re.compile(rf"^[0-9a-f]{{{KEY_LENGTH}}}$")
_TMP_PREFIX = ".tmp-"
_TRASH_PREFIX = ".trash-"
LOCK_NAME = ".sweep.lock"


def _canonical_value(value):
    # 2 and 2.0 are the same parameter value; hash them alike.
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        value = float(value)
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, dict):
        return {str(k): _canonical_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical_value(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        return _canonical_value(value.item())
    return str(value)


def _param_defaults() -> dict:
    """``field -> canonical default`` of the ``dem.Params`` fields that have one."""
    import dataclasses

    import dem

    return {f.name: _canonical_value(f.default) for f in dataclasses.fields(dem.Params)
            if f.default is not dataclasses.MISSING}


def run_key(params: dict) -> str:
    """Stable name of a run: the first 12 hex digits of sha256 of its canonical parameters.

    Only what changes the result is hashed: a field at its ``dem.Params`` default is left
    out, so adding a field with a default (that reproduces the old behaviour) keeps the
    name of every existing run.

    Parameters
    ----------
    params : dict
        ``dem.Params.to_dict()`` of the run (missing fields count as their default).

    Returns
    -------
    str
        12 lowercase hex digits; equal for parameter sets that differ only in the
        spelling of numbers (``2`` and ``2.0``), in key order, or in whether a field at
        its default is spelled out.
    """
    defaults = _param_defaults()
    canonical = {str(k): _canonical_value(v) for k, v in dict(params).items()}
    kept = {k: v for k, v in canonical.items() if k not in defaults or v != defaults[k]}
    payload = {"v": _KEY_VERSION, "params": kept}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:KEY_LENGTH]


def migrate(out: Path) -> int:
    """Rename finished runs whose directory name is not the :func:`run_key` of their
    ``params.json`` (a catalog written with an older key form), so they are reused.

    Call it only while holding :func:`sweep_lock`. A run whose new name is taken already
    is left as it is. Returns the number of directories renamed.
    """
    n = 0
    for key in sorted(finished_keys(out)):
        try:
            params = json.loads((Path(out) / key / "params.json").read_text())
        except (OSError, ValueError):
            continue  # not ours to judge: read_run reports it when the table is built
        new = run_key(params)
        if new != key and not (Path(out) / new).exists():
            os.rename(Path(out) / key, Path(out) / new)
            n += 1
    return n


def is_finished(out: Path, key: str) -> bool:
    """True if run ``key`` has a complete directory under ``out``."""
    return (Path(out) / key / "summary.json").is_file()


def finished_keys(out: Path) -> set[str]:
    """Keys of every finished run directory under ``out``."""
    out = Path(out)
    if not out.is_dir():
        return set()
    return {p.name for p in out.iterdir() if _KEY_RE.match(p.name) and is_finished(out, p.name)}


def clean_stale(out: Path) -> int:
    """Remove temporary and trash directories left by an interrupted sweep.

    Call it only while holding :func:`sweep_lock`, when no writer of this sweep can be
    alive. Returns the number of directories removed.
    """
    n = 0
    for p in Path(out).iterdir():
        if p.is_dir() and p.name.startswith((_TMP_PREFIX, _TRASH_PREFIX)):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n


def temp_dirs_for(out: Path, keys) -> set[str]:
    """Keys among ``keys`` that have a temporary directory (a run was being written)."""
    keys = set(keys)
    found = set()
    for p in Path(out).iterdir():
        if p.name.startswith(_TMP_PREFIX):
            key = p.name[len(_TMP_PREFIX):len(_TMP_PREFIX) + KEY_LENGTH]
            if key in keys:
                found.add(key)
    return found


@contextlib.contextmanager
def sweep_lock(out: Path):
    """Hold an exclusive lock on the sweep directory ``out`` (released even on SIGKILL).

    Raises
    ------
    OSError
        Another sweep holds the lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - no flock (Windows): run unlocked
        yield
        return
    fd = os.open(Path(out) / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OSError(f"another sweep is writing to {out} (its lock {LOCK_NAME} is held)") from None
        yield
    finally:
        os.close(fd)  # closing releases the flock


def new_temp_dir(out: Path, key: str) -> Path:
    """Create a fresh temporary directory for run ``key``; unique across hosts and processes."""
    token = f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    path = Path(out) / f"{_TMP_PREFIX}{key}-{token}"
    path.mkdir(parents=True)
    return path


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:  # some filesystems refuse fsync on directories
        pass
    finally:
        os.close(fd)


def write_json(path: Path, obj) -> None:
    """Write ``obj`` as indented JSON (numpy-safe, NaN -> null) and fsync it."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(to_jsonable(obj), fh, indent=1, sort_keys=True)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())


def commit_run(tmp: Path, out: Path, key: str) -> str:
    """Rename the built directory ``tmp`` into place as ``out/key``.

    A finished run already in place wins (another writer got there first: ``tmp`` is
    discarded); a failed run's directory is replaced. Returns ``"done"`` or
    ``"duplicate"``.
    """
    final = Path(out) / key
    for f in tmp.iterdir():
        if f.is_file():  # whatever wrote it (a test's run_fn too), a catalog is to be read
            make_readable(f)
        _fsync_path(f)
    for _ in range(5):  # a concurrent writer can make a step fail; retry from the top
        if is_finished(out, key):
            shutil.rmtree(tmp, ignore_errors=True)
            return "duplicate"
        if final.exists():  # an earlier failure of this run: move it aside, then replace
            trash = Path(out) / f"{_TRASH_PREFIX}{key}-{uuid.uuid4().hex[:8]}"
            with contextlib.suppress(FileNotFoundError):
                os.rename(final, trash)
            if (trash / "summary.json").is_file():
                # A finished run landed between the two checks: put it back, keep it.
                with contextlib.suppress(OSError):
                    os.rename(trash, final)
                continue
            shutil.rmtree(trash, ignore_errors=True)
        try:
            os.rename(tmp, final)
        except OSError:  # final reappeared (ENOTEMPTY/EEXIST): look again
            continue
        _fsync_path(Path(out))
        return "done"
    raise OSError(f"could not move run {key} into place in {out}")


def write_error(out: Path, key: str, params: dict, exc: BaseException | None = None, *,
                message: str | None = None, tb: str | None = None) -> Path:
    """Record a failed run as ``out/key/{params,error}.json``; never replaces a finished run."""
    out = Path(out)
    tmp = new_temp_dir(out, key)
    if exc is not None:
        message = message or (str(exc) or type(exc).__name__)
        tb = tb or "".join(traceback.format_exception(exc))
    error = {"key": key, "type": type(exc).__name__ if exc is not None else "WorkerError",
             "message": " ".join(str(message).split()), "traceback": tb or ""}
    write_json(tmp / "params.json", params)
    write_json(tmp / "error.json", error)
    if is_finished(out, key):
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        commit_run(tmp, out, key)
    return out / key


def read_run(out: Path, key: str) -> tuple[dict, dict]:
    """``(params, summary)`` of the finished run ``key``."""
    d = Path(out) / key
    with open(d / "params.json", encoding="utf-8") as fh:
        params = json.load(fh)
    with open(d / "summary.json", encoding="utf-8") as fh:
        summary = json.load(fh)
    return params, summary
