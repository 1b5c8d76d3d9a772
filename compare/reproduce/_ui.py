"""Stage lines and progress bars of ``reproduce``, on stderr."""

from __future__ import annotations

import sys


def say(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def bar(iterable, *, total, desc, enabled, unit="img"):
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=not enabled, dynamic_ncols=True)
