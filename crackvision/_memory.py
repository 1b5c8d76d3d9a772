"""Keep freed memory for reuse in processes that analyse images (glibc only).

A 16-megapixel analysis creates and drops about a hundred arrays of 16-64 MB. By
default glibc maps every allocation above its mmap threshold (at most 32 MB) fresh
from the kernel and unmaps it when it is freed, so each such array is faulted in
page by page again; on the project's virtual machines that costs about a fifth of the
analysis (benchmarks/results/vision.md). Raising the mmap and trim thresholds serves
them from the heap instead, and freed blocks are reused without faults.

The heap still has to be faulted in once, by the first analysis. NumPy asks the
kernel for transparent huge pages on its large arrays (``madvise``), and where the
kernel's huge-page defragmentation is set to ``madvise`` (Ubuntu's default, and these
machines') each first touch of one then compacts memory synchronously to find 2 MB of
free contiguous pages: the first dense analysis took 6.0 s against 3.7 s for the next
ones. With ordinary pages it takes 4.4 s, and later ones are as fast as before
(benchmarks/results/vision.md), so the setting turns NumPy's request off as well.

The price: the process keeps its peak memory until it exits. So this is called by the
``crackscale`` command and by the batch workers, processes that exist to run
analyses, and never by importing the library; a Python user can call
:func:`reuse_freed_memory` for the same effect.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_done = False


def reuse_freed_memory() -> bool:
    """Serve large arrays from the heap and keep freed memory for reuse.

    Returns True when the setting took effect (Linux with glibc), False elsewhere
    (then nothing changed). Calling it again does nothing.
    """
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and other C libraries have no mallopt
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, 1 << 30) == 1 and mallopt(_M_TRIM_THRESHOLD, 2**31 - 1) == 1
    if ok:
        _no_huge_page_requests()
    _done = ok
    return ok


def _no_huge_page_requests() -> None:
    """Stop NumPy from asking for transparent huge pages (see the module docstring).

    NumPy's switch lives in its private ``multiarray`` module (the environment variable
    ``NUMPY_MADVISE_HUGEPAGE=0`` is read only at import); a NumPy without it keeps its
    default.
    """
    import numpy as np

    core = getattr(np, "_core", None) or getattr(np, "core", None)
    switch = getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)
    if switch is not None:
        switch(False)
