"""File output shared by ``dem``, ``crackvision`` and ``compare``: one write path.

Atomic output (a temporary sibling renamed over the target, so a reader or a resumed
sweep sees the old file or the complete new one, never a partial write), the usual
permissions for what is written, and JSON of numpy values.

A private module below all three packages: the leaves ``dem`` and ``crackvision`` must
not import each other, and one shared copy is simpler than two kept equal.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_output", "make_readable", "current_umask", "to_jsonable",
           "write_text_atomic", "write_json_atomic"]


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
