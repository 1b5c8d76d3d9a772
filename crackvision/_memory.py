"""Keep freed memory for reuse in processes that analyse images (glibc only).

A 16-megapixel analysis creates and drops about a hundred arrays of 16-64 MB. By
default glibc maps every allocation above its mmap threshold (at most 32 MB) fresh
from the kernel and unmaps it when it is freed, so each such array is faulted in
page by page again; on the project's virtual machines that costs about a fifth of the
analysis (benchmarks/results/vision.md). Raising the mmap and trim thresholds serves
them from the heap instead, and freed blocks are reused without faults.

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
    _done = ok
    return ok
