"""Files shared by ``dem``, ``crackvision`` and ``compare``: one write path, one cache guard.

Atomic output (a temporary sibling renamed over the target, so a reader or a resumed
sweep sees the old file or the complete new one, never a partial write), the usual
permissions for what is written, and JSON of numpy values.

numba's on-disk cache, kept honest across edits of the source (:func:`drop_stale_cache`).
numba keys a cached function on the modification time of *its own* file only. A cached
kernel that calls or inlines a kernel from another file keeps the old code of that
callee after the callee's file changes (numba issue #1833; the "Cache invalidation" note
of numba's ``jit`` documentation). That happens in a checkout installed with ``pip
install -e .``: ``dem._local`` inlines ``dem._kernels._stiffness_row``, and after an edit
of ``_kernels.py`` alone, runs used the old step bound in their event relaxations.

A private module below all three packages: the leaves ``dem`` and ``crackvision`` must
not import each other, and one shared copy is simpler than two kept equal.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_output", "make_readable", "current_umask", "to_jsonable",
           "write_text_atomic", "write_json_atomic", "drop_stale_cache", "kernel_sources",
           "NUMBA_STAMP"]


def current_umask() -> int:
    """This process's umask (read without changing it for longer than the call)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def make_readable(path) -> Path:
    """Give ``path`` the mode an ordinary ``open()`` would (``0o666 & ~umask``).

    Temporary files from ``tempfile.mkstemp`` are private (0600); results are for
    collaborators to read as usual. Returns ``path`` as a Path.
    """
    os.chmod(path, 0o666 & ~current_umask())
    return Path(path)


@contextlib.contextmanager
def atomic_output(path, *, suffix: str | None = None):
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    Parameters
    ----------
    path : str or Path
        Final destination. Its folder is created if missing.
    suffix : str, optional
        Suffix of the temporary file (some writers, e.g. ``numpy.savez``, add or check
        the extension); defaults to the suffix of ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    tmp = make_readable(tmp)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def to_jsonable(value):
    """Convert numpy scalars/arrays and paths to plain JSON types; NaN/inf become None."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path`` as a Path."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json_atomic(path, obj, **dumps) -> Path:
    """Write ``obj`` as JSON (:func:`to_jsonable` first; ``dumps``: ``json.dumps``
    options) and a newline, atomically."""
    return write_text_atomic(path, json.dumps(to_jsonable(obj), **dumps) + "\n")


#: Name of the digest file written in a package's ``__pycache__``.
NUMBA_STAMP = "numba-sources.sha256"


def _kernel_texts(package_dir):
    """``(path, bytes)`` of the ``*.py`` files of ``package_dir`` that mention numba."""
    out = []
    for path in sorted(Path(package_dir).glob("*.py")):
        try:
            text = path.read_bytes()
        except OSError:
            continue
        if b"numba" in text:
            out.append((path, text))
    return out


def kernel_sources(package_dir):
    """The ``*.py`` files of ``package_dir`` that mention numba, sorted by name."""
    return [path for path, _ in _kernel_texts(package_dir)]


def _digest(texts):
    """sha256 over ``(path, bytes)`` pairs: each file's name and contents."""
    h = hashlib.sha256()
    for path, text in texts:
        h.update(path.name.encode())
        h.update(b"\0")
        h.update(text)
        h.update(b"\0")
    return h.hexdigest()


def drop_stale_cache(package_dir, extra_sources=()):
    """Delete the numba cache in ``package_dir/__pycache__`` if a kernel source changed.

    It hashes every module of the package that mentions numba (and any extra source
    files named); when the digest differs from the one stamped beside the package's
    cache, it deletes that cache before numba reads it, so an edit of any kernel file
    recompiles the package's kernels once. A package installed read-only keeps its
    cache elsewhere (numba's user-wide cache), and a fresh install rewrites every file,
    which numba detects itself.

    Parameters
    ----------
    package_dir : path-like
        Directory of the package (or folder of modules) whose cache to guard.
    extra_sources : iterable of path-like
        More source files its kernels depend on (e.g. another package's kernels that
        they call).

    Returns
    -------
    bool
        True if a stale cache was deleted (or a first stamp written), False if the
        stamp matched or the cache directory cannot be written (then numba caches
        elsewhere, or not at all, and nothing here can go stale).

    Notes
    -----
    Safe with several processes importing at once: each deletes the cache files it
    finds and writes the stamp atomically. A process that loses a file it was about
    to load compiles that kernel instead.
    """
    package_dir = Path(package_dir)
    try:  # each file read once
        texts = _kernel_texts(package_dir) + [(Path(p), Path(p).read_bytes())
                                              for p in extra_sources]
    except OSError:
        return False
    digest = _digest(texts)
    cache = package_dir / "__pycache__"
    stamp = cache / NUMBA_STAMP
    try:
        if stamp.read_text(encoding="ascii").strip() == digest:
            return False
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for path in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            try:
                path.unlink()
            except FileNotFoundError:
                pass
        tmp = cache / f"{NUMBA_STAMP}.{os.getpid()}.tmp"
        tmp.write_text(digest + "\n", encoding="ascii")
        os.replace(tmp, stamp)
    except OSError:
        return False
    return True
