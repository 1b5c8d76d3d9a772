"""Small helpers shared by the subcommand modules: JSON output and file writing.

``to_jsonable`` and ``write_text_atomic`` are the shared write path's
(:mod:`_crackscale_io`), named here too for compare's code.
"""

from __future__ import annotations

import json
import sys

from _crackscale_io import to_jsonable, write_text_atomic  # noqa: F401


def print_json(obj, *, stream=None) -> None:
    """Print one JSON object on one line (``--json`` output: one object per input)."""
    stream = stream or sys.stdout
    stream.write(json.dumps(to_jsonable(obj), sort_keys=False) + "\n")
    stream.flush()

